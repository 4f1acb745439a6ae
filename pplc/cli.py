"""Command line: ``python -m pplc <stage> ...``; each stage calls one function.

The Snakemake rules call these commands (torch never loads in the scheduler);
users can run a stage alone, e.g. ``python -m pplc ingest logs.csv out/
--timestamp time --target cv --action swing`` to check a file before a long
run. A mistake in what the user handed in ends with one line on stderr and
exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from pplc.io import UserInputError

EXIT_USER_ERROR = 2


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _add_tracking(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("MLflow tracking (set by the workflow)")
    g.add_argument(
        "--track", metavar="RESULTS", help="log a child run to the MLflow store of this results root"
    )
    g.add_argument("--experiment", default="pplc")
    g.add_argument("--rule", help="rule name (tag)")
    g.add_argument("--wildcards", default="", help="k=v,k=v (tag)")
    g.add_argument("--config-hash", default="", help="hash of the config (tag; default: the workflow run's)")


def _params(text: str | None) -> dict:
    if not text:
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise UserInputError(f"--params is not valid JSON: {exc}") from None
    if not isinstance(value, dict):
        raise UserInputError("--params must be a JSON object")
    return value


def _track(args, result: dict, seconds: float) -> None:
    if not args.track:
        return
    from pplc import tracking

    wildcards = dict(kv.split("=", 1) for kv in args.wildcards.split(",") if "=" in kv)
    metrics = dict(result.get("metrics", {}))
    metrics["seconds"] = seconds
    tracking.log_job(
        args.track,
        args.experiment,
        args.rule or args.command,
        wildcards=wildcards,
        config_hash=args.config_hash,
        params=result.get("params"),
        metrics=metrics,
        curves=result.get("curves"),
        artifacts=result.get("artifacts"),
    )


# ---------------------------------------------------------------------------
# Stages
# ---------------------------------------------------------------------------


def cmd_simulate(args) -> dict:
    from pplc.plant import write_raw

    plant = {}
    if args.config:
        from pplc.config import load_config

        plant = load_config(args.config).get("plant", {})
    plant.update(_params(args.params))
    return write_raw(args.outdir, hours=args.hours, seed=args.seed, plant_config=plant)


def cmd_ingest(args) -> dict:
    from pplc.ingest import IngestParams, Roles, ingest, min_rows_for, roles_from_table

    if args.target and args.action:
        safety = {
            k: getattr(args, k) for k in ("density", "cutter_current", "pump_current", "vacuum", "velocity")
        }
        roles = Roles(
            timestamp=args.timestamp,
            target=args.target,
            action=args.action,
            safety={k: v for k, v in safety.items() if v},
        )
    elif args.channels:
        roles = roles_from_table(args.channels)
        roles.timestamp = args.timestamp
    else:
        raise UserInputError("give --target and --action, or a channel table with --channels")
    raw = _params(args.params)
    unknown = set(raw) - set(IngestParams.__dataclass_fields__)
    if unknown:
        raise UserInputError(f"unknown ingest parameter '{sorted(unknown)[0]}'")
    params = IngestParams(**raw)
    params.min_rows = max(params.min_rows, min_rows_for(args.window, args.train_fraction))
    return ingest(args.logs, args.outdir, roles, params, channels_path=args.channels, log=_log)


def _stage_params(args, fields) -> dict:
    """--params JSON restricted to known keys (the config schema checks them first)."""
    raw = _params(args.params)
    unknown = set(raw) - set(fields)
    if unknown:
        raise UserInputError(f"unknown {args.command} parameter '{sorted(unknown)[0]}'")
    return raw


def cmd_screen(args) -> dict:
    from pplc.screen import run_screen

    fields = (
        "pearson_threshold",
        "mic_threshold",
        "mic_alpha",
        "mic_c",
        "mic_backend",
        "max_drift",
        "threads",
    )
    params = _stage_params(args, fields)
    params["threads"] = args.threads or params.get("threads", 1)
    return run_screen(args.clean, args.outdir, train_fraction=args.train_fraction, log=_log, **params)


def cmd_sdae(args) -> dict:
    from pplc.sdae import run_sdae

    params = _params(args.params)
    threads = args.threads or params.get("threads", 1)
    params.pop("threads", None)
    try:
        return run_sdae(
            args.clean / "logs.parquet",
            args.selected,
            args.outdir,
            params,
            seed=args.seed,
            threads=threads,
            train_fraction=args.train_fraction,
            log=_log,
        )
    except KeyError as exc:  # an unknown hyper-parameter
        raise UserInputError(str(exc.args[0])) from None


def cmd_dynamics(args) -> dict:
    from pplc.dynamics import run_dynamics

    params = _params(args.params)
    try:
        return run_dynamics(
            args.sdae,
            args.outdir,
            args.arch,
            params,
            seed=args.seed,
            window=args.window,
            threads=args.threads,
            log=_log,
        )
    except KeyError as exc:  # an unknown hyper-parameter
        raise UserInputError(str(exc.args[0])) from None


def cmd_dynamics_compare(args) -> dict:
    import pandas as pd

    from pplc.dynamics import plot_fig11_compare
    from pplc.io import save_figure

    curves = {path.parent.name: pd.read_csv(path) for path in args.curves}
    save_figure(args.out, plot_fig11_compare(curves))
    return {"artifacts": [args.out]}


def cmd_som(args) -> dict:
    from pplc.som import run_som

    return run_som(
        args.clean,
        args.selected,
        args.outdir,
        _params(args.params),
        seed=args.seed,
        train_fraction=args.train_fraction,
        log=_log,
    )


def cmd_reward(args) -> dict:
    from pplc.reward import run_reward

    return run_reward(
        args.clean,
        args.selected,
        args.som,
        args.outdir,
        _params(args.params),
        train_fraction=args.train_fraction,
        log=_log,
    )


def cmd_track(args) -> dict:
    from pplc import tracking

    if args.action == "start":
        run_id = tracking.start_parent(args.results, args.experiment, args.config_hash)
        _log(f"mlflow: parent run {run_id} at {tracking.tracking_uri(args.results)}")
    else:
        tracking.end_parent(args.results, "FINISHED" if args.action == "end" else "FAILED")
    return {}


# ---------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m pplc",
        description="PPLC: offline learning of a CSD swing-speed controller. Stages of the workflow:",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="STAGE")

    p = sub.add_parser("simulate", help="simulate raw logs with the embedded dredger (plant)")
    p.add_argument("outdir", type=Path)
    p.add_argument("--hours", type=float, default=12.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--config", type=Path, help="config.yaml whose plant: section sets the vessel")
    p.add_argument("--params", help="plant parameters as JSON (override the config)")
    _add_tracking(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("ingest", help="clean raw logs (CSV/Parquet) into 1 Hz segments")
    p.add_argument("logs", type=Path, help="CSV or Parquet file")
    p.add_argument("outdir", type=Path)
    p.add_argument("--timestamp", default="timestamp", help="timestamp column")
    p.add_argument("--target", help="slurry concentration column")
    p.add_argument("--action", help="swing-speed column")
    for concern in ("density", "cutter_current", "pump_current", "vacuum", "velocity"):
        p.add_argument(f"--{concern.replace('_', '-')}", dest=concern, help=f"safety channel: {concern}")
    p.add_argument("--channels", type=Path, help="channel table CSV (roles, units, alarms)")
    p.add_argument("--window", type=int, default=7, help="history length the later stages need")
    p.add_argument("--train-fraction", type=float, default=0.8)
    p.add_argument("--params", help="ingest parameters as JSON")
    _add_tracking(p)
    p.set_defaults(func=cmd_ingest)

    p = sub.add_parser("screen", help="Pearson + MIC screening of channels (source §3.1.1, Fig. 10)")
    p.add_argument("clean", type=Path, help="ingest's output folder (logs.parquet, report.json)")
    p.add_argument("outdir", type=Path)
    p.add_argument("--train-fraction", type=float, default=0.8)
    p.add_argument("--threads", type=int, default=0, help="cores for MIC (default: from --params, else 1)")
    p.add_argument("--params", help="screen parameters as JSON")
    _add_tracking(p)
    p.set_defaults(func=cmd_screen)

    p = sub.add_parser("sdae", help="stacked denoising autoencoder to 7 codes (source §3.1.2, Table 1)")
    p.add_argument("clean", type=Path, help="ingest's output folder")
    p.add_argument("selected", type=Path, help="screen's selected.json")
    p.add_argument("outdir", type=Path)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--train-fraction", type=float, default=0.8)
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--params", help="SDAE hyper-parameters as JSON")
    _add_tracking(p)
    p.set_defaults(func=cmd_sdae)

    p = sub.add_parser("dynamics", help="CNN dynamics model, improved or conventional (source §3.2, Table 2)")
    p.add_argument("sdae", type=Path, help="sdae's output folder (codes.parquet, model.pt)")
    p.add_argument("outdir", type=Path)
    p.add_argument("--arch", choices=["improved", "conventional"], default="improved")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--window", type=int, default=7)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--params", help="hyper-parameters as JSON")
    _add_tracking(p)
    p.set_defaults(func=cmd_dynamics)

    p = sub.add_parser("dynamics-compare", help="Fig. 11 of both architectures side by side")
    p.add_argument("curves", type=Path, nargs="+", help="curve.csv of each arch (folder name = arch)")
    p.add_argument("--out", type=Path, required=True, help="figure path (PNG)")
    _add_tracking(p)
    p.set_defaults(func=cmd_dynamics_compare)

    p = sub.add_parser("som", help="SOM indicator extraction, contribution degrees (source §4.3.1, Table 3)")
    p.add_argument("clean", type=Path, help="ingest's output folder")
    p.add_argument("selected", type=Path, help="screen's selected.json")
    p.add_argument("outdir", type=Path)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--train-fraction", type=float, default=0.8)
    p.add_argument("--params", help="SOM parameters as JSON")
    _add_tracking(p)
    p.set_defaults(func=cmd_som)

    p = sub.add_parser("reward", help="safety-aware reward spec and operator baseline (source §4.3.2)")
    p.add_argument("clean", type=Path, help="ingest's output folder")
    p.add_argument("selected", type=Path, help="screen's selected.json")
    p.add_argument("som", type=Path, help="som's output folder")
    p.add_argument("outdir", type=Path)
    p.add_argument("--train-fraction", type=float, default=0.8)
    p.add_argument("--params", help="reward parameters as JSON")
    _add_tracking(p)
    p.set_defaults(func=cmd_reward)

    p = sub.add_parser("track", help="start or end the workflow's parent MLflow run")
    p.add_argument("action", choices=["start", "end", "fail"])
    p.add_argument("--results", required=True, type=Path)
    p.add_argument("--experiment", default="pplc")
    p.add_argument("--config-hash", default="")
    p.set_defaults(func=cmd_track, track=None)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    start = time.perf_counter()
    try:
        result = args.func(args) or {}
        _track(args, result, time.perf_counter() - start)
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except FileNotFoundError as exc:  # an input path that does not exist
        print(f"error: {exc.filename or exc}: file not found", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    return 0
