"""``LearnedDredgerVectorEnv``: N learned-dredger episodes stepped with one ensemble forward per step."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from pplc.envs.episodes import RESET_INFO, STEP_INFO, EpisodeBatch, EpisodeOptions
from pplc.envs.learned import resolve_world, start_rows
from pplc.envs.world import LearnedWorld


def _masked(values: dict[str, np.ndarray], mask: np.ndarray) -> dict[str, np.ndarray]:
    """Gymnasium's vector info layout: each key's array over the envs, and ``_key``, where it holds."""
    out = {}
    for key, value in values.items():
        out[key], out[f"_{key}"] = value, mask.copy()
    return out


def _scatter(values: dict[str, np.ndarray], envs: np.ndarray, n: int) -> dict[str, np.ndarray]:
    """Per-env values for the indices ``envs`` spread into zero-filled arrays over all ``n`` envs."""
    out = {}
    for key, value in values.items():
        full = np.zeros((n, *value.shape[1:]), dtype=value.dtype)
        full[envs] = value
        out[key] = full
    return out


class LearnedDredgerVectorEnv(VectorEnv):
    """``num_envs`` episodes of ``LearnedDredgerEnv``, one ensemble forward (B = N) per step.

    Sub-env ``i`` is exactly a ``LearnedDredgerEnv`` with its own generator:
    ``reset(seed=[s0, s1, ...])`` seeds each (``seed=s`` means ``s, s+1, ...``;
    ``None`` keeps a seeded generator and seeds an unseeded one from entropy),
    its start windows, member draws and transition noise come from it alone,
    so stepping this equals stepping N single envs with the same seeds, and
    changing one seed leaves the others' trajectories unchanged. The options
    are the single env's, shared by all sub-envs.

    Autoreset: ``metadata["autoreset_mode"] = AutoresetMode.SAME_STEP``, as
    ``gymnasium.vector.SyncVectorEnv(..., autoreset_mode=SAME_STEP)``. When
    sub-env ``i``'s episode ends (``terminated[i] or truncated[i]``), the same
    ``step`` resets it: ``obs[i]`` is already the first observation of its
    next episode; ``reward[i]``, ``terminated[i]``, ``truncated[i]`` are those
    of the ending step; ``info["final_obs"]`` (an object array (N,), the last
    observation of the ended episode at ``i``, ``None`` elsewhere) with
    ``info["_final_obs"]`` (bool (N,), True where an episode ended), and
    ``info["final_info"]`` (the ending step's info, stacked over the envs,
    zeros where none ended, each key with its ``_key`` mask) with
    ``info["_final_info"]``.

    ``info`` of a step stacks the single env's keys over the envs, shape (N,)
    (``violations``, ``safety_channels``: (N, 5)), each with its ``_key`` mask.
    For a sub-env that was reset in this step, the top-level entries are its
    new episode's reset info (``start_row``, ``setpoint_m_min``,
    ``concentration``, ``safety_channels``) and the step-only keys are masked
    off (``_tendency[i]`` False, value 0), again as SyncVectorEnv does;
    ``start_row`` appears (masked) only in steps where some episode restarted.
    ``reset(options={"start_row": rows})`` starts from given codes rows (one,
    or one per env); ``options={"reset_mask": mask}`` resets only those envs.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        results=None,
        *,
        world: LearnedWorld | None = None,
        arch: str = "improved",
        horizon: int = 500,
        **options,
    ):
        if int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.num_envs = int(num_envs)
        self.world = resolve_world(results, world, arch)
        self.options = EpisodeOptions.from_keywords(horizon, options, self.world.bounded)
        opt = self.options.world
        self.action_map = self.world.action_map(opt.rate_limit_m_min_per_s, opt.rate_limit_percentile)
        self._episodes = EpisodeBatch(self.world, self.num_envs, self.options, self.action_map)
        n_obs = self.world.window * self.world.code_dim
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (n_obs,), np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._started = np.zeros(self.num_envs, dtype=bool)

    @property
    def rngs(self) -> list[np.random.Generator | None]:
        """The sub-envs' generators (``None`` before their first reset)."""
        return list(self._rngs)

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        n = self.num_envs
        if seed is None:
            seed = [None] * n
        elif isinstance(seed, int | np.integer):
            seed = [int(seed) + i for i in range(n)]
        if len(seed) != n:
            raise ValueError(f"seed must be an int or a list of {n} seeds, got {len(seed)}")
        options = dict(options or {})
        mask = np.asarray(options.pop("reset_mask", np.ones(n, dtype=bool)), dtype=bool)
        if mask.shape != (n,) or not mask.any():
            raise ValueError(f"reset_mask must be a bool array ({n},) with at least one True")
        envs = np.flatnonzero(mask)
        for i in envs:
            if seed[i] is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(seed[i])
        rows = None
        if "start_row" in options:
            rows = start_rows(self.world, options["start_row"], n)[envs]
        self._episodes.reset(envs, self._rngs, rows)
        self._started[envs] = True
        info = _scatter(self._episodes.reset_info(envs), envs, n)
        return self._episodes.observe(), _masked(info, mask)

    def step(self, actions):
        if not self._started.all():
            raise RuntimeError("call reset() for every sub-env before step()")
        n = self.num_envs
        obs, reward, terminated, truncated, step_info = self._episodes.step(actions, self._rngs)
        ended = terminated | truncated
        if not ended.any():
            return obs, reward, terminated, truncated, _masked(step_info, np.ones(n, dtype=bool))
        envs = np.flatnonzero(ended)
        final_obs = np.full(n, None, dtype=object)
        for i in envs:
            final_obs[i] = obs[i].copy()
        final_info = _masked(_scatter({k: v[envs] for k, v in step_info.items()}, envs, n), ended)
        self._episodes.reset(envs, self._rngs)
        obs = self._episodes.observe()
        # as SyncVectorEnv's SAME_STEP: a restarted env reports its reset info, not the ended step's
        info = _masked(step_info, ~ended)
        for key, value in self._episodes.reset_info(envs).items():
            if key not in info:
                info[key] = np.zeros((n, *value.shape[1:]), dtype=value.dtype)
                info[f"_{key}"] = np.zeros(n, dtype=bool)
            info[key][envs] = value
            info[f"_{key}"][envs] = True
        for key in STEP_INFO:
            if key not in RESET_INFO:
                info[key][envs] = 0
        info.update(final_obs=final_obs, _final_obs=ended.copy(), final_info=final_info)
        info["_final_info"] = ended.copy()
        return obs, reward, terminated, truncated, info
