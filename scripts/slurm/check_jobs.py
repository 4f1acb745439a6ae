#!/usr/bin/env python
"""Check that every job of a Snakemake run went through SLURM and completed there.

Usage::

    python scripts/slurm/check_jobs.py SNAKEMAKE_LOG [--local-rules all] [--slurmctld-log FILE]

SNAKEMAKE_LOG is what ``snakemake --executor slurm`` printed (its stdout and stderr, or its
``.snakemake/log/*.snakemake.log``). The check:

* reads the jobs Snakemake scheduled (``rule NAME:`` / ``localrule NAME:`` blocks and their
  ``jobid:``), the SLURM job id the executor reported for each (``Job N has been submitted with
  SLURM jobid X (log: PATH)``), and the ``Finished jobid: N`` lines;
* requires every job to have finished, every job of a rule other than ``--local-rules`` (default
  ``all``, the target rule, which has no shell command) to have exactly one SLURM job id, those ids
  to be distinct, and no job of another rule to have run locally;
* requires each SLURM job's log (``.snakemake/slurm_logs/...``, or ``--slurm-logdir``; keep them
  with ``--slurm-keep-successful-logs``) to exist and to show the job-side Snakemake running that
  rule to the end;
* asks the controller for each SLURM job (``scontrol show job``; finished jobs stay there for
  MinJobAge seconds) and requires state COMPLETED, exit code 0:0 and the rule in its comment; a job
  scontrol no longer knows is looked up in ``--slurmctld-log`` (``_job_complete: JobId=X WEXITSTATUS 0``).

Prints one line per job and exits 0 when everything holds, 1 otherwise.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

RULE = re.compile(r"^(localrule|rule) (\S+):\s*$")
JOBID = re.compile(r"^\s+jobid: (\d+)\s*$")
WILDCARDS = re.compile(r"^\s+wildcards: (.*)$")
SUBMITTED = re.compile(r"Job (\d+) has been submitted with SLURM jobid (\S+) \(log: (.+)\)\.\s*$")
FINISHED = re.compile(r"^Finished jobid: (\d+) \(Rule: (\S+)\)")


@dataclass
class Job:
    rule: str
    local: bool
    jobid: str
    wildcards: str = ""
    slurm_ids: tuple[str, ...] = ()
    slurm_log: str = ""
    finished: bool = False


def parse_log(text: str) -> dict[str, Job]:
    """The jobs of one Snakemake run, keyed by Snakemake job id."""
    jobs: dict[str, Job] = {}
    pending: tuple[str, bool] | None = None
    last: Job | None = None
    for line in text.splitlines():
        m = RULE.match(line)
        if m:
            pending = (m.group(2), m.group(1) == "localrule")
            last = None
            continue
        m = JOBID.match(line)
        if m and pending:
            rule, local = pending
            last = jobs.setdefault(m.group(1), Job(rule=rule, local=local, jobid=m.group(1)))
            pending = None
            continue
        m = WILDCARDS.match(line)
        if m and last is not None:
            last.wildcards = m.group(1).strip()
            continue
        m = SUBMITTED.search(line)
        if m:
            job = jobs.setdefault(m.group(1), Job(rule="?", local=False, jobid=m.group(1)))
            job.slurm_ids += (m.group(2),)
            job.slurm_log = m.group(3)
            continue
        m = FINISHED.match(line)
        if m and m.group(1) in jobs:
            jobs[m.group(1)].finished = True
    return jobs


def scontrol_job(slurm_id: str) -> dict[str, str] | None:
    """``scontrol show job -o`` as key=value pairs, or None when the controller does not know the job."""
    try:
        out = subprocess.run(
            ["scontrol", "show", "job", "-o", slurm_id], capture_output=True, text=True, timeout=30
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    if out.returncode != 0 or "JobId=" not in out.stdout:
        return None
    fields = {}
    for word in out.stdout.split():
        key, sep, value = word.partition("=")
        if sep and key not in fields:
            fields[key] = value
    return fields


def check(jobs: dict[str, Job], local_rules: set[str], ctld_log: str) -> list[str]:
    problems: list[str] = []
    if not jobs:
        return ["no jobs found in the Snakemake log"]
    seen: dict[str, str] = {}
    print(f"{'rule':<18} {'wildcards':<20} {'job':>4} {'SLURM job':>9}  state")
    for job in sorted(jobs.values(), key=lambda j: int(j.jobid)):
        tag = f"{job.rule} (job {job.jobid}{', ' + job.wildcards if job.wildcards else ''})"
        state = ""
        if not job.finished:
            problems.append(f"{tag}: did not finish")
        if job.rule in local_rules:
            if job.slurm_ids:
                problems.append(f"{tag}: expected a local job, got SLURM job(s) {', '.join(job.slurm_ids)}")
            state = "local (target rule)"
        elif job.local:
            problems.append(f"{tag}: ran locally, not as a SLURM job")
            state = "LOCAL"
        elif len(job.slurm_ids) != 1:
            problems.append(f"{tag}: {len(job.slurm_ids)} SLURM submissions, expected 1")
            state = "?"
        else:
            sid = job.slurm_ids[0]
            if sid in seen:
                problems.append(f"{tag}: SLURM job {sid} also reported for job {seen[sid]}")
            seen[sid] = job.jobid
            state = slurm_state(job, sid, ctld_log, problems, tag)
        sid = ",".join(job.slurm_ids) or "-"
        print(f"{job.rule:<18} {job.wildcards[:20]:<20} {job.jobid:>4} {sid:>9}  {state}")
    return problems


def slurm_state(job: Job, sid: str, ctld_log: str, problems: list[str], tag: str) -> str:
    log = Path(job.slurm_log)
    if not log.is_file():
        problems.append(f"{tag}: SLURM log {log} is missing (run with --slurm-keep-successful-logs)")
    else:
        text = log.read_text(errors="replace")
        if f"rule {job.rule}:" not in text or f"Finished jobid: 0 (Rule: {job.rule})" not in text:
            problems.append(f"{tag}: SLURM log {log} does not show rule {job.rule} finishing")
    info = scontrol_job(sid)
    if info is not None:
        state, code = info.get("JobState", "?"), info.get("ExitCode", "?")
        comment, node = info.get("Comment", ""), info.get("NodeList", "?")
        if state != "COMPLETED" or code != "0:0":
            problems.append(f"{tag}: SLURM job {sid} is {state} with exit code {code}")
        if not comment.startswith(f"rule_{job.rule}"):
            problems.append(f"{tag}: SLURM job {sid} has comment {comment!r}, not rule_{job.rule}...")
        cpus, mem = info.get("NumCPUs", "?"), info.get("MinMemoryNode", "?")
        return f"{state} exit {code} on {node} ({cpus} CPU, {mem})"
    if re.search(rf"_job_complete: JobId={re.escape(sid)} WEXITSTATUS 0\b", ctld_log):
        return "completed, exit 0 (slurmctld log)"
    problems.append(f"{tag}: SLURM job {sid} unknown to scontrol and not completed in the slurmctld log")
    return "?"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n", 1)[0])
    parser.add_argument("log", type=Path, help="what snakemake --executor slurm printed")
    parser.add_argument("--local-rules", default="all", help="comma-separated rules that run locally")
    parser.add_argument("--slurmctld-log", type=Path, help="slurmctld's log, for jobs scontrol has dropped")
    args = parser.parse_args(argv)
    jobs = parse_log(args.log.read_text(errors="replace"))
    ctld = ""
    if args.slurmctld_log and args.slurmctld_log.is_file():
        ctld = args.slurmctld_log.read_text(errors="replace")
    local_rules = {r.strip() for r in args.local_rules.split(",") if r.strip()}
    problems = check(jobs, local_rules, ctld)
    slurm_jobs = sum(1 for j in jobs.values() if j.rule not in local_rules)
    if problems:
        print(f"\nSLURM job check FAILED ({len(problems)} problems):")
        for p in problems:
            print(f"  {p}")
        return 1
    print(f"\nSLURM job check passed: {slurm_jobs} of {len(jobs)} jobs ran as SLURM jobs and completed")
    print(f"(the other {len(jobs) - slurm_jobs}: local rule(s) {', '.join(sorted(local_rules))})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
