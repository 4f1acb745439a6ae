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


def interval(values, level: float = 0.95, resamples: int = 2000) -> tuple[float, float, float, int]:
    """Mean and the percentile-bootstrap interval of the mean at ``level`` over finite ``values``.

    A bootstrap, not Student's t: violation seconds and shares are bounded
    and skewed (most starts at 0), and a t interval would reach below zero.
    Seeded, so the same values always give the same interval. NaN when none.
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    n = len(v)
    if n == 0:
        return float("nan"), float("nan"), float("nan"), 0
    mean = float(v.mean())
    if n == 1:
        return mean, mean, mean, 1
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    means = v[rng.integers(0, n, size=(resamples, n))].mean(axis=1)
    lo, hi = np.quantile(means, [0.5 - level / 2, 0.5 + level / 2])
    return mean, float(lo), float(hi), n
