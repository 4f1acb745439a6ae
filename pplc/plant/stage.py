"""The ``simulate`` stage: raw logs of the embedded dredger (``docs/plant.md``).

Writes ``logs.parquet`` (timestamp + the channels), ``channels.csv`` (name,
unit, subsystem, description, alarms, role, concern), ``fig9.png``, one figure
per subsystem under ``subsystems/`` and ``summary.json``, the measured facts
of the run (alarm episodes per concern; stops: the procedure's forced stops
by kind with their seconds and the operator's own stepping stops and flushes;
swings, Cv percentiles, shares of time in the normal ranges, mass balance),
which are also its MLflow metrics.
"""

from __future__ import annotations

from dataclasses import dataclass

from pplc.params import param, section
from pplc.plant.params import PlantParams
from pplc.stage import Stage, StageResult


@dataclass(frozen=True)
class Params:
    """Simulated logs of the embedded dredger."""

    hours: float = param(
        12.0, "Length of the simulated logs in hours (1 Hz).", exclusive_minimum=0, maximum=240
    )
    seed: int = param(0, "Seed of the plant (soil fields, operator, sensors).", minimum=0, job=False)
    plant: PlantParams = section(
        PlantParams, "All parameters of the embedded dredger (the plant: section).", config="plant"
    )


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``simulate``: ``params.hours`` of 1 Hz logs with the plant seeded by ``seed``."""
    from pplc.plant.simulate import write_raw

    log(f"simulate: {params.hours:g} h of 1 Hz logs, seed {seed}")
    summary, artifacts = write_raw(outdir, params.hours, seed, params.plant)
    log(
        f"simulate: {summary['rows']} rows, {summary['n_channels']} channels, "
        f"{summary['alarm_episodes_total']} alarm episodes, {summary['seconds_total']:.1f} s"
    )
    numbers = {k: v for k, v in summary.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    metrics = {k: float(v) for k, v in numbers.items()}
    return StageResult(metrics=metrics, artifacts=artifacts)


STAGE = Stage(
    name="simulate",
    help="simulate raw logs with the embedded dredger (plant)",
    inputs={},
    params=Params,
    run=run,
)
