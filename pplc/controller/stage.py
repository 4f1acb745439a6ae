"""The ``pi`` stage: fit the PI baseline once, on the training split, for the evaluation to load.

Inputs: ingest's clean logs, its channel table and report (the cleaning
parameters the guard applies online), the reward spec (goal, thresholds) and,
optionally, a ``policy.pt`` whose action map (range and rate limit) the PI
then shares with the learned controllers exactly. Writes ``controller.json``
(:meth:`pplc.controller.pi.PIController.save`: the identified FOPDT model, the
SIMC tuning, goal, limits, action map and the guard's statistics).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pplc.params import param
from pplc.stage import CHANNEL_TABLE, CLEAN_LOGS, Input, Stage, StageResult


@dataclass(frozen=True)
class Params:
    """PI loop on the concentration with overriding limits, SIMC-tuned (beyond the source)."""

    approach_margin: float = param(
        0.05,
        "A limiter acts this share of its channel's training range before the safety threshold.",
        exclusive_minimum=0,
        exclusive_maximum=1,
    )
    override_gain: float = param(
        0.05,
        "A limiter's slow-down per second at its threshold, as a share of the setpoint range.",
        exclusive_minimum=0,
    )
    tau_c_s: float | None = param(
        None,
        "SIMC's closed-loop time constant (s); null: the dead time (SIMC's tight setting).",
        exclusive_minimum=0,
    )
    filter_s: float | None = param(
        None,
        "Time constant of the concentration's measurement filter (s); null: half the dead time.",
        minimum=0,
    )
    max_delay_s: int = param(60, "Largest dead time (s) the identification tries.", minimum=0, maximum=600)
    rate_limit_percentile: float = param(
        99.0,
        "Without a policy: the percentile of the operators' setpoint changes per second: the rate limit.",
        exclusive_minimum=0,
        maximum=100,
    )


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    import pandas as pd

    from pplc.channels import read_channel_table
    from pplc.controller.guard import CleaningParams
    from pplc.controller.pi import PIController
    from pplc.envs.action import ActionMap
    from pplc.io import read_json
    from pplc.reward.spec import RewardSpec
    from pplc.runs import check_facts

    frame = pd.read_parquet(inputs["logs"])
    check_facts(frame, inputs["logs"])
    action_map = None
    if inputs.get("policy"):
        import torch

        act = torch.load(inputs["policy"], map_location="cpu", weights_only=True)["action"]
        action_map = ActionMap(act["low_m_min"], act["high_m_min"], act["rate_limit_m_min_per_s"])
    report = read_json(inputs["report"])
    pi = PIController.fit(
        frame,
        RewardSpec.load(inputs["reward"]),
        read_channel_table(inputs["channels"]),
        CleaningParams.from_report(inputs["report"]),
        approach_margin=params.approach_margin,
        override_gain=params.override_gain,
        tau_c_s=params.tau_c_s,
        filter_s=params.filter_s,
        max_delay_s=params.max_delay_s,
        action_map=action_map,
        rate_limit_percentile=params.rate_limit_percentile,
        timestamp=report.get("roles", {}).get("timestamp", "timestamp"),
    )
    path = pi.save(Path(outdir) / "controller.json")
    m, t = pi.model, pi.tuning
    log(
        f"pi: FOPDT K {m.gain:.3g} per m/min, tau {m.tau_s:.1f} s, theta {m.theta_s:.0f} s; "
        f"SIMC Kc {t.gain:.3g} m/min per unit, tau_I {t.integral_s:.1f} s; goal {pi.target} {pi.goal:.3g}"
    )
    metrics = {
        "K": m.gain,
        "tau_s": m.tau_s,
        "theta_s": m.theta_s,
        "Kc": t.gain,
        "tau_i_s": t.integral_s,
        "goal": pi.goal,
        "output_error_r2": pi.meta["identification"]["output_error_r2"],
    }
    return StageResult(metrics=metrics, artifacts=[path])


STAGE = Stage(
    name="pi",
    help="fit the PI baseline (FOPDT identification, SIMC tuning, overriding limits) on the training split",
    inputs={
        "logs": CLEAN_LOGS,
        "reward": Input("reward's spec.json (goal and safety thresholds)"),
        "channels": CHANNEL_TABLE,
        "report": Input("ingest's report.json (its cleaning parameters)"),
        "policy": Input("a policy.pt whose action map (range, rate limit) the PI shares", optional=True),
    },
    params=Params,
    run=run,
)
