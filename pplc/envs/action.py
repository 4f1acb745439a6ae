"""The agent's action as a swing-speed setpoint: one mapping for the learned env, plant and controller.

An agent acts in ``[-1, 1]`` (what TD3's tanh actor puts out, source §4.4);
the dredger takes a swing-speed setpoint in m/min. :class:`ActionMap` maps the
one linearly onto the setpoint range of the training logs and limits how fast
the setpoint may move, as an operator's lever (and the swing winches) would:
at most ``rate_limit`` m/min per second from the previous setpoint. The rate
limit is beyond the source; by default it is a high percentile of the
operator's own setpoint changes (:func:`dredging_rate_limit`), so the agent
moves the lever no faster than the operator did.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from pplc.runs import transitions


@dataclass(frozen=True)
class ActionMap:
    """``a ∈ [-1, 1]`` ↔ swing-speed setpoint in ``[low, high]`` m/min, moving ≤ ``rate_limit`` m/min/s.

    ``dt_s`` is the time between two setpoints (the 1 Hz logs: 1 s).
    Everything is vectorised (NumPy broadcasting) and returns float64.
    """

    low: float
    high: float
    rate_limit: float  # m/min per second
    dt_s: float = 1.0

    def __post_init__(self):
        if not (np.isfinite(self.low) and np.isfinite(self.high) and self.high > self.low):
            raise ValueError(f"need a setpoint range low < high, got [{self.low}, {self.high}]")
        if not self.rate_limit > 0:
            raise ValueError(f"the rate limit must be positive (m/min per s), got {self.rate_limit}")
        if not self.dt_s > 0:
            raise ValueError(f"dt_s must be positive, got {self.dt_s}")

    @property
    def max_step(self) -> float:
        """The largest setpoint change in one step (m/min)."""
        return self.rate_limit * self.dt_s

    def target(self, a) -> np.ndarray:
        """The setpoint the action asks for, before the rate limit: linear, ``-1 → low``, ``1 → high``."""
        a = np.minimum(np.maximum(np.asarray(a, dtype=np.float64), -1.0), 1.0)  # ufuncs: cheaper than clip
        return self.low + 0.5 * (a + 1.0) * (self.high - self.low)

    def to_setpoint(self, a, previous) -> np.ndarray:
        """The setpoint after one step from ``previous`` (m/min) towards ``target(a)``, rate-limited."""
        previous = np.asarray(previous, dtype=np.float64)
        step = np.minimum(np.maximum(self.target(a) - previous, -self.max_step), self.max_step)
        return np.minimum(np.maximum(previous + step, self.low), self.high)

    def to_action(self, setpoint) -> np.ndarray:
        """The action whose target is ``setpoint`` (clipped to ``[-1, 1]``): the inverse of :meth:`target`."""
        s = np.asarray(setpoint, dtype=np.float64)
        return np.clip(2.0 * (s - self.low) / (self.high - self.low) - 1.0, -1.0, 1.0)


def dredging_rate_limit(frame: pd.DataFrame, action: str, percentile: float = 99.0) -> float:
    """The ``percentile`` of |Δ setpoint| per second in the training logs while dredging (m/min per s).

    Over consecutive rows ``t → t+1`` of one run (one real second apart,
    :func:`pplc.runs.transitions`) of the training split, with the setpoint
    > 0 at both ends (the operator dredging, not stopped or starting up).
    NaN when there is no such pair.
    """
    if not 0 < percentile <= 100:
        raise ValueError(f"percentile must lie in (0, 100], got {percentile}")
    setpoint = frame[action].to_numpy(dtype=np.float64)
    t = transitions(frame)
    t = t[(frame["split"].to_numpy()[t] == "train") & (setpoint[t] > 0) & (setpoint[t + 1] > 0)]
    if len(t) == 0:
        return float("nan")
    return float(np.percentile(np.abs(setpoint[t + 1] - setpoint[t]), percentile))
