"""The setpoint a controller puts out: the one :class:`~pplc.envs.action.ActionMap`; holding; slowing down.

Every controller moves the swing-speed setpoint the same way the agents
learned to: through the :class:`ActionMap` of the training (its range and its
rate limit from the previous setpoint), so no controller can jump the lever
or leave the range, whatever it computes. :class:`Actuator` adds the two
fall-backs the guards need, both rate-limited the same way:

- *hold*: keep the previous setpoint;
- *slow down*: move towards ``safe_speed_m_min``, never faster than before
  (a controller that cannot see the dredger swings no faster than it did).

The previous setpoint starts as the operator's lever when the first row
carries it (a bumpless take-over), else as the safe speed, unless
:meth:`Actuator.reset` is given one.
"""

from __future__ import annotations

import math

import numpy as np

from pplc.envs.action import ActionMap

#: The safe speed, when none is given, as a share of the setpoint range above its low end.
SAFE_SHARE = 0.25


class Actuator:
    """Setpoint state of one stream: ``act(a)``, ``toward(setpoint)``, ``hold()``, ``slow()`` → m/min."""

    def __init__(self, action_map: ActionMap, safe_speed_m_min: float | None = None):
        self.action_map = action_map
        low, high = action_map.low, action_map.high
        safe = low + SAFE_SHARE * (high - low) if safe_speed_m_min is None else float(safe_speed_m_min)
        if not (math.isfinite(safe) and low <= safe <= high):
            raise ValueError(f"the safe speed must lie in the setpoint range [{low}, {high}], got {safe}")
        self.safe_speed_m_min = safe
        self.previous: float | None = None

    @property
    def limits(self) -> tuple[float, float]:
        return self.action_map.low, self.action_map.high

    def reset(self, setpoint_m_min: float | None = None) -> None:
        """Forget the previous setpoint, or start from ``setpoint_m_min`` (clipped to the range)."""
        self.previous = None
        if setpoint_m_min is not None:
            self.start(setpoint_m_min)

    def start(self, setpoint_m_min: float) -> None:
        """Take the operator's lever as the previous setpoint, unless there is one (NaN: the safe speed)."""
        if self.previous is None:
            low, high = self.limits
            s = float(setpoint_m_min)
            self.previous = min(max(s, low), high) if math.isfinite(s) else self.safe_speed_m_min

    def _set(self, setpoint: np.ndarray) -> float:
        self.previous = float(setpoint)
        return self.previous

    def act(self, a: float) -> float:
        """The setpoint for action ``a`` in [-1, 1] (``ActionMap.to_setpoint`` from the previous one)."""
        return self._set(self.action_map.to_setpoint(a, self.previous))

    def toward(self, setpoint_m_min: float) -> float:
        """One rate-limited step from the previous setpoint towards ``setpoint_m_min`` (clipped)."""
        return self._set(
            self.action_map.to_setpoint(self.action_map.to_action(setpoint_m_min), self.previous)
        )

    def hold(self) -> float:
        return self.previous

    def slow(self) -> float:
        """One rate-limited step towards the safe speed, never up."""
        if self.previous <= self.safe_speed_m_min:
            return self.previous
        return self.toward(self.safe_speed_m_min)
