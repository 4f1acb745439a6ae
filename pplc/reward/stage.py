"""The ``reward`` stage: the reward spec from the training rows, and the operator's baseline under it.

Inputs: the clean logs (ingest's ``split`` and ``run``), the clean channel
table (roles and alarm limits) and, optionally, the SOM's contribution degrees
(which confirm the safety channels or say they don't). Writes
``reward/spec.json`` (:class:`~pplc.reward.spec.RewardSpec`, with the
provenance of every constant), ``reward/operator_baseline.json`` and
``reward/operator_reward.png``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from pplc.channels import read_channel_table
from pplc.io import UserInputError, save_figure, write_json
from pplc.params import param
from pplc.reward.baseline import operator_baseline
from pplc.reward.build import build_spec, entry_alarm, read_som_ranks
from pplc.reward.figures import plot_operator
from pplc.reward.goal import GOALS
from pplc.reward.spec import TENDENCIES
from pplc.runs import n_train, read_clean_logs, train_part
from pplc.stage import CHANNEL_TABLE, CLEAN_LOGS, Input, Stage, StageResult


@dataclass(frozen=True)
class Params:
    """The safety-aware reward (source §4.3.2, eq. 14-19)."""

    confidence: float = param(
        0.95,
        "Gaussian confidence level of the safety thresholds (never beyond the alarms).",
        exclusive_minimum=0,
        exclusive_maximum=1,
    )
    goal_quantile: float = param(
        0.9,
        "Goal rows are safe rows with concentration at or above this quantile.",
        exclusive_minimum=0,
        exclusive_maximum=1,
    )
    min_goal_rows: int = param(10, "Fewer safe goal rows than this fall back to all top rows.", minimum=1)
    goal: Literal[GOALS] = param(
        "top_quantile",
        "Goal rows of eq. 16: 'top_quantile' is the source's (safe rows at or above goal_quantile); "
        "'holdable' the safe rows near the highest concentration whose trailing mean, over the line's "
        "memory, the logs predict to keep the flow velocity at or above its threshold plus a margin "
        "(docs/reward.md).",
    )
    goal_windows_s: tuple[int, ...] = param(
        (30, 60, 120, 240, 360, 480, 600, 900),
        "Holdable goal: candidate windows (s) of the trailing mean concentration; the line's memory is "
        "the one that best explains the flow velocity (largest R^2 of a straight line).",
        minimum=1,
        min_items=1,
        unique_items=True,
    )
    goal_margin_quantile: float = param(
        0.1,
        "Holdable goal: the velocity margin above the threshold is minus this quantile of the fit's "
        "residuals (at the holdable concentration this share of the seconds lies below the threshold).",
        exclusive_minimum=0,
        exclusive_maximum=1,
    )
    goal_min_r2: float = param(
        0.1,
        "Holdable goal: a line memory explaining less of the velocity's variance than this is no "
        "relation; the goal stays the source's (with a warning).",
        minimum=0,
        maximum=1,
    )
    goal_band_pct: float = param(
        0.5,
        "Holdable goal: goal rows have a trailing mean within this many points of the holdable "
        "concentration, the band widened by as much until min_goal_rows are found.",
        exclusive_minimum=0,
    )
    safety_weight: float = param(1.0, "Weight of the safety term (w_s of eq. 15).", minimum=0)
    tendency: Literal[TENDENCIES] = param(
        "signed",
        "Tendency term r^j: 'signed' is d_prev - d_next; 'one_sided' is the source's eq. 17, never "
        "positive, so a policy that stops dredging and lets the state settle scores its best "
        "return (docs/reward.md).",
    )
    som_confirm_share: float = param(
        1.0,
        "The SOM confirms a channel whose contribution is at least this times the uniform share.",
        minimum=0,
    )
    rolling_s: int = param(60, "Smoothing window (s) of the operator figure.", minimum=1)
    episode_merge_s: int = param(
        10, "Alarm runs fewer than this many seconds apart count as one episode.", minimum=0
    )


def _fmt(value, spec: str) -> str:
    return "n/a" if value is None else format(value, spec)


def goal_line(method: dict) -> str:
    """One log line of the holdable goal's derivation (its ``goal_method``)."""
    w, fit, cv = method["window_s"], method["fit"], method["holdable_cv_pct"]
    if w is None:
        return f"reward: goal holdable: {method['why']}"
    best = next(s for s in method["window_scores"] if s["window_s"] == w)
    text = (
        f"reward: goal holdable: line memory {w} s (R^2 {best['r2']:.3f}); velocity = "
        f"{fit['intercept']:.4g} {fit['slope']:+.4g} x trailing mean, margin {fit['margin_m_s']:.3g} "
        f"above the threshold {method['velocity_threshold_m_s']:.4g}; holdable {_fmt(cv, '.4g')}"
    )
    if method["rows_from"] == "holdable":
        low, high = method["band_pct"]
        return text + f"; goal from {method['n_rows']} rows with trailing mean in [{low:.4g}, {high:.4g}]"
    return text + "; the goal stays the source's"


def goal_metrics(method: dict) -> dict:
    """The holdable goal's MLflow metrics (absent where the logs gave no value)."""
    fit = method["fit"] or {}
    return {
        "goal_window_s": method["window_s"],
        "goal_holdable_cv_pct": method["holdable_cv_pct"],
        "goal_cv_pct": method["goal_cv_pct"],
        "goal_fit_slope": fit.get("slope"),
        "goal_fit_intercept": fit.get("intercept"),
        "goal_margin_m_s": fit.get("margin_m_s"),
        "goal_rows": method["n_rows"],
        "goal_from_holdable_rows": float(method["rows_from"] == "holdable"),
    }


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``reward`` (see the module docstring)."""
    p, outdir = params, Path(outdir)
    table = read_channel_table(inputs["channels"])
    logs = read_clean_logs(inputs["logs"])
    som = read_som_ranks(inputs.get("contributions"))
    if som is None:
        log("reward: no SOM contributions given; channels matched by role only")
    n_tr = n_train(logs)
    if n_tr < 2:
        raise UserInputError(f"too few training rows ({n_tr}) for the reward spec", file=inputs["logs"])
    spec = build_spec(train_part(logs), table, som, p, log=log)
    missing = [c for c in spec.channels if c not in logs.columns]
    if missing:
        raise UserInputError(f"safety channels missing from the clean logs: {missing}", file=inputs["logs"])
    for e in spec.meta["per_concern"]:
        log(
            f"reward: {e['concern']:<15} {e['channel']:<32} {e['side']:<4} threshold {e['threshold']:.4g}"
            f"{' (= alarm)' if e['threshold_clamped_to_alarm'] else ''}, alarm {entry_alarm(e)}, "
            f"goal {e['goal']:.4g}"
        )
    if p.goal == "holdable":
        log(goal_line(spec.meta["goal_method"]))
    spec.save(outdir / "spec.json")

    summary, series = operator_baseline(logs, spec, n_tr, p.episode_merge_s)
    baseline = {
        "spec": str(outdir / "spec.json"),
        "channels": list(spec.channels),
        "concerns": list(spec.concerns),
        "n_train": n_tr,
        "definitions": {
            "reward_mean_per_step": "mean of eq. 15 over 1-s transitions within runs",
            "reward_per_hour": "sum of eq. 15 over the transitions / hours of transitions",
            "violation_s_per_hour": "seconds with the concern beyond its safety threshold / hours of rows",
            "alarm_s_per_hour": "seconds beyond the alarm limit of channels.csv / hours of rows",
            "alarm_episodes_per_hour": "runs of seconds beyond the alarm limit (runs fewer than "
            f"{p.episode_merge_s} s apart merged) / hours of rows",
            "splits": "train: transitions within the training rows; test: within the held-out rows; "
            "all: every one (a run never crosses the split)",
        },
        **summary,
    }
    write_json(outdir / "operator_baseline.json", baseline)
    save_figure(outdir / "operator_reward.png", plot_operator(spec, series, n_tr, p.rolling_s, summary))
    te = summary["test"]
    log(
        f"reward: operator baseline, held out: {_fmt(te['reward_mean_per_step'], '.4f')} per step, "
        f"{_fmt(te['reward_per_hour'], '.1f')} per hour, "
        f"{_fmt(te.get('violation_s_per_hour_any'), '.0f')} s/h beyond a threshold, "
        f"{_fmt(te.get('alarm_s_per_hour_any'), '.0f')} s/h beyond an alarm"
    )
    metrics = {}
    for split in ("test", "all"):
        s = summary[split]
        metrics[f"operator_reward_per_step_{split}"] = s["reward_mean_per_step"]
        metrics[f"operator_reward_per_hour_{split}"] = s["reward_per_hour"]
        metrics[f"operator_violation_s_per_hour_{split}"] = s.get("violation_s_per_hour_any")
        metrics[f"operator_alarm_s_per_hour_{split}"] = s.get("alarm_s_per_hour_any")
    if p.goal == "holdable":
        metrics.update(goal_metrics(spec.meta["goal_method"]))
    for e in spec.meta["per_concern"]:
        metrics[f"threshold_{e['concern']}"] = e["threshold"]
        metrics[f"goal_{e['concern']}"] = e["goal"]
        if "violation_s_per_hour" in te:
            metrics[f"violation_s_per_hour_test_{e['concern']}"] = te["violation_s_per_hour"][e["concern"]]
    return StageResult(
        metrics={k: float(v) for k, v in metrics.items() if v is not None},
        params={"channels": ",".join(spec.channels)},
        artifacts=[outdir / "spec.json", outdir / "operator_baseline.json", outdir / "operator_reward.png"],
    )


STAGE = Stage(
    name="reward",
    help="safety-aware reward spec and operator baseline (source §4.3.2)",
    inputs={
        "logs": CLEAN_LOGS,
        "channels": CHANNEL_TABLE,
        "contributions": Input("som's contributions.csv (confirms the safety channels)", optional=True),
    },
    params=Params,
    run=run,
)
