"""The ``offline-dataset`` stage: the training logs as an offline RL dataset in the learned env's MDP.

Inputs: ingest's clean logs (the logged safety channels), the SDAE's codes
(observations, the setpoint, the runs and the split), the reward spec
(eq. 14-19) and the channel table (the action). The dynamics model is not
read: the observation statistics and the action range are computed from the
codes as the dynamics stage computes them (:class:`pplc.dynamics.data.WindowData`),
and the rate limit as the learned env does, so this stage and the baselines
run while the ensemble trains. See :mod:`pplc.offline.data` for what a
transition is.

Writes ``transitions.npz`` (d3rlpy's flat layout, :class:`~pplc.offline.data.Transitions`),
``minari/`` (the Minari dataset ``pplc/dredger-logs-v0``:
``MINARI_DATASETS_PATH=<outdir>/minari`` then ``minari.load_dataset("pplc/dredger-logs-v0")``)
and ``summary.json`` (episodes, transitions, rewards per hour, the share of
logged setpoint changes beyond the env's rate limit, the action map).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pplc.config import shared
from pplc.envs.options import option
from pplc.io import write_json
from pplc.stage import CHANNEL_TABLE, CLEAN_LOGS, Input, Stage, StageResult


@dataclass(frozen=True)
class Params:
    """The learned env's observation window and action map, as the agents' (no keys of its own)."""

    window: int = shared("window")
    # the rate limit of the agents' env (pplc.envs.options.WorldOptions)
    rate_limit_m_min_per_s: float | None = option("rate_limit_m_min_per_s")
    rate_limit_percentile: float = option("rate_limit_percentile")


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``offline-dataset`` (see the module docstring)."""
    import pandas as pd

    from pplc.channels import read_channel_table
    from pplc.offline.data import DATASET_ID, build_transitions, write_minari
    from pplc.reward.spec import RewardSpec
    from pplc.runs import check_facts, read_clean_logs

    outdir = Path(outdir)
    spec = RewardSpec.load(inputs["reward"])
    action = read_channel_table(inputs["channels"]).action
    codes = pd.read_parquet(inputs["codes"])
    check_facts(codes, inputs["codes"])
    logs = read_clean_logs(inputs["logs"])
    tr = build_transitions(
        codes,
        logs,
        spec,
        action,
        params.window,
        rate_limit_m_min_per_s=params.rate_limit_m_min_per_s,
        rate_limit_percentile=params.rate_limit_percentile,
        path=inputs["codes"],
    )
    m = tr.meta
    description = (
        f"The training split of the dredger's logs as {m['transitions']} transitions of the learned env "
        f"(window of {m['window']} SDAE codes, standardised; the setpoint mapped to [-1, 1]; "
        "reward eq. 14-19 of the logged safety channels), one episode per stretch of a run."
    )
    tr.save(outdir / "transitions.npz")
    path = write_minari(outdir / "minari", tr, description)
    summary = {k: v for k, v in m.items() if k not in ("obs_mean", "obs_std")}
    summary["minari"] = {"root": "minari", "dataset_id": DATASET_ID, "path": str(path.relative_to(outdir))}
    write_json(outdir / "summary.json", summary)
    log(
        f"offline-dataset: {m['transitions']} transitions in {m['episodes']} episodes "
        f"({m['hours']:.2f} h; {m['windows_without_logged_safety']} windows without logged safety channels), "
        f"reward {m['reward_per_hour']:.2f}/h, {100 * m['beyond_rate_limit_share']:.2f} % of the logged "
        f"changes beyond the rate limit {m['action']['rate_limit_m_min_per_s']:.3g} m/min/s"
    )
    keys = (
        "transitions",
        "episodes",
        "hours",
        "reward_per_hour",
        "violation_share",
        "beyond_rate_limit_share",
    )
    return StageResult(
        metrics={k: float(m[k]) for k in keys},
        params={"dataset_id": DATASET_ID},
        artifacts=[outdir / "summary.json"],
    )


STAGE = Stage(
    name="offline-dataset",
    help="the training logs as offline RL transitions (Minari and d3rlpy) in the learned env's MDP",
    inputs={
        "logs": CLEAN_LOGS,
        "codes": Input("sdae's codes.parquet (observations, setpoints, runs)"),
        "reward": Input("reward's spec.json (eq. 14-19)"),
        "channels": CHANNEL_TABLE,
    },
    params=Params,
    run=run,
)
