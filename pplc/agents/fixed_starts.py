"""Scoring in the learned world from fixed starts: the operator's logged actions and the learned policies.

The training curve of an agent is measured on episodes from random starts
with exploration noise; to compare a policy with the operator, both act from
the *same* starting windows with the *same* transition-noise seeds:

- the operator: its logged setpoints ``a_t, a_{t+1}, ...`` from the start row
  on, replayed through the same :class:`~pplc.envs.action.ActionMap` (range
  and rate limit) every controller faces;
- a policy: its deterministic action (no exploration noise) at every step.

Starts are evenly spaced rows of the training split that end a window inside
one run with the operator dredging and whose run lasts the whole horizon, so
the operator has a logged action for every step.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pplc.runs import window_ends

#: Sums over an episode (the reward's parts and the violation steps), and means.
EPISODE_SUMS = ("reward", "tendency", "safety", "violations")
EPISODE_MEANS = ("concentration",)


def fixed_starts(world, horizon: int, n: int, split: str = "train") -> np.ndarray:
    """Up to ``n`` evenly spaced rows of ``split`` ending a window while dredging, ``horizon`` rows left."""
    ends = window_ends(world.frame, world.window, horizon)[split]
    ends = ends[world.setpoints[ends] > 0]
    if len(ends) == 0:
        raise ValueError(f"no {split} window with {horizon} rows after it in one run while dredging")
    if len(ends) > n:
        ends = ends[np.unique(np.linspace(0, len(ends) - 1, n).round().astype(int))]
    return ends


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


def operator_actions(world, action_map, starts: np.ndarray) -> Callable[[int, np.ndarray], np.ndarray]:
    """The operator's logged setpoint at row ``start + k``, as the action whose target it is."""
    setpoints = world.setpoints

    def act(k, obs):
        return action_map.to_action(setpoints[starts + k]).reshape(-1, 1).astype(np.float32)

    return act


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
