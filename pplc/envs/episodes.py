"""N episodes in the learned world, stepped together: the one step both environments run.

:class:`~pplc.envs.learned.LearnedDredgerEnv` is a batch of one,
:class:`~pplc.envs.vector.LearnedDredgerVectorEnv` a batch of N; both step
through :meth:`EpisodeBatch.step`, so they agree by construction. Randomness
comes only from the generators the caller passes, one per episode and drawn
in a fixed order (start row at a reset; ensemble member, then transition
noise, at a step), so an episode's trajectory depends on its own generator
alone, never on its neighbours in the batch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import torch

from pplc.envs.action import ActionMap
from pplc.envs.options import ENV_KEYWORDS, TrainingOptions, WorldOptions
from pplc.envs.world import LearnedWorld

#: Keys of a step's info (each an array over the batch; ``violations`` and ``safety_channels`` (N, 5)).
STEP_INFO = (
    "tendency",
    "safety",
    "uncertainty_penalty",
    "violations",
    "concentration",
    "setpoint_m_min",
    "ensemble_std",
    "safety_channels",
)
#: Keys of a reset's info: the state the episode starts from.
RESET_INFO = ("start_row", "setpoint_m_min", "concentration", "safety_channels")


@dataclass(frozen=True)
class EpisodeOptions:
    """How an episode runs: its ``horizon`` (steps, truncated after; Table 4: 500), the ``world`` it
    runs in and the ``training`` options of its reward (:mod:`pplc.envs.options` declares both).

    ``world.bounded`` and the rate limit are applied by the world and its
    :class:`ActionMap`; they are here so that the options say what the episodes run in.
    """

    horizon: int = 500
    world: WorldOptions = field(default_factory=WorldOptions)
    training: TrainingOptions = field(default_factory=TrainingOptions)

    def __post_init__(self):
        if int(self.horizon) != self.horizon or self.horizon < 1:
            raise ValueError(f"horizon must be a positive integer, got {self.horizon!r}")

    @classmethod
    def from_keywords(cls, horizon: int, keywords: dict, bounded: bool | None = None) -> EpisodeOptions:
        """The options of an env constructor's keywords (:data:`~pplc.envs.options.ENV_KEYWORDS`),
        in a world bounded as ``bounded`` (the world's own)."""
        unknown = [k for k in keywords if k not in ENV_KEYWORDS]
        if unknown:
            raise TypeError(
                f"unknown option(s) {', '.join(map(repr, unknown))} of the learned env; "
                f"its options: horizon, {', '.join(ENV_KEYWORDS)}"
            )
        world = WorldOptions(
            bounded=bounded, **{k: v for k, v in keywords.items() if k in WorldOptions.names()}
        )
        training = TrainingOptions(**{k: v for k, v in keywords.items() if k in TrainingOptions.names()})
        return cls(horizon, world, training)


class EpisodeBatch:
    """N episodes' state (raw code windows, setpoints, decoded channels, step counts) and their step.

    ``reset(envs, rngs)`` starts new episodes for the indices ``envs``;
    ``step(actions, rngs)`` advances all N one second. ``rngs`` holds one
    ``numpy.random.Generator`` per episode of the batch.
    """

    def __init__(self, world: LearnedWorld, n: int, options: EpisodeOptions, action_map: ActionMap):
        self.world, self.n, self.options, self.action_map = world, int(n), options, action_map
        self.noise_std = options.world.transition_noise * world.residual_std
        self.history = torch.zeros(self.n, world.window, world.code_dim)
        self.setpoint = np.zeros(self.n)
        self.decoded = np.zeros((self.n, len(world.spec.channels) + 1))  # safety channels, target
        self.start_row = np.zeros(self.n, dtype=np.int64)
        self.t = np.zeros(self.n, dtype=np.int64)

    def observe(self) -> np.ndarray:
        return self.world.observe(self.history)

    def reset(self, envs: Sequence[int], rngs: Sequence[np.random.Generator], rows=None) -> None:
        """New episodes for ``envs``: each a start row drawn from its own generator (or given ``rows``)."""
        envs = np.asarray(envs, dtype=np.int64)
        starts = self.world.starts
        if rows is None:
            rows = np.array([starts[rngs[i].integers(len(starts))] for i in envs], dtype=np.int64)
        rows = np.asarray(rows, dtype=np.int64).reshape(len(envs))
        window = self.world.windows(rows)
        with torch.inference_mode():
            self.history[envs] = window
            self.decoded[envs] = self.world.decoder(window[:, -1])
        self.setpoint[envs] = self.world.setpoints[rows]  # the operator's setpoint at the window's last row
        self.start_row[envs] = rows
        self.t[envs] = 0

    def reset_info(self, envs) -> dict[str, np.ndarray]:
        envs = np.asarray(envs, dtype=np.int64)
        return {
            "start_row": self.start_row[envs].copy(),
            "setpoint_m_min": self.setpoint[envs].copy(),
            "concentration": self.decoded[envs, -1].copy(),
            "safety_channels": self.decoded[envs, :-1].copy(),
        }

    def step(self, actions, rngs: Sequence[np.random.Generator]):
        """One second for every episode: (obs, reward, terminated, truncated, info), arrays over the batch.

        The setpoint follows the action through the :class:`ActionMap`; the
        next code is the ensemble's mean plus the transition noise (in a
        ``bounded`` world, kept within the state's training range); the reward
        is eq. 15 on the decoded safety channels of the last and the next code.
        """
        world, opt, n = self.world, self.options.world, self.n
        actions = np.asarray(actions, dtype=np.float64).reshape(n)
        if not np.isfinite(actions).all():
            raise ValueError(f"actions must be finite, got {actions}")
        setpoint = self.action_map.to_setpoint(actions, self.setpoint)
        with torch.inference_mode():
            members = world.model.members_torch(self.history, torch.from_numpy(setpoint.astype(np.float32)))
            k = members.shape[0]
            if k > 1:
                std, nxt = torch.std_mean(members, dim=0)  # ddof 1, as DynamicsModel.predict
                spread = std.mean(1).double().numpy()
            else:
                nxt, spread = members[0], np.zeros(n)
            if opt.transition_noise > 0:
                eps = np.stack([rng.standard_normal(world.code_dim) for rng in rngs])
                nxt = nxt + torch.from_numpy((eps * self.noise_std).astype(np.float32))
            if world.bounded:  # the state within its training range (LearnedWorld's ``bounded``)
                nxt = torch.clamp(nxt, world.state_low, world.state_high)
            decoded = world.decoder(nxt)
            if world.line_memory is not None:  # M1 on the decoded concentration, not the network's guess
                m = world.line_memory.step(self.history[:, -1, -1].double().numpy(), decoded[:, -1])
                nxt[:, -1] = torch.from_numpy(m.astype(np.float32))
            self.history = torch.cat([self.history[:, 1:], nxt[:, None]], dim=1)
        parts = world.spec.evaluate(self.decoded[:, :-1], decoded[:, :-1])  # eq. 14-19
        penalty = self.options.training.uncertainty_penalty * spread
        self.decoded, self.setpoint = decoded, setpoint
        self.t += 1
        info = {
            "tendency": parts["tendency"],
            "safety": parts["safety"],
            "uncertainty_penalty": penalty,
            "violations": parts["violations"],
            "concentration": decoded[:, -1].copy(),
            "setpoint_m_min": setpoint.copy(),
            "ensemble_std": spread,
            "safety_channels": decoded[:, :-1].copy(),
        }
        terminated = np.zeros(n, dtype=bool)  # the learned world never ends an episode early
        truncated = self.t >= self.options.horizon
        return self.observe(), parts["reward"] - penalty, terminated, truncated, info
