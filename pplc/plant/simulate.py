"""The embedded default data: simulate the operator dredging, write the raw logs.

:func:`simulate_logs` runs :class:`~pplc.plant.operator.Operator` on
:class:`~pplc.plant.core.Plant` second by second (the same plant step the
environment uses) and returns the logs and the channel table;
:func:`write_raw` also writes them to disk with the figures and returns a
summary of measured facts.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from pplc.channels import SAFETY_CONCERNS
from pplc.io import atomic_path, write_csv, write_json, write_parquet
from pplc.plant.core import ALARM_OUTPUTS, Plant
from pplc.plant.instruments import CHANNEL_NAMES, CHANNELS, channel_table
from pplc.plant.operator import FLUSH, STEP_STOP, Operator
from pplc.plant.params import LOG_START, PlantParams
from pplc.plant.physics import Y
from pplc.plant.procedure import ANCHOR_MOVE, CARRIAGE_RESET, KINDS
from pplc.plant.sensors import INST_SPIKES, INST_STUCK

#: Alarm exceedances closer than this are one episode (s).
ALARM_EPISODE_GAP_S = 10
#: A Cv oscillation peak stands out by this much (Cv %) and comes this long after the last (s).
OSC_PROMINENCE_PCT = 2.0
OSC_MIN_DISTANCE_S = 30


@dataclass
class Simulation:
    """Everything one log run produced: logs, channel table, ground truth, operator, timing."""

    logs: pd.DataFrame
    channels: pd.DataFrame
    truth: np.ndarray  # (rows, len(Y)) physics outputs per log row
    operator: Operator
    plant: Plant
    fault_rows: dict = field(default_factory=dict)
    seconds: float = 0.0

    def truth_frame(self) -> pd.DataFrame:
        """Ground truth as a DataFrame with the ``Y`` names."""
        return pd.DataFrame(self.truth, columns=[m.name for m in Y])


def n_rows(hours: float) -> int:
    rows = int(round(float(hours) * 3600.0))
    if rows < 1:
        raise ValueError(f"hours must give at least one 1 Hz row, got {hours}")
    return rows


def run_simulation(hours: float, seed: int, params: PlantParams | None = None) -> Simulation:
    """Run the operator on the plant for ``hours`` at 1 Hz (seeded); keep the ground truth."""
    t0 = time.perf_counter()
    params = params or PlantParams()
    rows = n_rows(hours)
    plant = Plant(params, seed, sensor_faults=True)
    operator = Operator(params, seed)
    data = np.empty((rows, len(CHANNEL_NAMES)))
    truth = np.empty((rows, len(Y)))
    obs = plant.observation
    for k in range(rows):
        sp = operator.act(obs, k)[0]
        obs = plant.step(sp)
        data[k] = obs
        truth[k] = plant.y
    index = pd.date_range(pd.Timestamp(LOG_START), periods=rows, freq="s")
    logs = pd.DataFrame(data, columns=list(CHANNEL_NAMES))
    logs.insert(0, "timestamp", index.as_unit("ns"))
    sim = Simulation(
        logs=logs,
        channels=channel_table(params),
        truth=truth,
        operator=operator,
        plant=plant,
        fault_rows={
            "spike_samples": int(plant.inst[INST_SPIKES]),
            "stuck_samples": int(plant.inst[INST_STUCK]),
        },
    )
    sim.seconds = time.perf_counter() - t0
    return sim


def simulate_logs(
    hours: float, seed: int, params: PlantParams | None = None
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Raw logs (``timestamp`` + channels, 1 Hz from 2024-01-01) and the channel table."""
    sim = run_simulation(hours, seed, params)
    return sim.logs, sim.channels


# ------------------------------------------------------------------ summary
def episodes(mask: np.ndarray, gap: int = ALARM_EPISODE_GAP_S) -> list[tuple[int, int]]:
    """Runs of True as (start, end exclusive); runs closer than ``gap`` samples merge."""
    mask = np.asarray(mask, bool)
    if not mask.any():
        return []
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    out = [(int(starts[0]), int(ends[0]))]
    for s, e in zip(starts[1:], ends[1:], strict=True):
        if s - out[-1][1] < gap:
            out[-1] = (out[-1][0], int(e))
        else:
            out.append((int(s), int(e)))
    return out


def alarm_masks(truth: np.ndarray, params: PlantParams) -> dict[str, np.ndarray]:
    """Per concern, where the noise-free measurement is beyond its alarm."""
    from pplc.plant.instruments import alarm_limits

    lim = alarm_limits(params)
    out = {}
    for concern in SAFETY_CONCERNS:
        v = truth[:, ALARM_OUTPUTS[concern]]
        lo, hi = lim[concern]
        out[concern] = v < lo if not math.isnan(lo) else v > hi
    return out


def cv_oscillation_period_s(cv_pct: np.ndarray, dredging: np.ndarray) -> float:
    """Mean time between Cv peaks (prominence OSC_PROMINENCE_PCT) while dredging, s."""
    from scipy.signal import find_peaks

    peaks, _ = find_peaks(cv_pct, prominence=OSC_PROMINENCE_PCT, distance=OSC_MIN_DISTANCE_S)
    peaks = peaks[dredging[peaks]]
    return float(dredging.sum() / len(peaks)) if len(peaks) else float("nan")


def summarize(sim: Simulation, params: PlantParams | None = None) -> dict:
    """JSON-able measured facts of a run (for MLflow metrics and the report)."""
    params = params or sim.plant.params
    tr = sim.truth
    rows = tr.shape[0]
    out: dict = {
        "rows": rows,
        "n_channels": len(CHANNEL_NAMES),
        "n_excavation_channels": sum(c.excavation for c in CHANNELS),
        "hours": rows / 3600.0,
        "seed": sim.plant.seed,
        "seconds_simulate": round(sim.seconds, 3),
    }
    total = 0
    for concern, mask in alarm_masks(tr, params).items():
        ep = episodes(mask)
        out[f"alarm_episodes_{concern}"] = len(ep)
        out[f"alarm_seconds_{concern}"] = int(mask.sum())
        total += len(ep)
    out["alarm_episodes_total"] = total
    out["blockages"] = int(tr[-1, Y.BLOCKAGES])
    out["blocked_seconds"] = int((tr[:, Y.BLOCKED] > 0).sum())
    # stops: the procedure's (forced on the plant, whatever the setpoint) and the operator's own
    proc = sim.plant.procedure
    for kind in KINDS:
        out[f"forced_stops_{kind}"] = sum(k == kind for k, _, _ in proc.events)
        out[f"forced_stop_seconds_{kind}"] = int(proc.held_s[kind])
    out["forced_stop_seconds_total"] = int(sum(proc.held_s.values()))
    out["anchor_moves"] = out[f"forced_stops_{ANCHOR_MOVE}"]
    counts = sim.operator.counts()
    own_s = sim.operator.stop_seconds(until=rows)
    out["stepping_stops"] = counts[STEP_STOP]  # the operator's own, by chance at arc ends
    out["stepping_stop_seconds"] = int(round(own_s[STEP_STOP]))
    out["flushes"] = counts[FLUSH]
    out["flush_seconds"] = int(round(own_s[FLUSH]))
    out["attention_lapses"] = counts["lapse"]
    out["operator_seen_carriage_resets"] = counts[CARRIAGE_RESET]
    out["operator_seen_anchor_moves"] = counts[ANCHOR_MOVE]
    out["swings"] = int(tr[-1, Y.REVERSALS])
    out["carriage_resets"] = int(tr[-1, Y.CARRIAGE_RESETS])
    out["operator_aggressiveness"] = round(sim.operator.aggressiveness, 4)
    out["operator_attention"] = round(sim.operator.attention, 4)
    cv = 100.0 * tr[:, Y.CV_DENS]
    dredging = tr[:, Y.SETPOINT_M_MIN] > 0.0
    out["cv_mean_pct"] = float(cv.mean())
    out["cv_p10_pct"], out["cv_p50_pct"], out["cv_p90_pct"] = (
        float(x) for x in np.percentile(cv, [10, 50, 90])
    )
    out["share_cv_10_20"] = float(((cv >= 10) & (cv <= 20)).mean())
    out["cv_oscillation_period_s"] = cv_oscillation_period_s(cv, dredging)
    out["share_dredging"] = float(dredging.mean())
    out["share_swinging"] = float((tr[:, Y.SWING_SPEED_M_MIN] > 0.0).mean())
    normal = {
        "velocity": (Y.VELOCITY_M_S, 4.5, 5.8),
        "density": (Y.DENSITY_T_M3, 1.10, 1.40),
        "vacuum": (Y.VACUUM_KPA, 30.0, 60.0),
        "insitu_production": (None, 800.0, 2000.0),
        "swing_speed": (Y.SETPOINT_M_MIN, 6.0, 16.0),
        "pump_current": (Y.LP_CURRENT_A, 130.0, 170.0),
        "cutter_current": (Y.CUTTER_CURRENT_A, 80.0, 150.0),
    }
    insitu = tr[:, Y.PRODUCTION_M3_H] / (1.0 - params.soil.porosity)  # solids delivered, as cut volume
    for name, (yi, lo, hi) in normal.items():
        v = insitu if yi is None else tr[:, yi]
        out[f"share_normal_{name}"] = float(((v >= lo) & (v <= hi)).mean())
        out[f"share_normal_{name}_dredging"] = (
            float(((v >= lo) & (v <= hi))[dredging].mean()) if dredging.any() else 0.0
        )
    out["production_total_m3"] = float(tr[-1, Y.PRODUCTION_TOTAL_M3])
    solids_in = tr[-1, Y.SOLIDS_IN_M3] - tr[0, Y.SOLIDS_IN_M3]
    solids_out = tr[-1, Y.SOLIDS_OUT_M3] - tr[0, Y.SOLIDS_OUT_M3]
    d_inv = tr[-1, Y.INVENTORY_M3] - tr[0, Y.INVENTORY_M3]
    out["mass_balance_rel_error"] = float(abs(solids_in - solids_out - d_inv) / max(solids_in, 1e-9))
    data = sim.logs.drop(columns="timestamp").to_numpy()
    nan = np.isnan(data)
    out["nan_share"] = float(nan.mean())
    out["dropouts"] = int(sum(len(episodes(nan[:, j], gap=1)) for j in range(nan.shape[1])))
    out.update(sim.fault_rows)
    return out


# ------------------------------------------------------------------ writing
def write_raw(outdir, hours: float, seed: int, params: PlantParams | None = None) -> tuple[dict, list[Path]]:
    """Simulate and write ``logs.parquet``, ``channels.csv``, ``fig9.png``, ``subsystems/<name>.png``
    and ``summary.json``.

    Returns the summary (:func:`summarize`, plus ``seconds_total``) and the
    paths of the figures and the summary (MLflow artifacts).
    """
    from pplc.plant import figures

    t0 = time.perf_counter()
    params = params or PlantParams()
    sim = run_simulation(hours, seed, params)
    out = Path(outdir)
    write_parquet(out / "logs.parquet", sim.logs)
    write_csv(out / "channels.csv", sim.channels)
    with atomic_path(out / "fig9.png") as tmp:
        figures.fig9(sim.logs, tmp)
    for sub in sim.channels["subsystem"].unique():
        with atomic_path(out / "subsystems" / f"{sub}.png") as tmp:
            figures.subsystem_figure(sim.logs, sim.channels, sub, tmp)
    summary = summarize(sim, params)
    summary["seconds_total"] = round(time.perf_counter() - t0, 3)
    write_json(out / "summary.json", summary)
    return summary, [out / "fig9.png", out / "summary.json", out / "channels.csv"]
