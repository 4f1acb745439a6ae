"""The whole workflow against log length: wall and CPU time of every stage, their growth, 48 h.

For every length in ``--hours`` (hours of 1 Hz logs from the embedded dredger, config key
``simulate.hours``) this runs the repository's Snakefile as ``snakemake --cores N`` into its
own results root ``<out>/h<hours>``, timing the whole invocation (the study's wall time at
that length), then reads Snakemake's ``benchmark:`` files (``<root>/benchmarks/<stage>.tsv``:
``s``, ``cpu_time``, ``max_rss``, ...). Printed: one table of wall seconds (``s``) and one of
CPU seconds (``cpu_time``), a row per stage in DAG order, a column per length, then the
exponent ``b`` of a least-squares fit ``log t = a + b log hours`` over the measured lengths
and the time it extrapolates to at ``--extrapolate`` hours (default 48), and a total row (the
sum over stages, i.e. the CPU-serial cost, and the measured wall of the whole invocation).

Quick run (tiny data, a few minutes on 2 cores):
    .venv/bin/python benchmarks/bench_workflow.py --configfile tests/smoke.yaml \\
        --hours 0.25 0.5 --cores 2 --out /tmp/bw
    .venv/bin/python benchmarks/bench_workflow.py --configfile tests/smoke.yaml \\
        --hours 0.25 0.5 --out /tmp/bw --reuse          # only reads /tmp/bw/h*/benchmarks
Full run (hours of machine time: the agents dominate; scale them with --set):
    .venv/bin/python benchmarks/bench_workflow.py --hours 1 3 12 --cores 2 \\
        --out /tmp/bench_workflow --set agents.episodes=100 --json /tmp/bench_workflow.json

Configuration. Each length gets a generated config file ``<out>/h<hours>.config.yaml``: the
base ``--configfile`` (default config.yaml, read with yaml.safe_load) deep-merged with every
``--set key.sub=value`` (the value parsed as a YAML scalar or flow list, e.g.
``--set agents.seeds=[0]``), with ``results: <out>/h<hours>`` and ``simulate.hours: <hours>``
on top; the script passes it alone with ``--configfile``. As for any ``--configfile``,
Snakemake merges it over the Snakefile's own ``config.yaml``, so a base such as
tests/smoke.yaml behaves exactly as in the test suite. The merged config is validated
(pplc.config) before anything runs, so a misspelt ``--set`` key stops at once. ``results``
and ``simulate.hours`` cannot be ``--set`` (the script owns them); the base config must use
the embedded dredger (``data: plant``), the only source whose log length can vary.

Existing results roots (simple and safe: nothing is deleted unless asked):
  default   every ``<out>/h<hours>`` must be absent or empty, else the script refuses before
            running anything and names the folder;
  --fresh   deletes an existing ``<out>/h<hours>`` (and its .config.yaml, .run.json and
            .snakemake.log beside it) before running that length;
  --reuse   runs nothing: reads the benchmark files already in each root, and the
            invocation's wall time and overrides from ``<out>/h<hours>.run.json`` if present.
After a successful run, each root is trimmed to ``benchmarks/``, ``logs/`` and ``report/``
(so ``--reuse`` still works) unless ``--keep`` keeps every output (models, logs, MLflow).

Failure: if a snakemake run fails, one line names the length, the failing rule and the log
files (``<out>/h<hours>.snakemake.log``, the rule's own log), and the script exits 1; the
``--json`` file is written only after a complete run, atomically (temporary file + rename).

Caveats: with ``--cores`` > 1 jobs run side by side (TD3 and DDPG, the two dynamics
models), so a stage's wall ``s`` includes contention; ``cpu_time`` is the steadier figure.
The fit is only as good as the lengths measured: a power law through two or three points
says nothing about a change of regime beyond them (a stage bound by epochs or episodes,
not rows, has b near 0), and every job's fixed start-up (interpreter, torch import: a few
seconds) flattens b at short lengths, so fit lengths of an hour or more for a 48 h estimate.
"""

from __future__ import annotations

import argparse
import copy
import csv
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pplc.config import validate_config  # noqa: E402
from pplc.io import UserInputError, atomic_path, write_json  # noqa: E402

# The rules in DAG order (benchmark file stems); stages not listed are appended in the
# order their benchmark files were written in the longest run.
DAG_ORDER = [
    "simulate",
    "ingest",
    "screen",
    "som",
    "reward",
    "sdae",
    "dynamics_improved",
    "dynamics_conventional",
    "dynamics_compare",
    "agent_td3",
    "agent_ddpg",
    "agents_compare",
    "offline_dataset",
    "offline_agent_td3bc",
    "offline_agent_iql",
    "pi",
    "evaluate_validity",
    "evaluate_rollouts_operator",
    "evaluate_rollouts_pi",
    "evaluate_rollouts_ddpg",
    "evaluate_rollouts_td3bc",
    "evaluate_rollouts_iql",
    "evaluate_rollouts_td3",
    "evaluate",
    "report",
]
KEEP_AFTER_RUN = ("benchmarks", "logs", "report")  # what a trimmed root keeps (see --keep)
METRICS = ("s", "cpu_time")
FLAT_EXPONENT = 0.2  # |b| below this: the stage's cost hardly depends on the log length
TOTAL, WALL = "TOTAL (sum of stages)", "whole invocation (wall)"


class BenchError(Exception):
    """A user-facing error: printed as one line, exit status 2 (1 for a failed run)."""

    def __init__(self, message: str, status: int = 2):
        super().__init__(message)
        self.status = status


# ------------------------------------------------------------------ configuration


def parse_set(items: list[str]) -> dict:
    """``["agents.episodes=100", ...]`` -> a nested dict, values parsed as YAML."""
    nested: dict = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key or any(not part for part in key.split(".")):
            raise BenchError(f"--set {item!r}: expected key.sub=value")
        if key in ("results", "simulate.hours", "simulate"):
            raise BenchError(f"--set {key}: set by this script (use --out and --hours)")
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError:
            raise BenchError(f"--set {item!r}: the value is not valid YAML") from None
        node = nested
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise BenchError(f"--set {item!r}: '{part}' was already set to a value")
        node[leaf] = value
    return nested


def flatten(d: dict, prefix: str = "") -> dict:
    """A nested dict as ``{"a.b": value}``."""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict) and v:
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def deep_merge(base: dict, over: dict) -> dict:
    """``over`` on top of ``base`` (mappings merged key by key, anything else replaced), as Snakemake."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def load_yaml(path: Path) -> dict:
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except FileNotFoundError:
        raise BenchError(f"config file not found: {path}") from None
    except yaml.YAMLError as exc:
        raise BenchError(f"{path}: not valid YAML ({exc.__class__.__name__})") from None
    if not isinstance(data, dict):
        raise BenchError(f"{path}: a config must be a mapping")
    return data


def length_config(base: dict, overrides: dict, root: Path, hours: float) -> dict:
    return deep_merge(base, {**overrides, "results": str(root), "simulate": {"hours": hours}})


def check_config(config: dict, base_path: Path) -> None:
    """Validate what Snakemake will see (the Snakefile's config.yaml under ours) before running."""
    effective = config
    workflow_default = ROOT / "config.yaml"
    if workflow_default.exists() and base_path.resolve() != workflow_default.resolve():
        effective = deep_merge(load_yaml(workflow_default), config)
    try:
        validate_config(copy.deepcopy(effective), source="the merged config (--configfile and --set)")
    except UserInputError as exc:
        raise BenchError(str(exc)) from None
    if effective.get("data", "plant") != "plant":
        raise BenchError("the log length only varies with the embedded dredger: the config needs data: plant")


# ------------------------------------------------------------------ running and reading


def label(hours: float) -> str:
    return f"h{hours:g}"


def snakemake_command() -> list[str]:
    exe = Path(sys.executable).parent / "snakemake"
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "snakemake"]


def side_files(out: Path, hours: float) -> dict[str, Path]:
    name = label(hours)
    return {
        "config": out / f"{name}.config.yaml",
        "record": out / f"{name}.run.json",
        "log": out / f"{name}.snakemake.log",
    }


def remove_tree(path: Path) -> None:
    """Delete ``path`` (a folder this script ran into); never follows a link, never the repository."""
    if path.is_symlink() or path.is_file():
        path.unlink()
        return
    if ROOT.resolve().is_relative_to(path.resolve()):
        raise BenchError(f"refusing to delete {path}: it holds the repository")
    shutil.rmtree(path)


def trim(root: Path) -> None:
    """Keep only KEEP_AFTER_RUN in a results root."""
    for child in root.iterdir():
        if child.name not in KEEP_AFTER_RUN:
            remove_tree(child)


def clean_nan(obj):
    """NaN and inf as null, so the JSON is strict."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: clean_nan(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [clean_nan(v) for v in obj]
    return obj


def run_length(hours: float, config: dict, out: Path, cores: int, overrides: dict, configfile: Path) -> float:
    """One snakemake invocation at ``hours``; its wall seconds. Raises BenchError if it fails."""
    files = side_files(out, hours)
    root = Path(config["results"])
    with atomic_path(files["config"]) as tmp:
        tmp.write_text(yaml.safe_dump(config, sort_keys=False))
    cmd = [*snakemake_command(), "--cores", str(cores), "--configfile", str(files["config"])]
    env = {k: v for k, v in os.environ.items() if k not in ("MLFLOW_TRACKING_URI", "MLFLOW_RUN_ID")}
    print(f"{label(hours)}: {' '.join(cmd)}\n    (output: {files['log']})", flush=True)
    t0 = time.perf_counter()
    with open(files["log"], "w") as log:
        rc = subprocess.run(cmd, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT).returncode
    wall = time.perf_counter() - t0
    if rc != 0:
        text = files["log"].read_text(errors="replace")
        rules = re.findall(r"Error in rule (\w+):", text)
        where, logs = "", [str(files["log"])]
        if rules:
            where = f" in rule {rules[0]}"
            logs += [str(p) for p in sorted((root / "logs").glob(f"{rules[0]}*.log"))[:1]]
        raise BenchError(
            f"FAILED at {hours:g} h of logs: snakemake exited {rc} after {wall:.0f} s{where}; "
            f"see {' and '.join(logs)}",
            status=1,
        )
    print(f"    done in {wall:.1f} s", flush=True)
    record = {
        "hours": hours,
        "wall_s": wall,
        "cores": cores,
        "configfile": str(configfile),
        "overrides": flatten(overrides),
        "command": cmd,
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    write_json(files["record"], clean_nan(record))
    return wall


def read_tsv(path: Path) -> dict[str, float]:
    """A Snakemake benchmark file: the mean over its rows (one per repeat) of every numeric column."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh, delimiter="\t"))
    out: dict[str, float] = {}
    if not rows:
        return out
    for col in rows[0]:
        vals = []
        for row in rows:
            try:
                vals.append(float(row[col]))
            except (TypeError, ValueError):  # h:m:s, or NA
                pass
        if vals:
            out[col] = sum(vals) / len(vals)
    return out


def read_benchmarks(root: Path) -> tuple[dict[str, dict[str, float]], list[str]]:
    """Every stage's figures in a results root, and the stages in the order their files were written."""
    files = sorted((root / "benchmarks").glob("*.tsv"), key=lambda p: p.stat().st_mtime)
    return {p.stem: read_tsv(p) for p in files}, [p.stem for p in files]


# ------------------------------------------------------------------ growth


def fit_power(hours: list[float], times: list[float]) -> tuple[float, float] | None:
    """Least squares ``log t = a + b log h`` over the positive, finite points: (a, b), or None."""
    pts = [
        (math.log(h), math.log(t))
        for h, t in zip(hours, times)
        if t is not None and math.isfinite(t) and t > 0
    ]
    if len(pts) < 2 or len({x for x, _ in pts}) < 2:
        return None
    mx = sum(x for x, _ in pts) / len(pts)
    my = sum(y for _, y in pts) / len(pts)
    b = sum((x - mx) * (y - my) for x, y in pts) / sum((x - mx) ** 2 for x, _ in pts)
    return my - b * mx, b


def growth(hours: list[float], times: list[float], target: float) -> dict:
    """The fit over every length, and the local exponent between the two longest lengths.

    Fixed start-up costs flatten the fit at short lengths; the last pair shows how a
    stage grows where the rows dominate, so its extrapolation is the one to read.
    """
    out = {k: math.nan for k in ("exponent", "extrapolated", "exponent_last", "extrapolated_last")}
    fit = fit_power(hours, times)
    if fit is not None:
        a, b = fit
        out.update(exponent=b, extrapolated=math.exp(a + b * math.log(target)))
    order = sorted(range(len(hours)), key=lambda i: hours[i])[-2:]
    last = fit_power([hours[i] for i in order], [times[i] for i in order]) if len(order) == 2 else None
    if last is not None:
        a, b = last
        out.update(exponent_last=b, extrapolated_last=math.exp(a + b * math.log(target)))
    return out


# ------------------------------------------------------------------ printing


def fmt_s(t: float | None) -> str:
    if t is None or not math.isfinite(t):
        return "n/a"
    if t >= 3600:
        return f"{t / 3600:.1f} h"
    if t >= 600:
        return f"{t / 60:.0f} min"
    return f"{t:.1f}" if t < 100 else f"{t:.0f}"


def print_table(title: str, names: list[str], rows: dict[str, dict], hours: list[float], target: float):
    name_w = max(len(n) for n in names) + 1
    cols = [f"{h:g} h" for h in hours] + ["b", f"{target:g} h est.", "b last", f"{target:g} h last"]
    print(f"\n{title}")
    print(f"{'stage':<{name_w}}" + "".join(f"{c:>10}" for c in cols))
    for name in names:
        row = rows[name]
        if name == TOTAL:
            print("-" * (name_w + 10 * len(cols)))
        cells = [fmt_s(t) for t in row["times"]]
        b = row["exponent"]
        cells.append("n/a" if not math.isfinite(b) else f"{b:.2f}")
        cells.append(fmt_s(row["extrapolated"]))
        b_last = row["exponent_last"]
        cells.append("n/a" if not math.isfinite(b_last) else f"{b_last:.2f}")
        cells.append(fmt_s(row["extrapolated_last"]))
        print(f"{name:<{name_w}}" + "".join(f"{c:>10}" for c in cells))


def print_overrides(flat: dict) -> None:
    if not flat:
        print("    none (the base config as is)")
    for k, v in flat.items():
        print(f"    {k} = {json.dumps(v)}")


# ------------------------------------------------------------------ main


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hours", type=float, nargs="+", default=[1.0, 3.0, 12.0], help="log lengths (h)")
    ap.add_argument("--cores", type=int, default=2, help="snakemake --cores")
    ap.add_argument("--out", type=Path, default=Path("/tmp/bench_workflow"), help="folder of the roots")
    ap.add_argument("--configfile", type=Path, default=ROOT / "config.yaml", help="the base config")
    ap.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="config override (repeatable)"
    )
    ap.add_argument("--extrapolate", type=float, default=48.0, help="hours to extrapolate to")
    ap.add_argument("--json", type=Path, default=None, help="write every figure to this file")
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--fresh", action="store_true", help="delete existing roots before running")
    mode.add_argument("--reuse", action="store_true", help="run nothing: read the roots' benchmark files")
    ap.add_argument("--keep", action="store_true", help="keep every output (default: trim each root)")
    args = ap.parse_args(argv)
    try:
        return bench(args)
    except BenchError as exc:
        sys.stdout.flush()
        print(exc, file=sys.stderr)
        return exc.status


def bench(args) -> int:
    hours = sorted(set(args.hours))
    if any(h <= 0 for h in hours):
        raise BenchError("--hours: every length must be positive")
    if args.cores < 1:
        raise BenchError("--cores must be at least 1")
    out = args.out.resolve()
    configfile = args.configfile if args.configfile.is_absolute() else Path.cwd() / args.configfile
    base = load_yaml(configfile)
    overrides = parse_set(args.set)
    flat = flatten(overrides)
    roots = {h: out / label(h) for h in hours}
    configs = {h: length_config(base, overrides, roots[h], h) for h in hours}

    walls: dict[float, float] = {}
    cores: dict[float, int | None] = dict.fromkeys(hours, args.cores)
    applied: dict[float, dict | None] = dict.fromkeys(hours, flat)  # None: unknown (--reuse, no record)
    if args.reuse:
        print(f"reusing {', '.join(str(roots[h]) for h in hours)} (nothing is run)")
        for h in hours:
            if not (roots[h] / "benchmarks").is_dir():
                raise BenchError(f"--reuse: {roots[h]}/benchmarks does not exist (run without --reuse first)")
            record = side_files(out, h)["record"]
            rec = json.loads(record.read_text()) if record.exists() else {}
            walls[h] = rec.get("wall_s", math.nan)
            cores[h] = rec.get("cores")
            applied[h] = rec.get("overrides")
            base_txt = f"base config {rec['configfile']}, " if "configfile" in rec else ""
            if applied[h] is None:
                print(f"{label(h)}: no {record.name}: overrides and invocation wall time unknown")
            else:
                print(f"{label(h)}: was run with {base_txt}{rec.get('cores')} core(s), overrides (--set):")
                print_overrides(applied[h])
        if args.set and any(a is not None and a != json.loads(json.dumps(flat)) for a in applied.values()):
            print("note: --set differs from what the roots were run with; the figures are the roots' runs")
    else:
        print(f"base config: {configfile}")
        print("overrides applied to every length (--set):")
        print_overrides(flat)
        check_config(configs[hours[0]], configfile)
        for h in hours:
            root = roots[h]
            if root.exists() and not args.fresh and (not root.is_dir() or any(root.iterdir())):
                raise BenchError(
                    f"{root} exists and is not empty: pass --fresh to delete it and rerun, "
                    "or --reuse to read its benchmark files"
                )
        out.mkdir(parents=True, exist_ok=True)
        print(f"{len(hours)} length(s), snakemake --cores {args.cores}, roots under {out}")
        for h in hours:
            if args.fresh:
                for path in [roots[h], *side_files(out, h).values()]:
                    if path.exists() or path.is_symlink():
                        remove_tree(path)
            walls[h] = run_length(h, configs[h], out, args.cores, overrides, configfile)

    stages: dict[float, dict[str, dict[str, float]]] = {}
    order: list[str] = []
    for h in hours:
        stages[h], written = read_benchmarks(roots[h])
        if not stages[h]:
            raise BenchError(f"no benchmark files in {roots[h]}/benchmarks")
        if h == hours[-1]:
            order = written
        if not args.reuse and not args.keep:
            trim(roots[h])
    seen = {name for per in stages.values() for name in per}
    names = [n for n in DAG_ORDER if n in seen]
    names += [n for n in order if n not in names]
    names += sorted(seen - set(names))

    target = args.extrapolate
    result_growth: dict[str, dict] = {}
    for metric in METRICS:
        rows = {}
        for name in names:
            times = [stages[h].get(name, {}).get(metric, math.nan) for h in hours]
            rows[name] = {"times": times, **growth(hours, times, target)}
        sums = [sum(stages[h][n].get(metric, 0.0) for n in stages[h]) for h in hours]
        rows[TOTAL] = {"times": sums, **growth(hours, sums, target)}
        shown = [*names, TOTAL]
        if metric == "s":
            w = [walls[h] for h in hours]
            rows[WALL] = {"times": w, **growth(hours, w, target)}
            shown.append(WALL)
        title = {
            "s": "Wall seconds per stage (benchmark 's')",
            "cpu_time": "CPU seconds per stage (benchmark 'cpu_time')",
        }[metric]
        print_table(title, shown, rows, hours, target)
        for name, row in rows.items():
            result_growth.setdefault(name, {})[metric] = {
                "exponent": row["exponent"],
                "extrapolated_s": row["extrapolated"],
                "exponent_last_two": row["exponent_last"],
                "extrapolated_last_two_s": row["extrapolated_last"],
            }

    print(
        f"\nb: exponent of a least-squares fit log t = a + b log hours over {len(hours)} length(s); "
        f"'{target:g} h est.' extrapolates it. The fit is only as good as the lengths measured"
        + (" (one length: no fit)." if len(hours) < 2 else ".")
        + " Every job pays a fixed start-up (interpreter, torch import: a few seconds), which"
        " flattens b at short lengths; wall 's' also carries the contention of jobs run side by side."
        " 'b last' is the exponent between the two longest lengths, where the rows dominate, and"
        f" '{target:g} h last' extrapolates that: the estimate to read for a longer log."
    )
    print(
        f"TOTAL is the CPU-serial cost (every stage one after another); the whole invocation ran "
        f"them on {'/'.join(str(c) for c in sorted(set(cores.values()), key=str))} core(s), "
        "with Snakemake's own start-up and bookkeeping."
    )
    flat_stages = [
        n
        for n in names
        if math.isfinite(e := result_growth[n]["cpu_time"]["exponent"]) and abs(e) < FLAT_EXPONENT
    ]
    if flat_stages:
        print(
            f"hardly depend on the log length (|b| < {FLAT_EXPONENT} in CPU time): {', '.join(flat_stages)}"
        )

    if args.json:
        res = {
            "configfile": str(configfile),
            "overrides": flat if not args.reuse else None,
            "cores": args.cores if not args.reuse else None,
            "mode": "reuse" if args.reuse else "run",
            "hours": hours,
            "extrapolate_hours": target,
            "machine": {
                "cpu_count": os.cpu_count(),
                "platform": platform.platform(),
                "python": platform.python_version(),
            },
            "lengths": {
                f"{h:g}": {
                    "results": str(roots[h]),
                    "overrides": applied[h],
                    "cores": cores[h],
                    "wall_s": walls[h],
                    "sum_s": sum(v.get("s", 0.0) for v in stages[h].values()),
                    "sum_cpu_time": sum(v.get("cpu_time", 0.0) for v in stages[h].values()),
                    "stages": {
                        n: {k: stages[h][n][k] for k in ("s", "cpu_time", "max_rss") if k in stages[h][n]}
                        for n in names
                        if n in stages[h]
                    },
                }
                for h in hours
            },
            "stage_order": names,
            "growth": result_growth,
        }
        write_json(args.json, clean_nan(res))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
