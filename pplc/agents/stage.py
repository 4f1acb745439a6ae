"""The ``agent`` stage ``{algo}``: TD3 or DDPG for every seed, against the learned dredger (source §4.4).

Inputs: the files of the learned world (the SDAE and its codes, the improved
CNN ensemble, the reward spec, the channel table), with ``real_share`` > 0
the offline dataset's logged transitions (a share of every batch is drawn
from them, :class:`~pplc.agents.replay.LoggedReplay`) and, as scratch, a
folder for the checkpoint. All seeds of one algorithm train in one job, in
lock-step, as independent learners (:func:`pplc.agents.train.train`) against
one batched env (:class:`~pplc.envs.vector.LearnedDredgerVectorEnv`, one
sub-env per seed).

Writes per seed ``seed{s}/policy.pt`` (the actor and what a controller needs
to act: observation statistics, action mapping and rate limit),
``seed{s}/curve.csv`` (per episode: return, the reward's parts, violation
steps per concern, mean decoded concentration) and ``seed{s}/metrics.json``
(mean return over the last 50 episodes, the best, violation steps per
episode, the policy's return from the fixed starts where the operator is
replayed (:mod:`pplc.agents.fixed_starts`), env steps, updates, wall time);
``policy.pt`` is in the format of :mod:`pplc.envs.policy`.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from pplc.agents.params import AgentParams, Params
from pplc.envs.inputs import WORLD_INPUTS, load_world
from pplc.io import UserInputError, atomic_path, write_csv, write_json
from pplc.stage import Input, Stage, StageResult


def agent_params(params: Params) -> AgentParams:
    """The trainer's parameters: the :class:`AgentParams` part of the stage's ``params`` (a subclass),
    checked once already, so handed on as they are."""
    return AgentParams(**{f.name: getattr(params, f.name) for f in dataclasses.fields(AgentParams)})


def _logged(inputs, params: Params, log):
    """The offline dataset's transitions that ``real_share`` of every batch comes from (else ``None``)."""
    if params.real_share == 0:
        return None
    if not inputs.get("transitions"):
        raise UserInputError("agents.real_share > 0 needs the offline dataset's transitions (--transitions)")
    from pplc.agents.replay import LoggedReplay
    from pplc.offline.data import Transitions

    logged = LoggedReplay(*Transitions.load(inputs["transitions"]).steps())
    log(f"agent: {params.real_share:.0%} of every batch from the {len(logged)} logged transitions")
    return logged


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``agent`` ``{algo}`` (see the module docstring)."""
    import torch

    from pplc.agents.fixed_starts import fixed_start_scorer, summarise
    from pplc.agents.networks import policy_forward
    from pplc.agents.train import train
    from pplc.envs.policy import POLICY_FORMAT, POLICY_FORMAT_VERSION, held
    from pplc.envs.vector import LearnedDredgerVectorEnv

    outdir, algo = Path(outdir), params.algo
    world = load_world(inputs, params.bounded)
    seeds = list(params.seeds)
    envs = LearnedDredgerVectorEnv(len(seeds), world=world, **params.env_options())
    action_map = envs.action_map
    log(
        f"agent {algo}: seeds {seeds}, {params.episodes} episodes of {params.episode_steps} steps, "
        f"setpoint {action_map.low:g}-{action_map.high:g} m/min, "
        f"rate limit {action_map.rate_limit:.3g} m/min/s, each action held {params.decision_s} s"
    )
    logged = _logged(inputs, params, log)
    ckpt = Path(inputs["checkpoint"]) / "checkpoint.pt" if inputs.get("checkpoint") else None
    t0 = time.perf_counter()
    result = train(
        envs, agent_params(params), algo, seeds, log=log, checkpoint=ckpt, threads=threads, logged=logged
    )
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
            return held(lambda k, obs: policy_forward(actor, torch.as_tensor(obs)).numpy(), params.decision_s)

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
            "decision_s": int(params.decision_s),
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


STAGE = Stage(
    name="agent",
    help="TD3 or DDPG for every seed against the learned dredger (source §4.4, Alg. 1, Table 4)",
    inputs={
        **WORLD_INPUTS,
        "transitions": Input(
            "offline-dataset's transitions.npz (the logged transitions; read when real_share > 0)",
            optional=True,
        ),
        "checkpoint": Input("folder for the checkpoint (resume)", scratch=True),
    },
    params=Params,
    run=run,
    config_section="agents",
)
