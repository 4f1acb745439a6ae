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
