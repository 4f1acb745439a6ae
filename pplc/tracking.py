"""MLflow tracking: one parent run per workflow invocation, one child run per job.

The files under ``results/`` are the source of truth; MLflow mirrors them so
its UI can compare runs (improved vs conventional CNN, TD3 vs DDPG).

- Tracking URI: ``sqlite:///<absolute results root>/mlflow.db`` unless
  ``MLFLOW_TRACKING_URI`` is set (a team server). An absolute path, because a
  relative sqlite path breaks under ``snakemake --directory``.
- The workflow's ``onstart`` calls :func:`start_parent`, which creates the
  database and experiment once, before jobs fan out, and records the parent
  run id and the config hash in ``<results>/.mlflow/``. Each job then logs a child
  run (tag ``mlflow.parentRunId``) with tags rule, wildcards, config hash and
  git commit. ``MLFLOW_RUN_ID`` is never exported to jobs.
- Parallel jobs share one sqlite file: every call retries on
  ``database is locked``. Metrics go in batches (``log_batch``), curves as
  stepped metrics, one batch per job rather than one call per value.
- The experiment is tagged ``mlflow.experimentKind = custom_model_development``
  (set on an existing one that lacks it), so MLflow 3's UI treats it as
  model training, not as a GenAI app waiting for its first trace. MLflow
  3.18's sidebar switch (GenAI / Model training) still starts on GenAI in a
  fresh browser: the README's link adds ``?workflowType=machine_learning``,
  and sorts by run name (``orderByKey=attributes.run_name``), since the UI
  folds child runs under their parent only while sorted by date.
- A metric that is NaN or infinite is logged as it is (MLflow stores NaN and
  ±inf) and the run is tagged ``diverged=true``: a diverged run must not look
  like a run with a missing value. A value that is not a number at all is a
  bug in the stage and raises.
"""

from __future__ import annotations

import math
import os
import subprocess
import time
from pathlib import Path

from pplc.io import write_text

PARENT_FILE = Path(".mlflow") / "parent_run_id"
CONFIG_HASH_FILE = Path(".mlflow") / "config_hash"
_BATCH = 900  # MLflow accepts at most 1000 metrics per log_batch call
#: The experiment tag that makes MLflow 3's UI open on the training runs, not on its GenAI page.
EXPERIMENT_KIND = ("mlflow.experimentKind", "custom_model_development")


def tracking_uri(results_root) -> str:
    env = os.environ.get("MLFLOW_TRACKING_URI")
    if env:
        return env
    return f"sqlite:///{Path(results_root).resolve() / 'mlflow.db'}"


def _retry(fn, *args, attempts: int = 30, **kwargs):
    """Call ``fn`` and retry while sqlite reports a locked database."""
    delay = 0.2
    for i in range(attempts):
        try:
            return fn(*args, **kwargs)
        except Exception as exc:  # MlflowException wraps sqlalchemy's OperationalError
            if "locked" not in str(exc).lower() or i == attempts - 1:
                raise
            time.sleep(delay)
            delay = min(delay * 1.5, 3.0)


def client(results_root):
    os.environ.pop("MLFLOW_RUN_ID", None)
    from mlflow.tracking import MlflowClient

    return MlflowClient(tracking_uri=tracking_uri(results_root))


def ensure_experiment(results_root, experiment: str) -> str:
    """Create the store and experiment if missing; return the experiment id.

    The experiment carries ``mlflow.experimentKind`` = ``custom_model_development``
    (:data:`EXPERIMENT_KIND`): without it MLflow 3's UI guesses the kind, and
    for an experiment of plain runs it opens on its GenAI page ("Send your
    first trace") instead of the runs. An experiment made before the tag
    existed gets it here too, so an old ``mlflow.db`` opens the same way.
    """
    c = client(results_root)
    exp = _retry(c.get_experiment_by_name, experiment)
    if exp is None:
        artifacts = (Path(results_root).resolve() / "mlartifacts").as_uri()
        kwargs = {} if os.environ.get("MLFLOW_TRACKING_URI") else {"artifact_location": artifacts}
        try:
            return _retry(c.create_experiment, experiment, tags=dict([EXPERIMENT_KIND]), **kwargs)
        except Exception:
            exp = _retry(c.get_experiment_by_name, experiment)  # created concurrently
            if exp is None:
                raise
    if exp.tags.get(EXPERIMENT_KIND[0]) is None:  # a user's own choice of kind is left alone
        _retry(c.set_experiment_tag, exp.experiment_id, *EXPERIMENT_KIND)
    return exp.experiment_id


def git_commit() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            cwd=Path(__file__).resolve().parent,
        )
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def start_parent(results_root, experiment: str, config_hash: str, run_name: str = "workflow") -> str:
    """Create the parent run of one workflow invocation and record its id."""
    c = client(results_root)
    exp_id = ensure_experiment(results_root, experiment)
    tags = {"config_hash": config_hash, "git_commit": git_commit(), "kind": "workflow"}
    run = _retry(c.create_run, exp_id, run_name=run_name, tags=tags)
    for name, value in ((PARENT_FILE, run.info.run_id), (CONFIG_HASH_FILE, config_hash)):
        write_text(Path(results_root) / name, value + "\n")
    return run.info.run_id


def _recorded(results_root, name: Path) -> str | None:
    path = Path(results_root) / name
    return path.read_text().strip() if path.exists() else None


def parent_run_id(results_root) -> str | None:
    """The parent run of the current workflow invocation, if one was started."""
    return _recorded(results_root, PARENT_FILE)


def end_parent(results_root, status: str = "FINISHED") -> None:
    run_id = parent_run_id(results_root)
    if run_id:
        _retry(client(results_root).set_terminated, run_id, status)


def log_job(
    results_root,
    experiment: str,
    rule: str,
    *,
    wildcards: dict | None = None,
    config_hash: str = "",
    params: dict | None = None,
    metrics: dict | None = None,
    curves: dict | None = None,
    artifacts: list | None = None,
    parent: str | None = None,
    extra_tags: dict | None = None,
) -> str:
    """Log one job as a child run of the current workflow run; return its id.

    ``metrics`` maps names to floats; ``curves`` maps names to sequences logged
    with ``step`` = index (per epoch or per episode); ``artifacts`` are paths.
    ``parent`` nests the run under another than the workflow's (a job's own
    run, for its per-seed runs); ``extra_tags`` are added to the run's tags.
    """
    from mlflow.entities import Metric, Param

    now = int(time.time() * 1000)  # values checked before a run exists, so a bug leaves no half-run
    entries = [Metric(k, _number(k, v), now, 0) for k, v in (metrics or {}).items()]
    for k, values in (curves or {}).items():
        entries += [Metric(k, _number(k, v), now, i) for i, v in enumerate(values)]
    c = client(results_root)
    exp_id = ensure_experiment(results_root, experiment)
    wildcards = dict(wildcards or {})
    config_hash = config_hash or _recorded(results_root, CONFIG_HASH_FILE) or ""
    wc_text = ",".join(f"{k}={v}" for k, v in sorted(wildcards.items()))
    tags = {"rule": rule, "wildcards": wc_text, "config_hash": config_hash, "git_commit": git_commit()}
    tags.update({f"wildcard.{k}": str(v) for k, v in wildcards.items()})
    tags.update(extra_tags or {})
    parent = parent or parent_run_id(results_root)
    if parent:
        tags["mlflow.parentRunId"] = parent
    name = rule + (f"[{wc_text}]" if wc_text else "") + (f"/{tags['child']}" if "child" in tags else "")
    run_id = _retry(c.create_run, exp_id, run_name=name, tags=tags).info.run_id

    if any(not math.isfinite(m.value) for m in entries):
        _retry(c.set_tag, run_id, "diverged", "true")
    plist = [Param(k, str(v)[:6000]) for k, v in _flatten(params or {}).items()]
    for i in range(0, len(plist), 100):  # MLflow: at most 100 params per batch
        _retry(c.log_batch, run_id, params=plist[i : i + 100])
    for i in range(0, len(entries), _BATCH):
        _retry(c.log_batch, run_id, metrics=entries[i : i + _BATCH])
    for path in artifacts or []:
        if Path(path).is_file():
            _retry(c.log_artifact, run_id, str(path))
    _retry(c.set_terminated, run_id, "FINISHED")
    return run_id


def _number(name: str, v) -> float:
    """A metric value as a float (NaN and ±inf kept); anything else is a bug in the stage."""
    if v is None or isinstance(v, (str, bytes)):
        raise TypeError(f"metric {name!r} is {v!r}, not a number")
    return float(v)


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out
