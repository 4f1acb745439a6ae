"""Command line: ``python -m pplc <stage> INPUTS... OUTDIR [options]``, one generic path for every stage.

The Snakemake rules call these commands (torch never loads in the scheduler);
users can run a stage alone, e.g. ``python -m pplc ingest logs.csv out/
--timestamp time --target cv --action swing`` to check a file before a long
run. Each stage's arguments come from its declaration (:mod:`pplc.stage`):
required inputs are positional, optional ones and lists of files are options, and every parameter
of its ``Params`` is an option documented in ``--help`` (``--params JSON``
sets several at once; an explicit option wins).

Errors: a mistake in what the user handed in (:class:`~pplc.io.UserInputError`)
ends with one line on stderr and exit status 2. Anything else is a bug and
shows its traceback. If MLflow logging fails after a stage wrote its outputs,
the job warns and keeps them (exit 0).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import yaml

from pplc import params as P
from pplc import stages
from pplc.io import UserInputError
from pplc.stage import Stage, StageResult

EXIT_USER_ERROR = 2


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _option(name: str) -> str:
    return "--" + name.replace("_", "-")


def _add_tracking(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("MLflow tracking (set by the workflow)")
    g.add_argument(
        "--track", metavar="RESULTS", help="log a child run to the MLflow store of this results root"
    )
    g.add_argument("--experiment", default="pplc")
    g.add_argument("--rule", help="rule name (tag)")
    g.add_argument("--wildcards", default="", help="k=v,k=v (tag)")
    g.add_argument("--config-hash", default="", help="hash of the config (tag; default: the workflow run's)")


def _add_stage(sub, stage: Stage) -> None:
    p = sub.add_parser(stage.name, help=stage.help, description=stage.help)
    for name, spec in stage.inputs.items():
        if spec.many:  # an option, so that a stage may take several lists of files
            p.add_argument(
                _option(name),
                type=Path,
                nargs="+",
                metavar="PATH",
                required=not spec.optional,
                help=spec.help,
            )
        elif spec.optional or spec.scratch:
            p.add_argument(_option(name), type=Path, metavar="PATH", help=spec.help)
        else:
            p.add_argument(name, type=Path, help=spec.help)
    p.add_argument("outdir", type=Path, help="folder the stage writes its outputs to")
    p.add_argument("--seed", type=int, default=0, help="seed of everything random (default 0)")
    p.add_argument("--threads", type=int, default=1, help="threads the stage may use (default 1)")
    g = p.add_argument_group(f"{stage.name} parameters (also settable together as --params JSON)")
    g.add_argument("--params", metavar="JSON", help="parameters as one JSON object")
    hints = P._hints(stage.params)
    for f in P.job_fields(stage.params):
        if P.dataclasses.is_dataclass(hints[f.name]):
            continue  # nested sections (the plant's) only through --params / --config
        g.add_argument(
            _option(f.name), dest=f"param_{f.name}", metavar="VALUE", help=P.help_line(f, stage.params)
        )
    _add_tracking(p)
    p.set_defaults(stage=stage)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m pplc",
        description="PPLC: offline learning of a CSD swing-speed controller. Stages of the workflow:",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="STAGE")
    for stage in stages.all_stages():
        _add_stage(sub, stage)

    p = sub.add_parser("track", help="start or end the workflow's parent MLflow run")
    p.add_argument("action", choices=["start", "end", "fail"])
    p.add_argument("--results", required=True, type=Path)
    p.add_argument("--experiment", default="pplc")
    p.add_argument("--config-hash", default="")
    p.set_defaults(stage=None)

    from pplc.controller import advise  # argument parsing only; the controllers load when it runs

    advise.add_parser(sub)
    return parser


# --------------------------------------------------------------------------- #
def _json_params(text: str | None) -> dict:
    if not text:
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise UserInputError(f"--params is not valid JSON: {exc}") from None
    if not isinstance(value, dict):
        raise UserInputError("--params must be a JSON object")
    return value


def stage_params(stage: Stage, args):
    """``--params`` JSON, overridden by explicit options, validated against ``stage.params``."""
    values = _json_params(args.params)
    for f in P.job_fields(stage.params):
        text = getattr(args, f"param_{f.name}", None)
        if text is not None:
            try:
                values[f.name] = yaml.safe_load(text)
            except yaml.YAMLError:
                values[f.name] = text
    rule_only = [f.name for f in P.fields(stage.params) if not f.metadata.get("job", True)]
    for name in rule_only:
        if name in values:
            raise UserInputError(f"'{stage.section}.{name}' is set by the workflow rule, not a job parameter")
    return P.parse(stage.params, values, stage.section)


def stage_inputs(stage: Stage, args) -> dict[str, Path | list[Path]]:
    """The declared inputs that were given; a missing required one or file is one line."""
    inputs = {}
    for name, spec in stage.inputs.items():
        value = getattr(args, name)
        if value is None:
            continue
        if not spec.scratch:
            for path in value if spec.many else [value]:
                if not Path(path).exists():
                    raise UserInputError("file not found", file=path)
        inputs[name] = value
    return inputs


def run_stage(stage: Stage, args) -> tuple[StageResult, object]:
    params = stage_params(stage, args)
    inputs = stage_inputs(stage, args)
    if args.threads < 1:
        raise UserInputError(f"--threads must be at least 1, got {args.threads}")
    result = stage.run(inputs, args.outdir, params, seed=args.seed, threads=args.threads, log=_log)
    if not isinstance(result, StageResult):
        raise TypeError(f"stage {stage.name} returned {type(result).__name__}, not a StageResult")
    return result, params


def _track(args, stage: Stage, result: StageResult, params, seconds: float) -> None:
    """Log the job as a child MLflow run; a failure warns and keeps the outputs."""
    if not args.track:
        return
    try:
        from pplc import tracking

        wildcards = dict(kv.split("=", 1) for kv in args.wildcards.split(",") if "=" in kv)
        job_params = {**P.as_dict(params), "seed": args.seed, "threads": args.threads, **result.params}
        job = tracking.log_job(
            args.track,
            args.experiment,
            args.rule or stage.name,
            wildcards=wildcards,
            config_hash=args.config_hash,
            params=job_params,
            metrics={**result.metrics, "seconds": seconds},
            curves=result.curves,
            artifacts=result.artifacts,
        )
        for name, child in result.children.items():
            tracking.log_job(
                args.track,
                args.experiment,
                args.rule or stage.name,
                wildcards=wildcards,
                config_hash=args.config_hash,
                params={**job_params, **child.params},
                metrics=child.metrics,
                curves=child.curves,
                artifacts=child.artifacts,
                parent=job,
                extra_tags={"child": name},
            )
    except Exception as exc:  # the outputs are written and valid; tracking is a mirror of them
        _log(f"warning: MLflow logging failed ({type(exc).__name__}: {exc}); the outputs are kept")


def _cmd_track(args) -> None:
    from pplc import tracking

    if args.action == "start":
        run_id = tracking.start_parent(args.results, args.experiment, args.config_hash)
        _log(f"mlflow: parent run {run_id} at {tracking.tracking_uri(args.results)}")
    else:
        tracking.end_parent(args.results, "FINISHED" if args.action == "end" else "FAILED")


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    start = time.perf_counter()
    try:
        if args.stage is None and getattr(args, "handler", None) is not None:
            return args.handler(args)  # a command that is not a stage (advise)
        if args.stage is None:
            _cmd_track(args)
            return 0
        result, params = run_stage(args.stage, args)
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    _track(args, args.stage, result, params, time.perf_counter() - start)
    return 0
