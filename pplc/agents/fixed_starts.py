"""Scoring in the learned world from fixed starts: the operator's logged actions and the learned policies.

The training curve of an agent is measured on episodes from random starts
with exploration noise; to compare a policy with the operator, both act from
the *same* starting windows (:func:`pplc.envs.starts.fixed_starts`) with the
*same* transition-noise seeds:

- the operator: its logged setpoints ``a_t, a_{t+1}, ...`` from the start row
  on (:func:`pplc.envs.starts.operator_actions`), replayed through the same
  :class:`~pplc.envs.action.ActionMap` (range and rate limit) every controller faces;
- a policy: its deterministic action (no exploration noise) at every step.

:func:`fixed_start_scorer` builds the starts and the env both agent stages
(``agent``, ``agents-compare``) score every controller with.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: Sums over an episode (the reward's parts and the violation steps), and means.
EPISODE_SUMS = ("reward", "tendency", "safety", "violations")
EPISODE_MEANS = ("concentration",)


def fixed_start_scorer(world, params):
    """The fixed starts, and a function scoring ``act_for(starts, action_map)`` from them.

    ``params``: the agent stages' :class:`~pplc.agents.params.Params`. Built
    once per job: every controller (each seed's policy, the operator) is
    scored by the same env from the same starts with the same noise seeds.
    """
    from pplc.envs.starts import fixed_starts
    from pplc.envs.vector import LearnedDredgerVectorEnv

    starts = fixed_starts(world, params.episode_steps, params.eval_starts)
    envs = LearnedDredgerVectorEnv(len(starts), world=world, **params.env_options())
    noise_seeds = [10_000 + i for i in range(len(starts))]  # one per start, the same for every controller

    def score(act_for) -> dict:
        return rollout(envs, starts, noise_seeds, act_for(starts, envs.action_map), params.episode_steps)

    return starts, score


def rollout(
    envs, starts: np.ndarray, seeds, act: Callable[[int, np.ndarray], np.ndarray], horizon: int
) -> dict:
    """``horizon`` steps of ``envs`` (a learned vector env, one sub-env per start) from ``starts``.

    ``act(k, obs)`` gives the actions (N, 1) at step k. Returns per start the
    sums of :data:`EPISODE_SUMS` and the means of :data:`EPISODE_MEANS`
    (``violations``: steps beyond the safety threshold, per concern (N, 5)).
    """
    obs, _ = envs.reset(seed=[int(s) for s in seeds], options={"start_row": starts})
    n = len(starts)
    out = {key: np.zeros(n) for key in (*EPISODE_SUMS, *EPISODE_MEANS)}
    out["violations"] = np.zeros((n, 5))
    for k in range(horizon):
        obs, reward, terminated, truncated, info = envs.step(act(k, obs))
        ended = np.asarray(terminated) | np.asarray(truncated)
        if (np.asarray(terminated) & (k < horizon - 1)).any():
            raise RuntimeError(
                "an episode terminated before the horizon; fixed-start scoring needs all of it"
            )
        out["reward"] += reward
        for key in EPISODE_SUMS[1:]:  # the reward itself is the step's return value
            out[key] += _step_value(info, ended, key)
        for key in EPISODE_MEANS:
            out[key] += _step_value(info, ended, key) / horizon
    return out


def _step_value(info: dict, ended: np.ndarray, key: str) -> np.ndarray:
    """A step's info value; where an episode ended (SAME_STEP autoreset) it is under ``final_info``."""
    value = info.get(key)
    if not ended.any():
        return np.asarray(value, dtype=float)
    final = np.asarray(info["final_info"][key], dtype=float)
    if value is None:
        return final
    mask = ended.reshape(-1, *[1] * (final.ndim - 1))
    return np.where(mask, final, np.asarray(value, dtype=float))


def summarise(scores: dict, concerns) -> dict:
    """Mean, std and per-start values of a rollout's scores (JSON-able)."""
    out = {}
    for key, v in scores.items():
        v = np.asarray(v, dtype=float)
        if key == "violations":
            per = v.sum(axis=1)
            out["violation_steps"] = {
                "mean": float(per.mean()),
                "std": float(per.std()),
                "per_start": per.tolist(),
            }
            out["violation_steps_per_concern"] = dict(zip(concerns, v.mean(axis=0).tolist()))
        else:
            out[key] = {"mean": float(v.mean()), "std": float(v.std()), "per_start": v.tolist()}
    return out
