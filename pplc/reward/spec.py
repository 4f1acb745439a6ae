"""The safety-aware reward (source §4.3.2, eq. 14-19): the spec and the reward of a transition.

The codes the CNN predicts have no physical meaning; the learned environment
decodes them through the SDAE back to physical channels, and this module
judges those. The **evaluation vector** ``h`` holds one physical channel per
safety concern of the source, in the order of :data:`pplc.channels.SAFETY_CONCERNS`::

    h = (density, cutter motor current, underwater-pump motor current, suction vacuum, flow velocity)

The channels are found by their roles in the clean channel table
(:func:`pplc.channels.read_channel_table`) and confirmed by the SOM ranking
(``som/contributions.csv``); ``reward/spec.json`` says which and why.

**Concentration.** The source's first concern is the slurry concentration.
Here ``h[0]`` is the *density* channel, the one with the alarm
(ρ_m > 1.45 t/m³), and it serves both roles: its safety threshold protects
against over-concentration, and its goal is set from the rows of highest
*concentration* (the target channel, e.g. ``slurry_cv_pct``), so "close to the
goal" means "high concentration". Density is an affine function of the
volumetric concentration (ρ_m = ρ_w + Cv (ρ_s − ρ_w)), so after the min-max
normalisation of eq. 14 the two carry the same information.

Definitions (``x̂`` is normalised, all distances Euclidean in normalised units):

- eq. 14, min-max normalisation from the training rows:
  ``ĥ_i = (h_i − min_i) / (max_i − min_i)``.
- **Goal** ``ĥ_goal``: among training rows that are *safe* (no concern beyond
  its safety threshold), those in the top ``1 − goal_quantile`` of the target
  concentration (default the top decile); the goal is their per-channel
  median. So it is a state the operator actually reached, at high
  concentration, with the other channels at the levels that came with it.
  ``goal: holdable`` takes the safe rows near the highest concentration the
  discharge line can hold instead (:mod:`pplc.reward.goal`).
- **Safety thresholds** ``h_safe``: the bound of the central Gaussian
  confidence interval at level ``confidence`` (default 0.95) of each channel's
  training distribution, on its alarm side: ``μ + z σ`` for an upper alarm,
  ``μ − z σ`` for a lower one, ``z = Φ⁻¹((1 + confidence) / 2)`` (1.96 at
  0.95); never beyond the alarm limit of ``channels.csv`` (clamped to it).
- eq. 15, the reward of a transition ``h_t → h_{t+1}``: ``r = r^j + w_s r^s``
  (``w_s`` = ``safety_weight``, default 1).
- eq. 16, the distance to the goal ``d_t = ‖ĥ_t − ĥ_goal‖``.
- eq. 17, the tendency term: ``r^j = 0`` if ``d_{t+1} ≤ d_t`` (moving towards
  the goal, or standing), else ``r^j = −(d_{t+1} − d_t)`` (``tendency:
  one_sided``, the source's).
- ``tendency: signed``, the loophole closed: ``r^j = d_t − d_{t+1}``, moving
  towards the goal earns what moving away costs. With eq. 17 as written no
  transition earns anything: the return is at most 0, and a controller that
  stops swinging, so that the state settles far from the goal, scores that
  maximum while producing nothing. The signed term is the same per-step
  quantity; its discounted sum is ``d_0 − (1 − γ) Σ γ^{t−1} d_t − γ^{T−1} d_T``,
  so it ranks policies by how close to the goal they keep the state, which is
  what eq. 16-17 intend (``docs/reward.md``).
- eq. 18, the safety term on the state reached: ``r^s = 0`` if ``h_{t+1}`` is
  safe, else ``r^s = −d^s_{t+1}``.
- eq. 19, the distance to the safety thresholds, over the *violated* concerns
  only: ``d^s = sqrt(Σ_{i violated} (ĥ_i − ĥ_safe,i)²)``. The concerns are
  directional: concern ``i`` is violated when ``h_i > h_safe,i`` for an upper
  limit (density, currents, vacuum) and when ``h_i < h_safe,i`` for the lower
  limit (flow velocity); a concern on its safe side adds nothing, however far
  from its threshold it is.

Everything is vectorised over leading axes: ``h`` may be ``(5,)``, ``(B, 5)``
or ``(B, T, 5)``, physical units, NumPy arrays (or anything ``np.asarray``
takes). ``RewardSpec.load("reward/spec.json")`` gives the learned env and the
agents ``.channels``, ``.evaluate(h_prev, h_next)``, ``.reward(...)`` and
``.violations(h)``.

This module holds the spec and eq. 14-19. Building the spec from logs is
:mod:`pplc.reward.build`, the operator's baseline :mod:`pplc.reward.baseline`,
its figure :mod:`pplc.reward.figures`, and the stage, which writes
``reward/spec.json`` and scores the operator's own logged trajectory
(``reward/operator_baseline.json``, ``reward/operator_reward.png``: the
baseline the agents must beat), :mod:`pplc.reward.stage`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pplc.io import read_json, write_json

FORMAT = "pplc.reward_spec"
FORMAT_VERSION = 1
# eq. 17 as the source writes it, and the signed term that closes its loophole (module docstring)
TENDENCIES = ("one_sided", "signed")

CONCERN_LABELS = {
    "density": "concentration / density",
    "cutter_current": "cutter motor current",
    "pump_current": "underwater-pump motor current",
    "vacuum": "suction vacuum",
    "velocity": "pipeline flow velocity",
}


@dataclass(frozen=True)
class RewardSpec:
    """Everything the reward needs, in physical units; ``meta`` is carried through save/load."""

    channels: tuple[str, ...]
    concerns: tuple[str, ...]
    sides: tuple[str, ...]
    minimum: np.ndarray
    maximum: np.ndarray
    goal: np.ndarray
    threshold: np.ndarray
    alarm: np.ndarray
    safety_weight: float = 1.0
    tendency: str = "one_sided"
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        for name in ("minimum", "maximum", "goal", "threshold", "alarm"):
            a = np.asarray(getattr(self, name), dtype=float).copy()
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "channels", tuple(self.channels))
        object.__setattr__(self, "concerns", tuple(self.concerns))
        object.__setattr__(self, "sides", tuple(self.sides))
        k = len(self.channels)
        if not (len(self.concerns) == len(self.sides) == k) or any(
            getattr(self, n).shape != (k,) for n in ("minimum", "maximum", "goal", "threshold", "alarm")
        ):
            raise ValueError("every field of a RewardSpec needs one entry per channel")
        if self.tendency not in TENDENCIES:
            raise ValueError(f"tendency must be one of {TENDENCIES}, got {self.tendency!r}")
        if any(s not in ("high", "low") for s in self.sides):
            raise ValueError(f"sides must be 'high' or 'low', got {self.sides}")
        high = np.array([s == "high" for s in self.sides])
        object.__setattr__(self, "_high", high)
        span = self.maximum - self.minimum
        object.__setattr__(self, "_span", np.where(span > 0, span, 1.0))
        # the normalised goal and thresholds, once: the learned env evaluates eq. 15-19 every step
        object.__setattr__(self, "_goal_normalized", self.normalize(self.goal))
        object.__setattr__(self, "_threshold_normalized", self.normalize(self.threshold))

    def __eq__(self, other) -> bool:
        if not isinstance(other, RewardSpec):
            return NotImplemented
        same = (self.channels, self.concerns, self.sides, self.safety_weight, self.tendency) == (
            other.channels,
            other.concerns,
            other.sides,
            other.safety_weight,
            other.tendency,
        )
        arrays = ("minimum", "maximum", "goal", "threshold", "alarm")
        return same and all(
            np.array_equal(getattr(self, a), getattr(other, a), equal_nan=True) for a in arrays
        )

    __hash__ = None

    # -- eq. 14 --------------------------------------------------------------
    def normalize(self, h) -> np.ndarray:
        h = self._checked(h)
        return (h - self.minimum) / self._span

    def _checked(self, h) -> np.ndarray:
        """``h`` as a float array whose last axis holds one value per channel."""
        h = np.asarray(h, dtype=float)
        if h.shape[-1:] != (len(self.channels),):
            raise ValueError(f"expected last axis of length {len(self.channels)}, got shape {h.shape}")
        return h

    @property
    def goal_normalized(self) -> np.ndarray:
        return self._goal_normalized.copy()

    @property
    def threshold_normalized(self) -> np.ndarray:
        return self._threshold_normalized.copy()

    # -- directional checks ----------------------------------------------------
    def violations(self, h) -> np.ndarray:
        """``(..., 5)`` bool: concern beyond its safety threshold on its alarm side."""
        h = self._checked(h)
        return np.where(self._high, h > self.threshold, h < self.threshold)

    def alarms(self, h) -> np.ndarray:
        """``(..., 5)`` bool: concern beyond its alarm limit (False where there is none)."""
        h = self._checked(h)
        with np.errstate(invalid="ignore"):
            beyond = np.where(self._high, h > self.alarm, h < self.alarm)
        return beyond & np.isfinite(self.alarm)

    # -- eq. 15-19 -------------------------------------------------------------
    def evaluate(self, h_prev, h_next) -> dict[str, np.ndarray]:
        """Reward and components for transitions ``h_prev → h_next`` (:func:`reward_components`)."""
        return reward_components(h_prev, h_next, self)

    def reward(self, h_prev, h_next) -> np.ndarray:
        return reward(h_prev, h_next, self)

    # -- files -----------------------------------------------------------------
    def to_dict(self) -> dict:
        def opt(a):
            return [None if not math.isfinite(v) else float(v) for v in a]

        core = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "channels": list(self.channels),
            "concerns": list(self.concerns),
            "sides": list(self.sides),
            "min": self.minimum.tolist(),
            "max": self.maximum.tolist(),
            "goal": self.goal.tolist(),
            "goal_normalized": self.goal_normalized.tolist(),
            "threshold": self.threshold.tolist(),
            "threshold_normalized": self.threshold_normalized.tolist(),
            "alarm": opt(self.alarm),
            "safety_weight": float(self.safety_weight),
            "tendency": self.tendency,
        }
        return {**core, **{k: v for k, v in self.meta.items() if k not in core}}

    @classmethod
    def from_dict(cls, d: dict) -> RewardSpec:
        if d.get("format") != FORMAT:
            raise ValueError(f"not a reward spec (format {d.get('format')!r}, expected {FORMAT!r})")
        if int(d.get("version", 0)) > FORMAT_VERSION:
            raise ValueError(f"reward spec version {d['version']} is newer than this code ({FORMAT_VERSION})")
        core = {"format", "version", "channels", "concerns", "sides", "min", "max", "goal", "threshold"}
        core |= {"alarm", "safety_weight", "tendency", "goal_normalized", "threshold_normalized"}
        return cls(
            channels=d["channels"],
            concerns=d["concerns"],
            sides=d["sides"],
            minimum=d["min"],
            maximum=d["max"],
            goal=d["goal"],
            threshold=d["threshold"],
            alarm=[np.nan if v is None else v for v in d["alarm"]],
            safety_weight=float(d.get("safety_weight", 1.0)),
            # a spec written before the option existed is the source's eq. 17
            tendency=str(d.get("tendency", "one_sided")),
            meta={k: v for k, v in d.items() if k not in core},
        )

    def save(self, path) -> None:
        write_json(path, self.to_dict())

    @classmethod
    def load(cls, path) -> RewardSpec:
        return cls.from_dict(read_json(path))


def reward_components(h_prev, h_next, spec: RewardSpec) -> dict[str, np.ndarray]:
    """Eq. 15-19 for a batch of transitions, physical units in, shape ``(...)`` out.

    Returns ``reward`` (eq. 15), ``tendency`` (r^j, eq. 17 or its signed form), ``safety`` (r^s,
    eq. 18), ``distance_prev`` / ``distance_next`` (eq. 16),
    ``safety_distance`` (eq. 19, violated concerns only, of ``h_next``) and
    ``violations`` (``(..., 5)`` bool, of ``h_next``).
    """
    z_prev, z_next = spec.normalize(h_prev), spec.normalize(h_next)  # eq. 14
    goal = spec._goal_normalized
    # eq. 16 (Euclidean norms written out: np.linalg.norm's own arithmetic, without its overhead)
    d_prev = np.sqrt(np.add.reduce(np.square(z_prev - goal), axis=-1))
    d_next = np.sqrt(np.add.reduce(np.square(z_next - goal), axis=-1))
    if spec.tendency == "signed":
        tendency = d_prev - d_next  # closer earns what farther costs: no return for standing still far off
    else:
        tendency = -np.maximum(d_next - d_prev, 0.0)  # eq. 17: 0 when closer (or equal), else −increase
    violated = spec.violations(h_next)
    gap = np.where(violated, z_next - spec._threshold_normalized, 0.0)
    d_safe = np.sqrt(np.sum(gap**2, axis=-1))  # eq. 19: only the violated concerns count
    safety = -d_safe  # eq. 18: 0 when safe
    return {
        "reward": tendency + spec.safety_weight * safety,  # eq. 15
        "tendency": tendency,
        "safety": safety,
        "distance_prev": d_prev,
        "distance_next": d_next,
        "safety_distance": d_safe,
        "violations": violated,
    }


def reward(h_prev, h_next, spec: RewardSpec) -> np.ndarray:
    """Eq. 15: ``r = r^j + w_s r^s`` for each transition, shape ``(...)`` for ``(..., 5)`` inputs."""
    return reward_components(h_prev, h_next, spec)["reward"]
