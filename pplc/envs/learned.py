"""``LearnedDredgerEnv``: the learned cutter suction dredger as a Gymnasium environment (source §4.4, §5.3).

The agent swings the cutter of a dredger that exists only as models learned
offline from monitoring logs: the state is a window of the last ``window`` (7)
SDAE codes (§3.1.2; ``code_dim`` elements each, 14 by default), the CNN
ensemble predicts the next code from them and the swing-speed setpoint (§3.2,
§4.2), and the reward judges the decoded safety channels of the last and the
next code (§4.3.2, eq. 14-19).

- **Observation** ``Box(-inf, inf, (window·code_dim,), float32)``: the window
  of codes (oldest row first), standardised with the dynamics model's training
  mean and std of the codes, flattened row by row.
- **Action** ``Box(-1, 1, (1,), float32)``: mapped linearly onto the setpoint
  range of the training logs and rate-limited (:class:`~pplc.envs.action.ActionMap`).
- **Transition**: the ensemble mean of the next code plus Gaussian noise of ``transition_noise`` × the
  model's per-element ``residual_std`` (§5.3's random transition noise).
- **Reward**: eq. 15, ``r = r^j + w_s r^s``, minus ``uncertainty_penalty`` × the
  ensemble spread (MOPO; λ = 0 by default).
- **Episodes** of ``horizon`` steps (Table 4: 500; ``truncated`` after), each
  starting from a training window inside one run that ends while the operator
  dredges, at the operator's setpoint there; never ``terminated``.

``info`` of a step (flat, so a vector env stacks it): ``tendency`` (r^j, eq.
17), ``safety`` (r^s, eq. 18), ``uncertainty_penalty`` (what was subtracted),
``violations`` (bool (5,), the spec's concerns in order, of the next state),
``concentration`` (the decoded target channel), ``setpoint_m_min`` (the
setpoint applied), ``ensemble_std`` (mean over the code's elements of the members' std) and
``safety_channels`` (the five decoded safety channels (5,), physical units).
``info`` of a reset: ``start_row`` (the codes row ending the start window),
``setpoint_m_min``, ``concentration``, ``safety_channels``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pplc.envs.episodes import EpisodeBatch, EpisodeOptions
from pplc.envs.options import WorldOptions
from pplc.envs.world import LearnedWorld


def resolve_world(results, world: LearnedWorld | None, arch: str) -> LearnedWorld:
    """The shared world if one is given, else the study's world loaded from the results root
    (bounded as :class:`~pplc.envs.options.WorldOptions`' default, as the agents train in it)."""
    if (results is None) == (world is None):
        raise TypeError("give either results (a results root) or world (a LearnedWorld), not both")
    if world is not None:
        return world
    return LearnedWorld.from_results(results, arch=arch, bounded=WorldOptions().bounded)


def start_rows(world: LearnedWorld, rows, n: int) -> np.ndarray:
    """``reset(options={"start_row": ...})``: rows that end a window inside one run, one per episode."""
    rows = np.broadcast_to(np.asarray(rows, dtype=np.int64), (n,))
    run = world.frame["run"].to_numpy()
    w = world.window
    ok = (rows >= w - 1) & (rows < len(run))
    ok[ok] = run[rows[ok] - w + 1] == run[rows[ok]]
    if not ok.all():
        raise ValueError(f"start_row {rows[~ok].tolist()} does not end a window of {w} rows inside one run")
    return rows


class LearnedDredgerEnv(gym.Env):
    """The learned dredger, one episode at a time (see the module docstring for spaces, reward and info).

    ``LearnedDredgerEnv(results)`` loads the world from a results root;
    ``LearnedDredgerEnv(world=w)`` shares a loaded :class:`LearnedWorld`
    between environments. The options are keywords: ``horizon`` and those of
    :mod:`pplc.envs.options` (:class:`~pplc.envs.options.WorldOptions`' but
    ``bounded``, the world's own, and :class:`~pplc.envs.options.TrainingOptions`');
    an unknown one is a ``TypeError``. ``reset(seed=s)`` seeds everything (the start
    window, the transition noise, the member draws): the same seed and actions
    give the same trajectory. ``reset(options={"start_row": t})`` starts from
    the window ending at codes row ``t`` instead of a drawn one.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        results=None,
        *,
        world: LearnedWorld | None = None,
        arch: str = "improved",
        horizon: int = 500,
        **options,
    ):
        self.world = resolve_world(results, world, arch)
        self.options = EpisodeOptions.from_keywords(horizon, options, self.world.bounded)
        opt = self.options.world
        self.action_map = self.world.action_map(opt.rate_limit_m_min_per_s, opt.rate_limit_percentile)
        self._episode = EpisodeBatch(self.world, 1, self.options, self.action_map)
        n_obs = self.world.window * self.world.code_dim
        self.observation_space = spaces.Box(-np.inf, np.inf, (n_obs,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self._started = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        rows = None
        if options and "start_row" in options:
            rows = start_rows(self.world, options["start_row"], 1)
        self._episode.reset([0], [self.np_random], rows)
        self._started = True
        info = self._episode.reset_info([0])
        return self._episode.observe()[0], {k: v[0] for k, v in info.items()}

    def step(self, action):
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before step()")
        obs, reward, terminated, truncated, info = self._episode.step(action, [self.np_random])
        info = {k: v[0] for k, v in info.items()}
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), info


def make_learned_env(results_root, **options) -> LearnedDredgerEnv:
    """``LearnedDredgerEnv(results_root, **options)`` (to share one world: ``LearnedDredgerEnv(world=w)``)."""
    return LearnedDredgerEnv(results_root, **options)
