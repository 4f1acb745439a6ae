"""Parameters of the agents (no torch here: the config schema is built from them).

:class:`AgentParams` holds the keys both algorithms share (Table 4 and the usual
TD3 / PER / SD3 settings). What makes TD3 (Alg. 1) and DDPG (eq. 20-22) differ
is five switches, :func:`algorithm_defaults`; a switch left ``None`` in
``AgentParams`` takes its algorithm's value (set one to run an ablation, e.g.
TD3 without PER).

:class:`Params` is the config section ``agents:`` of both agent stages
(``agent`` and ``agents-compare``): ``AgentParams``, the job's algorithm and
seeds, the learned env's options (declared in :mod:`pplc.envs.options`) and
the fixed starts the policies are scored from.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from pplc import params as P
from pplc.envs.options import TrainingOptions, WorldOptions, option
from pplc.io import UserInputError
from pplc.params import param

ALGOS = ("td3", "ddpg")
SWITCHES = ("per", "softmax", "twin", "delay", "smoothing")

_ALGORITHM_DEFAULTS = {
    # Alg. 1: prioritised replay (eq. 23), softmax target (eq. 24), twin critics, delayed actor, smoothing
    "td3": {"per": True, "softmax": True, "twin": True, "delay": 5, "smoothing": True},
    # eq. 20-22: uniform replay, one critic, actor every step, y = r + γ(1-d) Q'(s', μ'(s'))
    "ddpg": {"per": False, "softmax": False, "twin": False, "delay": 1, "smoothing": False},
}


@dataclass(frozen=True)
class AgentParams:
    """TD3 (Alg. 1) or DDPG (eq. 20-22) against the learned dredger (source §4.4, Table 4)."""

    episodes: int = param(1000, "Training episodes per seed (Table 4).", minimum=1)
    episode_steps: int = param(
        500, "Steps per episode (Table 4); every episode starts from a seeded reset.", minimum=1
    )
    decision_s: int = param(
        1,
        "Seconds each action is held (the decision interval): one agent step is this many seconds of "
        "the learned world, its reward their mean; gamma discounts per decision (the source: 1).",
        minimum=1,
    )
    batch_size: int = param(32, "Mini-batch of transitions per update (Table 4).", minimum=1)
    real_share: float = param(
        0.0,
        "Share of every mini-batch drawn from the logged transitions (the offline dataset; MBPO's and "
        "MOPO's real data), the rest from the model's replay buffer (0: the source's, model data only).",
        minimum=0,
        maximum=0.9,
    )
    actor_lr: float = param(0.001, "Actor learning rate alpha (Table 4).", exclusive_minimum=0)
    critic_lr: float = param(0.002, "Critic learning rate beta (Table 4).", exclusive_minimum=0)
    gamma: float = param(0.99, "Discount factor (Table 4).", minimum=0, maximum=1)
    tau: float = param(0.001, "Soft target update rate (Table 4).", exclusive_minimum=0, maximum=1)
    hidden: tuple[int, ...] = param(
        (64, 64), "Hidden widths of actor and critics (Table 4).", minimum=1, min_items=1
    )
    buffer_size: int = param(
        100_000, "Replay capacity per seed; the oldest transition goes first.", minimum=1
    )
    warmup_steps: int = param(1000, "Steps of uniformly random actions before learning starts.", minimum=0)
    explore_noise: float = param(
        0.1, "Std of the Gaussian exploration noise, in units of half the action range.", minimum=0
    )
    target_noise: float = param(
        0.2, "Std of the target policy noise (smoothing and softmax samples), half-range units.", minimum=0
    )
    target_noise_clip: float = param(0.5, "Clip of the target policy noise (half-range units).", minimum=0)
    per_alpha: float = param(0.6, "PER exponent zeta of p = (|TD| + eps)^zeta (eq. 23).", minimum=0)
    per_beta0: float = param(
        0.4, "Initial IS exponent beta of PER, annealed linearly to 1 (eq. 23).", minimum=0, maximum=1
    )
    per_eps: float = param(1e-6, "PER's eps: every transition keeps a chance.", exclusive_minimum=0)
    softmax_samples: int = param(10, "Target actions M sampled for the softmax target (eq. 24).", minimum=1)
    softmax_beta: float = param(
        0.05,
        "Inverse temperature of the softmax target (eq. 24); SD3's for BipedalWalker, Hopper, Humanoid.",
        minimum=0,
    )
    per: bool | None = param(None, "Prioritised replay (eq. 23); null: the algorithm's (td3 on, ddpg off).")
    softmax: bool | None = param(None, "Softmax target (eq. 24); null: the algorithm's (td3 on, ddpg off).")
    twin: bool | None = param(None, "Twin critics, min target; null: the algorithm's (td3 on, ddpg off).")
    delay: int | None = param(
        None,
        "Actor and target update every this many updates; null: the algorithm's (td3 5, ddpg 1).",
        minimum=1,
    )
    smoothing: bool | None = param(None, "Target policy smoothing; null: the algorithm's (td3 on, ddpg off).")
    checkpoint_every: int = param(
        50,
        "Episodes between checkpoints (results do not depend on it; each writes the replay buffers).",
        minimum=1,
    )
    log_every: int = param(10, "Episodes between progress lines.", minimum=1)

    def __post_init__(self):
        if self.real_share > 0 and self.decision_s > 1:
            raise UserInputError(
                "agents.real_share needs agents.decision_s 1: the logged transitions are one second long"
            )
        if self.episode_steps % self.decision_s:
            raise UserInputError(
                f"agents.episode_steps ({self.episode_steps}) must be a multiple of "
                f"agents.decision_s ({self.decision_s}): an episode is a whole number of decisions"
            )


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
    # the learned env's options (pplc.envs.options: WorldOptions, TrainingOptions)
    transition_noise: float = option("transition_noise")
    uncertainty_penalty: float = option("uncertainty_penalty")
    bounded: bool | None = option("bounded")
    rate_limit_m_min_per_s: float | None = option("rate_limit_m_min_per_s")
    rate_limit_percentile: float = option("rate_limit_percentile")
    eval_starts: int = param(
        20, "Fixed training windows where the operator is replayed and each policy scored.", minimum=1
    )

    def env_options(self) -> dict:
        """The learned env's keywords the agents train and are scored with (``bounded``: the world's)."""
        return {
            "horizon": self.episode_steps,
            **WorldOptions.of(self).env_kwargs(),
            **TrainingOptions.of(self).env_kwargs(),
        }


#: Keys that change what is learned (a checkpoint must match them); the rest only schedules I/O.
LEARNING_KEYS = tuple(
    f for f in AgentParams.__dataclass_fields__ if f not in ("checkpoint_every", "log_every")
)


def check_algo(algo: str) -> None:
    if algo not in ALGOS:
        raise UserInputError(f"unknown algorithm {algo!r}; known: {', '.join(ALGOS)}")


def algorithm_defaults(algo: str) -> dict:
    """The switches of ``algo`` (a fresh dict): ``per``, ``softmax``, ``twin``, ``delay``, ``smoothing``."""
    check_algo(algo)
    return dict(_ALGORITHM_DEFAULTS[algo])


def resolve(algo: str, params: AgentParams | dict | None = None) -> dict:
    """All learning parameters of ``algo`` as a plain dict, the switches filled in from its defaults.

    ``params`` is an :class:`AgentParams` or a mapping of some of its keys
    (checked: an unknown key or a bad value is a :class:`~pplc.io.UserInputError`).
    """
    if not isinstance(params, AgentParams):
        params = P.parse(AgentParams, dict(params or {}), "agent")
    cfg = {k: v for k, v in P.as_dict(params).items() if k in LEARNING_KEYS}
    for key, value in algorithm_defaults(algo).items():
        if cfg[key] is None:
            cfg[key] = value
    cfg["hidden"] = tuple(cfg["hidden"])
    return cfg
