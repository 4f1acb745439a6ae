"""The stage contract: every stage of the workflow is declared and run the same way.

A stage module (``pplc/ingest.py``, ``pplc/screen.py``, ``pplc/sdae/stage.py``
...) holds, and imports nothing heavy (torch) at module level:

- ``Params``: a frozen dataclass of :func:`pplc.params.param` fields, the one
  source of the stage's defaults, types, ranges and docs (the config schema is
  generated from it);
- ``run(inputs, outdir, params, *, seed, threads, log) -> StageResult``:
  ``inputs`` maps each declared input name to the file the rule handed in;
  ``outdir`` is where it writes its declared outputs; ``params`` is a
  ``Params``; ``log`` takes one progress line;
- ``STAGE = Stage(...)``: its name, one line of help, its inputs, ``Params``
  and ``run``.

The CLI (:mod:`pplc.cli`) is one generic path for all of them: parse the
arguments, check the inputs exist, validate ``--params`` against ``Params``,
call ``run`` and log the :class:`StageResult` to MLflow. ``docs/architecture.md``
shows a minimal stage to copy.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class StageResult:
    """What a stage hands back for tracking; its files under ``outdir`` are the source of truth.

    ``metrics`` are numbers (NaN allowed: it reaches MLflow as NaN and tags the
    run ``diverged``); ``params`` what to record as MLflow params (nested dicts
    are flattened with dots); ``artifacts`` files to attach; ``curves`` series
    logged with ``step`` = index (per epoch or per episode); ``children``
    named results logged as runs nested under the job's run (the agent stage:
    one per seed, so MLflow compares seeds and algorithms side by side).
    """

    metrics: dict[str, float] = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    artifacts: list[Path] = field(default_factory=list)
    curves: dict[str, list[float]] = field(default_factory=dict)
    children: dict[str, StageResult] = field(default_factory=dict)  # e.g. one run per seed, nested in MLflow


@dataclass(frozen=True)
class Input:
    """One file (or, with ``many``, several files) a stage reads, handed in by the rule.

    ``optional`` inputs may be absent. ``scratch`` marks a folder the stage may
    create and keep between attempts (a resume cache or a checkpoint): it is
    handed in like an input but deliberately not a Snakemake output, because
    Snakemake deletes a job's outputs before it reruns the job.
    """

    help: str
    optional: bool = False
    many: bool = False
    scratch: bool = False


@dataclass(frozen=True)
class Stage:
    """A stage's declaration: what the CLI and the rule need to call it."""

    name: str
    help: str
    inputs: dict[str, Input]
    params: type
    run: Callable[..., StageResult]
    threads: bool = False  # whether the stage uses more than one thread when given them
    config_section: str | None = None  # its section of config.yaml, if not its name (``agent``: ``agents``)

    @property
    def section(self) -> str:
        """The config section holding this stage's keys (and the prefix of their messages)."""
        return self.config_section or self.name


#: Inputs many stages share (the clean logs with their data facts, the channel table, the selection).
CLEAN_LOGS = Input("ingest's clean logs.parquet (with split and run)")
CHANNEL_TABLE = Input("ingest's channels.csv (roles, units, alarm limits)")
SELECTED = Input("screen's selected.json")
