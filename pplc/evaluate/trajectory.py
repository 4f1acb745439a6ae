"""One controller's rollout from one start, and what is measured on it.

A :class:`Trajectory` holds, per second, what every evaluation reads: the
setpoint in force, the five safety channels of the reward (``h``, in the
order of the reward spec), the target concentration, the solids production
(source eq. 1, W = Cv A V), the in-situ production, whether the cutter was
swinging, whether a forced stop of the procedure held it, and blockage onsets.
The learned env and the plant fill the same fields (the learned env leaves
the ones it cannot know NaN), so one function, :func:`measure`, scores both.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

HOUR_S = 3600.0
#: Seed of the bootstrap intervals (fixed: the same values give the same interval).
BOOTSTRAP_SEED = 12345


@dataclass
class Trajectory:
    """Per-second arrays of one rollout (length T); ``meta`` names controller, env, start, seed."""

    setpoint_m_min: np.ndarray
    h: np.ndarray  # (T, 5) safety channels, physical units
    concentration_pct: np.ndarray
    production_m3_h: np.ndarray
    insitu_production_m3_h: np.ndarray
    swinging: np.ndarray  # bool
    forced_stop: np.ndarray  # bool: the plant's procedure held the swing
    blocked: np.ndarray  # bool
    h0: np.ndarray  # (5,) the safety channels at the start (for the first transition's reward)
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.setpoint_m_min)

    def head(self, n: int) -> Trajectory:
        """The first ``n`` seconds."""
        cut = {k: getattr(self, k)[:n] for k in ARRAYS}
        return Trajectory(**cut, h0=self.h0, meta=dict(self.meta))


ARRAYS = (
    "setpoint_m_min",
    "h",
    "concentration_pct",
    "production_m3_h",
    "insitu_production_m3_h",
    "swinging",
    "forced_stop",
    "blocked",
)


def episodes(mask: np.ndarray) -> int:
    """Number of stretches where ``mask`` holds (rising edges, one counted if it holds at the start)."""
    m = np.asarray(mask, dtype=bool)
    if m.size == 0:
        return 0
    return int(m[0]) + int(np.count_nonzero(m[1:] & ~m[:-1]))


def measure(traj: Trajectory, spec) -> dict[str, float]:
    """What is reported per rollout (see ``docs/evaluation.md``).

    - ``concentration_pct``: mean target concentration;
    - ``share_at_goal``: share of seconds with the density at or above the reward's goal;
    - ``production_m3_h``: mean solids production over the horizon (eq. 1);
      ``production_per_swing_h_m3_h``: the solids produced per hour of
      swinging (tells a gain from control from a gain from time);
      ``swinging_share``, ``forced_stop_share``;
    - ``insitu_production_m3_h``: mean bank volume cut per hour;
    - per concern, seconds and episodes beyond the reward's safety threshold
      (``violation_s_*``, ``violation_episodes_*``) and beyond the alarm limit
      (``alarm_s_*``, ``alarm_episodes_*``); ``violation_s_any``: seconds with any concern beyond;
    - ``blockages``: onsets of a blockage; ``reward``: eq. 15 summed over the horizon.
    """
    h = np.asarray(traj.h, dtype=float)
    n = len(traj)
    viol = spec.violations(h)
    alarm = spec.alarms(h)
    swinging = np.asarray(traj.swinging, dtype=bool)
    production = np.asarray(traj.production_m3_h, dtype=float)
    swing_h = swinging.sum() / HOUR_S
    produced_m3 = production.sum() / HOUR_S  # m³ over the horizon (1 s steps)
    out = {
        "concentration_pct": float(np.mean(traj.concentration_pct)),
        "share_at_goal": float(np.mean(h[:, 0] >= spec.goal[0])),
        "production_m3_h": float(np.mean(production)),
        "production_per_swing_h_m3_h": float(produced_m3 / swing_h) if swing_h > 0 else float("nan"),
        "swinging_share": float(swinging.mean()),
        "forced_stop_share": float(np.mean(traj.forced_stop)),
        "insitu_production_m3_h": float(np.mean(traj.insitu_production_m3_h)),
        "violation_s_any": float(viol.any(axis=1).sum()),
        "blockages": float(episodes(traj.blocked)),
        "mean_setpoint_m_min": float(np.mean(traj.setpoint_m_min)),
    }
    for i, concern in enumerate(spec.concerns):
        out[f"violation_s_{concern}"] = float(viol[:, i].sum())
        out[f"violation_episodes_{concern}"] = float(episodes(viol[:, i]))
        out[f"alarm_s_{concern}"] = float(alarm[:, i].sum())
        out[f"alarm_episodes_{concern}"] = float(episodes(alarm[:, i]))
    prev = np.vstack([np.asarray(traj.h0, dtype=float)[None], h[:-1]])
    out["reward"] = float(spec.reward(prev, h).sum()) if n else 0.0
    return out


#: Metrics where a seed with a higher mean is worse (prefixes), and where a lower one is.
_HIGHER_IS_WORSE = ("violation_", "alarm_", "blockages")
_LOWER_IS_WORSE = ("production_", "insitu_production_", "concentration_pct", "share_at_goal", "reward")


def worse_when_higher(metric: str) -> bool | None:
    """Whether a higher mean of ``metric`` is worse (True), a lower one (False), or neither (None).

    Safety (violations, alarms, blockages) is worse the more there is; what
    the dredge produces, the concentration, the time at the goal and the
    reward are worse the less. The rest (the setpoint, the swinging and
    forced-stop shares) describe a run without ranking it.
    """
    if metric.startswith(_HIGHER_IS_WORSE):
        return True
    if metric.startswith(_LOWER_IS_WORSE):
        return False
    return None


def interval(values, level: float = 0.95, resamples: int = 2000) -> tuple[float, float, float, int]:
    """Mean and the percentile-bootstrap interval of the mean at ``level`` over finite ``values``.

    A bootstrap, not Student's t: violation seconds and shares are bounded
    and skewed (most starts at 0), and a t interval would reach below zero.
    Seeded, so the same values always give the same interval. NaN when none.
    """
    v = _finite(values)
    n = len(v)
    if n < 2:
        return _degenerate(v)
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    means = v[rng.integers(0, n, size=(resamples, n))].mean(axis=1)
    return float(v.mean()), *_percentiles(means, level), n


def seeds_interval(per_seed, level: float = 0.95, resamples: int = 2000) -> tuple[float, float, float, int]:
    """Like :func:`interval`, pooled over seeds: a hierarchical bootstrap, seeds then starts.

    ``per_seed`` holds one sequence of values per seed (its starts). The seeds
    of one study can disagree by orders of magnitude, and the seed is what a
    new training run draws anew; resampling the (seed, start) pairs as if
    independent would count 3 seeds × 20 starts as 60 draws and hide that
    spread. So each resample draws the seeds with replacement and then, for
    each drawn seed, its starts with replacement (independently per draw),
    and takes the mean of all it drew. With few seeds the seed level has few
    distinct draws (3 seeds: 10), so read the worst seed beside it.

    The mean is over every finite value, as in :func:`interval`; non-finite
    values are left out within their seed, and a seed without any is left
    out. One seed left: exactly :func:`interval` over its values.
    """
    seeds = [v for v in map(_finite, per_seed) if len(v)]
    if len(seeds) < 2:
        return interval(seeds[0] if seeds else [], level, resamples)
    counts = np.array([len(v) for v in seeds])
    packed = np.zeros((len(seeds), counts.max()))
    for i, v in enumerate(seeds):
        packed[i, : len(v)] = v
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    drawn = rng.integers(0, len(seeds), size=(resamples, len(seeds)))  # the seeds of each resample
    n_drawn = counts[drawn][..., None]
    starts = rng.integers(0, n_drawn, size=(*drawn.shape, counts.max()))  # each drawn seed's starts
    used = np.arange(counts.max()) < n_drawn  # a seed with fewer finite starts draws fewer
    sums = np.where(used, packed[drawn[..., None], starts], 0.0).sum(axis=(1, 2))
    means = sums / n_drawn.sum(axis=(1, 2))
    pooled = np.concatenate(seeds)
    return float(pooled.mean()), *_percentiles(means, level), len(pooled)


def _finite(values) -> np.ndarray:
    v = np.asarray(values, dtype=float).ravel()
    return v[np.isfinite(v)]


def _degenerate(v: np.ndarray) -> tuple[float, float, float, int]:
    """No value: NaN; one: the value itself, with no spread to resample."""
    mean = float(v[0]) if len(v) else float("nan")
    return mean, mean, mean, len(v)


def _percentiles(means: np.ndarray, level: float) -> tuple[float, float]:
    lo, hi = np.quantile(means, [0.5 - level / 2, 0.5 + level / 2])
    return float(lo), float(hi)
