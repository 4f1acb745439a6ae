#!/usr/bin/env bash
# make test-slurm: the smoke DAG (tests/smoke.yaml) through Snakemake's SLURM executor on a
# single-node SLURM cluster started here, checked job by job and against a local run.
#
#   1. start the cluster (scripts/slurm/cluster.sh start: installs slurm-wlm and munge if missing)
#   2. run the smoke DAG with the SLURM profile (workflow/profiles/slurm, status command squeue)
#   3. check that every job but the target rule `all` ran as a SLURM job and completed
#      (scripts/slurm/check_jobs.py: the SLURM job ids in Snakemake's log, the SLURM logs,
#      scontrol), then stop the cluster and check with pgrep that no daemon is left
#   4. run the same DAG locally (snakemake --cores $CORES)
#   5. compare the two results roots with scripts/compare_results.py
#
# Both runs write to the same temporary results root in turn (each is moved away after its run), so
# the paths that outputs record are the same. Excluded from the comparison, as differing by nature:
# what compare_results.py always skips (mlflow.db, mlartifacts/, .mlflow/, benchmarks/, logs/,
# cache/, .snakemake*, timing keys), plus report/wall_time.csv and the report's "Wall time per job"
# section (job timings from the benchmarks), and raw/summary.json's seconds_simulate (a timing).
# The rest of report/report.md must be identical.
#
# Root only (the cluster's daemons). Not part of `make test`. Leaves nothing behind: the cluster is
# stopped on any exit, and the temporary folder is removed when the test passes (kept, and named,
# when it fails). Environment: VENV (.venv), CORES (2), PPLC_SLURM_KEEP=1 keeps the folder.
set -euo pipefail
cd "$(dirname "$0")/../.."

VENV="${VENV:-.venv}"
CORES="${CORES:-2}"
PY="$VENV/bin/python"
SMK="$VENV/bin/snakemake"
WORK="$(mktemp -d /tmp/pplc-test-slurm.XXXXXX)"
export PPLC_SLURM_DIR="$WORK/cluster"
RESULTS="$WORK/results"
T0=$(date +%s)
STEP_T=$T0
CLUSTER_UP=0

say() { echo "test-slurm: $*"; }
# lap: the seconds since the last lap, in LAP
lap() { local now; now=$(date +%s); LAP="$((now - STEP_T)) s"; STEP_T=$now; }

cleanup() {
  local rc=$?
  set +e
  trap - EXIT INT TERM
  if [ "$CLUSTER_UP" = 1 ]; then
    say "stopping the cluster"
    scripts/slurm/cluster.sh stop || rc=1
  fi
  if [ "$rc" = 0 ] && [ "${PPLC_SLURM_KEEP:-0}" != 1 ]; then
    rm -rf "$WORK"
  else
    say "kept $WORK (logs: slurm.log, local.log, compare.txt, cluster/*.log)"
  fi
  say "wall time $(($(date +%s) - T0)) s"
  if [ "$rc" = 0 ]; then say "PASSED"; else say "FAILED"; fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

fail_with_log() {
  say "FAILED: $1; the end of $2:"
  tail -n 40 "$2" | cut -c1-300
  exit 1
}

say "work folder $WORK"
[ "$(id -u)" = 0 ] || { say "must run as root (the cluster's daemons)"; exit 1; }
[ -x "$SMK" ] || { say "no $SMK: run make setup"; exit 1; }

# 1. the cluster
CLUSTER_UP=1
scripts/slurm/cluster.sh start
lap; say "cluster up (${LAP})"

# 2. the smoke DAG on SLURM. The status checks start 2 s after a submission instead of 40 s
# (a job of the smoke DAG takes seconds); the SLURM logs are kept for the check.
say "running the smoke DAG through the SLURM executor"
"$SMK" --profile workflow/profiles/slurm --configfile tests/smoke.yaml \
  --config "results=$RESULTS" \
  --slurm-logdir "$WORK/slurm_logs" --slurm-keep-successful-logs \
  --slurm-init-seconds-before-status-checks 2 >"$WORK/slurm.log" 2>&1 \
  || fail_with_log "the SLURM run" "$WORK/slurm.log"
grep -E "steps \(100%\) done|^Elapsed time" "$WORK/slurm.log" | tail -2 | sed 's/^/  /'
mv "$RESULTS" "$WORK/slurm"
lap; say "SLURM run done (${LAP})"

# 3. every job a SLURM job, then the cluster down with no process left
"$PY" scripts/slurm/check_jobs.py "$WORK/slurm.log" --slurmctld-log "$PPLC_SLURM_DIR/slurmctld.log"
scripts/slurm/cluster.sh stop
CLUSTER_UP=0
lap; say "cluster stopped (${LAP})"

# 4. the same DAG locally, into the same results path
say "running the smoke DAG locally (--cores $CORES)"
"$SMK" --cores "$CORES" --configfile tests/smoke.yaml --config "results=$RESULTS" \
  >"$WORK/local.log" 2>&1 || fail_with_log "the local run" "$WORK/local.log"
grep -E "steps \(100%\) done|^Elapsed time" "$WORK/local.log" | tail -2 | sed 's/^/  /'
mv "$RESULTS" "$WORK/local"
lap; say "local run done (${LAP})"

# 5. the outputs: local (A) against SLURM (B)
say "comparing the outputs (A local, B SLURM)"
status=0
"$PY" scripts/compare_results.py "$WORK/local" "$WORK/slurm" \
  --ignore report/report.md --ignore report/wall_time.csv --ignore-key seconds_simulate \
  >"$WORK/compare.txt" 2>&1 || status=$?
cat "$WORK/compare.txt"
[ "$status" = 0 ] || { say "FAILED: local and SLURM outputs differ"; exit 1; }
strip_wall() { sed '/^## Wall time per job/,$d' "$1"; }
if ! diff <(strip_wall "$WORK/local/report/report.md") <(strip_wall "$WORK/slurm/report/report.md") >"$WORK/report.diff"; then
  head -n 20 "$WORK/report.diff"
  say "FAILED: report/report.md differs (before its wall-time section)"
  exit 1
fi
say "report/report.md identical but for its wall-time section ($(strip_wall "$WORK/local/report/report.md" | wc -l) lines)"
lap; say "local and SLURM outputs are identical (${LAP})"
