"""The operator's own logged trajectory scored with the reward: the baseline the agents must beat."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pplc.reward.spec import RewardSpec, reward_components
from pplc.runs import transitions


def _episodes(mask: np.ndarray, seconds: np.ndarray, merge_s: float) -> np.ndarray:
    """Episodes per column: runs of True, runs fewer than ``merge_s`` seconds apart counted as one."""
    out = np.zeros(mask.shape[1], dtype=int)
    for j in range(mask.shape[1]):
        s = seconds[mask[:, j]]
        out[j] = 0 if len(s) == 0 else 1 + int(np.sum(np.diff(s) > max(float(merge_s), 1.0)))
    return out


def _summary(
    spec: RewardSpec, H: np.ndarray, rows: np.ndarray, steps: np.ndarray, comp: dict, seconds, merge_s
) -> dict:
    """Per-hour figures for the rows ``rows`` and transitions ``steps`` (indices into comp)."""
    hours_rows = len(rows) / 3600.0
    hours_steps = len(steps) / 3600.0
    viol = spec.violations(H[rows])
    alarm = spec.alarms(H[rows])
    out = {
        "rows": int(len(rows)),
        "transitions": int(len(steps)),
        "hours": hours_steps,
        "reward_mean_per_step": float(comp["reward"][steps].mean()) if len(steps) else None,
        "reward_per_hour": float(comp["reward"][steps].sum() / hours_steps) if len(steps) else None,
        "tendency_per_hour": float(comp["tendency"][steps].sum() / hours_steps) if len(steps) else None,
        "safety_per_hour": float(comp["safety"][steps].sum() / hours_steps) if len(steps) else None,
        "distance_to_goal_mean": float(comp["distance_next"][steps].mean()) if len(steps) else None,
    }
    if hours_rows > 0:
        out["violation_s_per_hour"] = dict(zip(spec.concerns, (viol.sum(axis=0) / hours_rows).tolist()))
        out["violation_s_per_hour_any"] = float(viol.any(axis=1).sum() / hours_rows)
        out["alarm_s_per_hour"] = dict(zip(spec.concerns, (alarm.sum(axis=0) / hours_rows).tolist()))
        out["alarm_episodes_per_hour"] = dict(
            zip(spec.concerns, (_episodes(alarm, seconds[rows], merge_s) / hours_rows).tolist())
        )
        out["alarm_s_per_hour_any"] = float(alarm.any(axis=1).sum() / hours_rows)
    return out


def operator_baseline(
    logs: pd.DataFrame, spec: RewardSpec, n_train: int, merge_s: float = 10
) -> tuple[dict, dict]:
    """Score the logged trajectory; returns the JSON summary and the per-transition series."""
    H = logs[list(spec.channels)].to_numpy(dtype=float)
    t = transitions(logs)
    comp = reward_components(H[t], H[t + 1], spec)
    if "timestamp" in logs.columns:
        ts = logs["timestamp"].to_numpy().astype("datetime64[ns]")
        seconds = (ts - ts[0]).astype(np.int64) / 1e9
    else:
        seconds = np.arange(len(logs), dtype=float)
    all_rows = np.arange(len(logs))
    in_train = t + 1 < n_train
    in_test = t >= n_train
    args = (comp, seconds, merge_s)
    summary = {
        "train": _summary(spec, H, all_rows[:n_train], np.flatnonzero(in_train), *args),
        "test": _summary(spec, H, all_rows[n_train:], np.flatnonzero(in_test), *args),
        "all": _summary(spec, H, all_rows, np.arange(len(t)), *args),
    }
    # hourly table over elapsed time
    elapsed = seconds / 3600.0
    hour = np.floor(elapsed).astype(int)
    viol_rows = spec.violations(H)
    alarm_rows = spec.alarms(H)
    hourly = []
    for h in np.unique(hour):
        r = np.flatnonzero(hour == h)
        s = np.flatnonzero(hour[t + 1] == h)
        split = "train" if r[-1] < n_train else ("test" if r[0] >= n_train else "train/test")
        hourly.append(
            {
                "hour": int(h),
                "split": split,
                "start_h": float(elapsed[r[0]]),
                "end_h": float(elapsed[r[-1]]),
                "rows": int(len(r)),
                "transitions": int(len(s)),
                "reward_sum": float(comp["reward"][s].sum()),
                "reward_mean_per_step": float(comp["reward"][s].mean()) if len(s) else None,
                "violation_s": dict(zip(spec.concerns, viol_rows[r].sum(axis=0).tolist())),
                "alarm_s": dict(zip(spec.concerns, alarm_rows[r].sum(axis=0).tolist())),
            }
        )
    summary["hourly"] = hourly
    series = {**comp, "elapsed_h": elapsed, "t": t, "row_violations": viol_rows, "row_alarms": alarm_rows}
    return summary, series
