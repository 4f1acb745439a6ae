"""Rollouts in the learned world (source §5.3): every controller from the same starts and noise seeds.

One :class:`~pplc.envs.vector.LearnedDredgerVectorEnv` holds one sub-env per
start. Each controller is run from a fresh ``reset`` with the same start rows
and the same transition-noise seeds, so the noise each one meets is drawn
from the same generators (it differs only where the actions differ).

A controller here is ``act(k, obs, info) -> actions (N, 1) in [-1, 1]``:
``obs`` is the env's observation (the standardised window of codes), ``info`` the
last reset or step info (the decoded safety channels and concentration and
the setpoint in force). What each controller gets:

- the operator: its logged setpoints from each start row on
  (:func:`pplc.envs.starts.operator_actions`);
- a learned policy: its deterministic actor on ``obs``;
- a controller on rows (the PI loop): a row of the decoded channels by name,
  the only physical readings the learned world has.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pplc.evaluate.trajectory import Trajectory

Act = Callable[[int, np.ndarray, dict], np.ndarray]


def eq1_production_m3_h(cv_pct: np.ndarray, velocity_m_s: np.ndarray, pipe_diameter_m: float | None):
    """Solids production W = Cv A V (source eq. 1) in m³/h; NaN without a pipe diameter."""
    if pipe_diameter_m is None:
        return np.full(np.shape(cv_pct), np.nan)
    area = np.pi * pipe_diameter_m**2 / 4.0
    return np.asarray(cv_pct, dtype=float) / 100.0 * area * np.asarray(velocity_m_s, dtype=float) * 3600.0


def rollout(envs, starts, noise_seeds, act: Act, horizon: int, pipe_diameter_m=None, meta=None):
    """``horizon`` steps of ``act`` from ``starts``; one :class:`Trajectory` per start."""
    spec = envs.world.spec
    i_vel = list(spec.concerns).index("velocity")
    obs, info = envs.reset(seed=[int(s) for s in noise_seeds], options={"start_row": np.asarray(starts)})
    h0 = np.asarray(info["safety_channels"], dtype=float).copy()
    n = len(starts)
    sp = np.zeros((horizon, n))
    h = np.zeros((horizon, n, len(spec.concerns)))
    cv = np.zeros((horizon, n))
    for k in range(horizon):
        obs, _, terminated, truncated, info = envs.step(act(k, obs, info))
        ended = np.asarray(terminated) | np.asarray(truncated)
        if (np.asarray(terminated) & (k < horizon - 1)).any():
            raise RuntimeError("an episode of the learned env terminated before the horizon")
        step = info["final_info"] if ended.any() else info
        sp[k] = step["setpoint_m_min"]
        h[k] = step["safety_channels"]
        cv[k] = step["concentration"]
    out = []
    for i in range(n):
        out.append(
            Trajectory(
                setpoint_m_min=sp[:, i],
                h=h[:, i],
                concentration_pct=cv[:, i],
                production_m3_h=eq1_production_m3_h(cv[:, i], h[:, i, i_vel], pipe_diameter_m),
                insitu_production_m3_h=np.full(horizon, np.nan),
                swinging=sp[:, i] > 0,
                forced_stop=np.zeros(horizon, dtype=bool),
                blocked=np.zeros(horizon, dtype=bool),
                h0=h0[i],
                meta={**(meta or {}), "start": int(starts[i])},
            )
        )
    return out


def policy_act(actor, decision_s: int = 1) -> Act:
    """A learned policy's deterministic action on the observation, held ``decision_s`` seconds."""
    import torch

    from pplc.agents.networks import policy_forward
    from pplc.envs.policy import held

    return held(lambda k, obs, info: policy_forward(actor, torch.as_tensor(obs)).numpy(), decision_s)


def operator_act(world, action_map, starts) -> Act:
    """The operator's logged setpoints from each start row on, as actions."""
    from pplc.envs.starts import operator_actions

    logged = operator_actions(world, action_map, np.asarray(starts))
    return lambda k, obs, info: logged(k, obs)


def row_controller_act(make, world, action_map, n: int) -> Act:
    """A controller on physical rows (``make()`` → object with ``reset()`` and ``act(row)``), one per sub-env.

    Its row holds what the learned world decodes: the reward's five safety
    channels, the target concentration and the setpoint in force, by name,
    with a timestamp of ``k`` seconds.
    """
    controllers = [make() for _ in range(n)]
    for c in controllers:
        c.reset()
    names = [*world.spec.channels, world.target]
    action = world.model.action

    def act(k, obs, info):
        h = np.asarray(info["safety_channels"], dtype=float)
        cv = np.asarray(info["concentration"], dtype=float)
        sp = np.asarray(info["setpoint_m_min"], dtype=float)
        out = np.empty((n, 1), dtype=np.float32)
        for i, c in enumerate(controllers):
            row = dict(zip(names, [*h[i], cv[i]]))
            row[action] = sp[i]
            row["timestamp"] = float(k)
            setpoint, _ = c.act(row)
            out[i, 0] = action_map.to_action(setpoint)
        return out

    return act
