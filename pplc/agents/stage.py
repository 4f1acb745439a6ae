"""The ``agent`` stage ``{algo}``: TD3 or DDPG for every seed, against the learned dredger (source §4.4).

Inputs: the files of the learned world (the SDAE and its codes, the improved
CNN ensemble, the reward spec, the channel table) and, as scratch, a folder
for the checkpoint. All seeds of one algorithm train in one job, in
lock-step, as independent learners (:func:`pplc.agents.train.train`) against
one batched env (:class:`~pplc.envs.vector.LearnedDredgerVectorEnv`, one
sub-env per seed).

Writes per seed ``seed{s}/policy.pt`` (the actor and what a controller needs
to act: observation statistics, action mapping and rate limit),
``seed{s}/curve.csv`` (per episode: return, the reward's parts, violation
steps per concern, mean decoded concentration) and ``seed{s}/metrics.json``
(mean return over the last 50 episodes, the best, violation steps per
episode, the policy's return from the fixed starts where the operator is
replayed (:mod:`pplc.agents.fixed_starts`), env steps, updates, wall time).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from pplc import params as P
from pplc.agents.params import ALGOS, AgentParams
from pplc.io import atomic_path, write_csv, write_json
from pplc.params import param
from pplc.stage import CHANNEL_TABLE, Input, Stage, StageResult

POLICY_FORMAT = "pplc.policy"
POLICY_FORMAT_VERSION = 1


@dataclass(frozen=True)
class Params(AgentParams):
    """TD3 (Alg. 1) and DDPG (eq. 20-22) against the learned dredger (source §4.4, Table 4)."""

    algo: Literal["td3", "ddpg"] = param("td3", "Algorithm of this job (the rule's wildcard).", config=None)
    algos: tuple[Literal["td3", "ddpg"], ...] = param(
        ALGOS, "Algorithms trained and compared.", min_items=1, unique_items=True, job=False
    )
    threads: int = param(
        1, "Torch threads per job (the algorithms train side by side).", minimum=1, job=False
    )
    seeds: tuple[int, ...] = param(
        (0, 1, 2), "Seeds: one independent learner each, trained together in one job.", minimum=0, min_items=1
    )
    transition_noise: float = param(
        1.0,
        "Random transition noise (source §5.3): times the model's residual std; 0: deterministic.",
        minimum=0,
    )
    sample_member: bool = param(
        False, "Next code from one ensemble member per step (MBPO/MOPO) instead of the mean."
    )
    uncertainty_penalty: float = param(
        0.0, "Beyond the source: MOPO's lambda, reward minus lambda times the ensemble spread.", minimum=0
    )
    halt_on_uncertainty: bool = param(
        False, "Beyond the source: MOReL's halt, end an episode when the spread leaves the held-out range."
    )
    bounded: bool | None = param(
        None,
        "Keep the learned env's state within its range in the training codes; null: only when the "
        "SDAE carries channels beside its code (docs/fidelity.md).",
    )
    rate_limit_m_min_per_s: float | None = param(
        None,
        "Largest setpoint change per second; null: the percentile of the operators' changes.",
        exclusive_minimum=0,
    )
    rate_limit_percentile: float = param(
        99.0,
        "Percentile of the operators' setpoint changes per second, while dredging, that is the rate limit.",
        exclusive_minimum=0,
        maximum=100,
    )
    eval_starts: int = param(
        20, "Fixed training windows where the operator is replayed and each policy scored.", minimum=1
    )


def agent_params(params: Params) -> dict:
    """The keys the trainer takes (those of :class:`AgentParams`)."""
    names = {f.name for f in dataclasses.fields(AgentParams)}
    return {k: v for k, v in P.as_dict(params).items() if k in names}


def env_options(params: Params) -> dict:
    return {
        "horizon": params.episode_steps,
        "transition_noise": params.transition_noise,
        "sample_member": params.sample_member,
        "uncertainty_penalty": params.uncertainty_penalty,
        "halt_on_uncertainty": params.halt_on_uncertainty,
        "rate_limit_m_min_per_s": params.rate_limit_m_min_per_s,
        "rate_limit_percentile": params.rate_limit_percentile,
    }


def load_world(inputs, bounded: bool | None = None):
    """The learned world from the files the rule handed in (never a folder it was not given);
    ``bounded`` as :class:`~pplc.envs.world.LearnedWorld`'s."""
    import pandas as pd

    from pplc.channels import read_channel_table
    from pplc.dynamics.model import DynamicsModel
    from pplc.envs.world import LearnedWorld
    from pplc.reward.spec import RewardSpec
    from pplc.runs import check_facts
    from pplc.sdae.estimator import SDAE

    codes = pd.read_parquet(inputs["codes"])
    check_facts(codes, inputs["codes"])
    return LearnedWorld(
        DynamicsModel.load(inputs["dynamics"]),
        SDAE.load(inputs["sdae"]),
        RewardSpec.load(inputs["reward"]),
        codes,
        read_channel_table(inputs["channels"]).target,
        bounded,
    )


def fixed_start_scorer(world, params: Params):
    """The fixed starts, and a function scoring ``act_for(starts, action_map)`` from them.

    Built once per job: every controller (each seed's policy, the operator)
    is scored by the same env from the same starts with the same noise seeds.
    """
    from pplc.agents.fixed_starts import fixed_starts, rollout
    from pplc.envs.vector import LearnedDredgerVectorEnv

    starts = fixed_starts(world, params.episode_steps, params.eval_starts)
    envs = LearnedDredgerVectorEnv(len(starts), world=world, **env_options(params))
    noise_seeds = [10_000 + i for i in range(len(starts))]  # one per start, the same for every controller

    def score(act_for) -> dict:
        return rollout(envs, starts, noise_seeds, act_for(starts, envs.action_map), params.episode_steps)

    return starts, score


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``agent`` ``{algo}`` (see the module docstring)."""
    import torch

    from pplc.agents.fixed_starts import summarise
    from pplc.agents.networks import policy_forward
    from pplc.agents.train import train
    from pplc.envs.vector import LearnedDredgerVectorEnv

    outdir, algo = Path(outdir), params.algo
    world = load_world(inputs, params.bounded)
    seeds = list(params.seeds)
    envs = LearnedDredgerVectorEnv(len(seeds), world=world, **env_options(params))
    action_map = envs.action_map
    log(
        f"agent {algo}: seeds {seeds}, {params.episodes} episodes of {params.episode_steps} steps, "
        f"setpoint {action_map.low:g}-{action_map.high:g} m/min, "
        f"rate limit {action_map.rate_limit:.3g} m/min/s"
    )
    ckpt = Path(inputs["checkpoint"]) / "checkpoint.pt" if inputs.get("checkpoint") else None
    t0 = time.perf_counter()
    result = train(envs, agent_params(params), algo, seeds, log=log, checkpoint=ckpt, threads=threads)
    seconds = time.perf_counter() - t0
    concerns = list(world.spec.concerns)
    curves = result.curves.rename(
        columns={f"violations_{i}": f"violations_{c}" for i, c in enumerate(concerns)}
    )
    viol_cols = [f"violations_{c}" for c in concerns]
    curves["violation_steps"] = curves[viol_cols].sum(axis=1)

    _, score = fixed_start_scorer(world, params)
    artifacts, metrics, mlflow_curves, children = [], {}, {}, {}
    for i, s in enumerate(seeds):
        folder = outdir / f"seed{s}"
        actor = result.actors[i]

        def act_for(starts, amap, actor=actor):
            return lambda k, obs: policy_forward(actor, torch.as_tensor(obs)).numpy()

        fixed = summarise(score(act_for), concerns)
        curve = curves[curves["seed"] == s].drop(columns="seed").reset_index(drop=True)
        last = curve.tail(50)
        m = {
            "algo": algo,
            "seed": s,
            "return_last50": float(last["return"].mean()),
            "return_best": float(curve["return"].max()),
            "violation_steps_per_episode_last50": float(last["violation_steps"].mean()),
            "violation_steps_per_concern_last50": {
                c: float(last[f"violations_{c}"].mean()) for c in concerns
            },
            "fixed_starts_return": fixed["reward"]["mean"],
            "fixed_starts_violation_steps": fixed["violation_steps"]["mean"],
            "fixed_starts": fixed,
            "reward_tendency": world.spec.tendency,
            "episodes": int(len(curve)),
            "env_steps": int(result.counters["env_steps"]),
            "updates": int(result.counters["updates"]),
            "wall_seconds": float(seconds),
            "seed_steps_per_second": float(result.counters["seed_steps_per_s"]),
            "updates_per_second": float(result.counters["updates_per_s"]),
            "params": result.config,
        }
        policy = {
            "format": POLICY_FORMAT,
            "version": POLICY_FORMAT_VERSION,
            "algo": algo,
            "seed": s,
            "actor": actor,
            "hidden": list(params.hidden),
            "window": world.window,
            "code_dim": world.code_dim,
            "code_columns": list(world.model.code_columns),
            "obs_mean": world.code_mean.clone(),
            "obs_std": world.code_std.clone(),
            "action": {
                "channel": world.model.action,
                "low_m_min": action_map.low,
                "high_m_min": action_map.high,
                "rate_limit_m_min_per_s": action_map.rate_limit,
            },
        }
        with atomic_path(folder / "policy.pt") as tmp:
            torch.save(policy, tmp)
        write_csv(folder / "curve.csv", curve)
        write_json(folder / "metrics.json", m)
        artifacts += [folder / "metrics.json", folder / "curve.csv"]
        scalar = {
            k: float(v) for k, v in m.items() if isinstance(v, (int, float)) and not isinstance(v, bool)
        }
        children[f"seed{s}"] = StageResult(
            metrics=scalar,
            params={"learner_seed": s},
            curves={
                "return": curve["return"].tolist(),
                "violation_steps": curve["violation_steps"].tolist(),
                "concentration": curve["concentration"].tolist() if "concentration" in curve else [],
            },
        )
        for key in (
            "return_last50",
            "return_best",
            "violation_steps_per_episode_last50",
            "fixed_starts_return",
        ):
            metrics[f"seed{s}_{key}"] = m[key]
        mlflow_curves[f"seed{s}_return"] = curve["return"].tolist()
        mlflow_curves[f"seed{s}_violation_steps"] = curve["violation_steps"].tolist()
        log(
            f"agent {algo} seed {s}: return (last 50) {m['return_last50']:.3f}, best {m['return_best']:.3f}, "
            f"{m['violation_steps_per_episode_last50']:.1f} violation steps per episode; "
            f"from the fixed starts {m['fixed_starts_return']:.3f}"
        )
    finals = np.array([metrics[f"seed{s}_return_last50"] for s in seeds])
    metrics.update(
        return_last50_mean=float(finals.mean()),
        return_last50_std=float(finals.std()),
        seed_steps_per_second=float(result.counters["seed_steps_per_s"]),
        wall_seconds=float(seconds),
    )
    if ckpt is not None:
        ckpt.unlink(missing_ok=True)
    return StageResult(
        metrics=metrics,
        params={"rate_limit": action_map.rate_limit, "reward_tendency": world.spec.tendency},
        artifacts=artifacts,
        curves=mlflow_curves,
        children=children,
    )


#: The files of the learned world (:func:`load_world`), inputs of both agent stages.
WORLD_INPUTS = {
    "codes": Input("sdae's codes.parquet (where episodes start)"),
    "sdae": Input("sdae's model.pt (decodes the safety channels)"),
    "dynamics": Input("dynamics/improved/model.pt (the learned transitions)"),
    "reward": Input("reward's spec.json (eq. 14-19)"),
    "channels": CHANNEL_TABLE,
}

STAGE = Stage(
    name="agent",
    help="TD3 or DDPG for every seed against the learned dredger (source §4.4, Alg. 1, Table 4)",
    inputs={**WORLD_INPUTS, "checkpoint": Input("folder for the checkpoint (resume)", scratch=True)},
    params=Params,
    run=run,
    config_section="agents",
)
