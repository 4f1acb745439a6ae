"""What every deployable controller shares: raw rows in, a guarded, rate-limited setpoint out.

A controller is fed one raw monitoring row per second and answers
``(swing_speed_m_min, reason)``. :class:`GuardedController` does everything
but the decision itself, the same way for the learned policy
(:class:`~pplc.controller.policy.Controller`) and the PI baseline
(:class:`~pplc.controller.pi.PIController`):

- reads the row: a mapping (``act``: channel name → value, plus the
  timestamp under ``timestamp``), or the fast path ``act_array(values, t)``
  with the readings in the order of ``channel_names`` given at construction
  (index arrays are computed once; no pandas per row);
- passes it through the :class:`~pplc.controller.guard.RowGuard`;
- holds, slows down or lets the subclass decide (``_decide``), and moves the
  setpoint only through the :class:`~pplc.controller.actuator.Actuator`
  (the training's ActionMap: range and rate limit).

Neither ``act`` nor ``act_array`` raises on bad data, returns NaN or leaves
the setpoint range. ``reason`` is ``"ok"`` when the controller acted, else a
short phrase: ``"hold: invalid <channel>"``, ``"hold: non-increasing
timestamp"``, ``"slow: missing <channel>"``, ``"warm-up 3/7"``, ... (the part
before the first colon is the kind).
"""

from __future__ import annotations

import math

import numpy as np

from pplc.controller.actuator import Actuator
from pplc.controller.guard import Check, RowGuard, Verdict, as_float, to_seconds
from pplc.envs.action import ActionMap

_ABSENT = object()


class GuardedController:
    """Base of the controllers: the row interface, the guard and the actuator (see the module docstring).

    Parameters
    ----------
    guard : the row guard of the channels the controller reads.
    action_map : the training's setpoint range and rate limit.
    channel_names : order of ``values`` in :meth:`act_array` (:meth:`set_channel_names`).
    timestamp : key of the timestamp in a row mapping.
    action_channel : the operator's setpoint channel; read from the first row for a bumpless start.
    safe_speed_m_min : where slowing down goes (default: a quarter up the setpoint range).
    """

    def __init__(
        self,
        guard: RowGuard,
        action_map: ActionMap,
        *,
        channel_names=None,
        timestamp: str = "timestamp",
        action_channel: str | None = None,
        safe_speed_m_min: float | None = None,
    ):
        self.guard = guard
        self.actuator = Actuator(action_map, safe_speed_m_min)
        self.timestamp = str(timestamp)
        self.action_channel = action_channel
        self._values = np.zeros(len(guard.channels))
        self._missing = np.zeros(len(guard.channels), dtype=bool)
        self.set_channel_names(channel_names)

    def set_channel_names(self, channel_names=None) -> None:
        """The order of ``values`` in :meth:`act_array` (None: :attr:`channels`, then the action channel).

        Channels the controller reads that are not among them count as
        missing in every row; names it does not read are ignored.
        """
        if channel_names is None:
            channel_names = [*self.guard.channels, *([self.action_channel] if self.action_channel else [])]
        self.channel_names = [str(c) for c in channel_names]
        position = {name: i for i, name in enumerate(self.channel_names)}
        idx = np.array([position.get(c, -1) for c in self.guard.channels], dtype=np.int64)
        self._absent = idx < 0
        self._idx = np.where(self._absent, 0, idx)
        self._action_idx = position.get(self.action_channel, -1) if self.action_channel else -1

    # ---- public ------------------------------------------------------------------
    @property
    def limits(self) -> tuple[float, float]:
        """The setpoint range (m/min): no output ever leaves it."""
        return self.actuator.limits

    @property
    def channels(self) -> list[str]:
        """The channels the controller reads (a row needs these keys)."""
        return list(self.guard.channels)

    def reset(self, setpoint_m_min: float | None = None) -> None:
        """Start a new stream; ``setpoint_m_min``: the setpoint in force (else the first row's lever)."""
        self.guard.reset()
        self.actuator.reset(setpoint_m_min)
        self._restart()

    def act(self, row) -> tuple[float, str]:
        """``(swing_speed_m_min, reason)`` for one raw row (a mapping: channel → value, and the timestamp)."""
        return self._step(*self._read(row), acting=True)

    def act_array(self, values, t) -> tuple[float, str]:
        """The fast path: ``values`` in ``channel_names`` order, ``t`` in seconds (or a timestamp)."""
        return self._step(*self._read_array(values, t), acting=True)

    def observe(self, row) -> None:
        """Take in a row while the operator is in charge: history and guard advance, nothing is decided.

        The row's setpoint (the action channel), when it has one, becomes the
        setpoint in force, so a later :meth:`act` takes over bumplessly.
        """
        self._step(*self._read(row), acting=False)

    def observe_array(self, values, t) -> None:
        """:meth:`observe` on the fast path."""
        self._step(*self._read_array(values, t), acting=False)

    def take_over(self, setpoint_m_min: float) -> None:
        """Make ``setpoint_m_min`` the setpoint in force (clipped to the range; NaN: the safe speed)."""
        self.actuator.reset(setpoint_m_min)

    # ---- reading ------------------------------------------------------------------
    def _read(self, row):
        get = getattr(row, "get", None)
        if not callable(get):
            self._values[:] = np.nan
            self._missing[:] = True
            return self._values, self._missing, math.nan, math.nan
        x, missing = self._values, self._missing
        for i, name in enumerate(self.guard.channels):
            try:
                v = get(name, _ABSENT)
            except Exception:  # a mapping that fails on lookup is a missing channel, not a crash
                v = _ABSENT
            missing[i] = v is _ABSENT
            x[i] = math.nan if v is _ABSENT else as_float(v)
        t = to_seconds(self._lookup(get, self.timestamp))
        lever = as_float(self._lookup(get, self.action_channel)) if self.action_channel else math.nan
        return x, missing, t, lever

    def _read_array(self, values, t):
        try:
            v = np.asarray(values, dtype=np.float64).reshape(-1)
            if len(v) != len(self.channel_names):
                raise ValueError
        except (TypeError, ValueError, OverflowError):
            v = self._coerce(values)
        np.take(v, self._idx, out=self._values)
        self._values[self._absent] = np.nan
        lever = float(v[self._action_idx]) if self._action_idx >= 0 else math.nan
        return self._values, self._absent, to_seconds(t), lever

    # ---- the step ---------------------------------------------------------------------
    def _step(self, x: np.ndarray, missing: np.ndarray, t: float, lever: float, acting: bool):
        if acting:
            self.actuator.start(lever)
        elif math.isfinite(lever):
            self.actuator.reset(lever)  # the operator's lever is the setpoint in force
        check = self.guard.check(x, t, missing)
        if check.verdict is Verdict.SKIP:
            return (self.actuator.hold(), check.reason) if acting else None
        if check.restarted or check.verdict is Verdict.SLOW:
            self._restart()
        if check.verdict is Verdict.SLOW:
            return (self.actuator.slow(), check.reason) if acting else None
        self._update(check)
        if not acting:
            return None
        setpoint, reason = self._decide(check)
        if not math.isfinite(setpoint):  # cannot happen through the actuator; the last line of defence
            return self.actuator.slow(), "slow: non-finite output"
        return setpoint, reason

    def _update(self, check: Check) -> None:
        """Take a usable row (OK or HOLD) into the controller's own history; subclasses implement it."""

    def _decide(self, check: Check) -> tuple[float, str]:
        """The decision on a usable row, after :meth:`_update`; subclasses implement it."""
        raise NotImplementedError

    def _restart(self) -> None:
        """Forget the controller's own history (a new stream, a long gap, an unusable row)."""

    # ---- helpers ----------------------------------------------------------------------
    @staticmethod
    def _lookup(get, key):
        try:
            return get(key, None)
        except Exception:
            return None

    def _coerce(self, values) -> np.ndarray:
        """Element by element, for anything that is not a clean float vector of the right length."""
        out = np.full(len(self.channel_names), np.nan)
        try:
            items = list(values)
        except TypeError:
            return out
        for i, v in enumerate(items[: len(out)]):
            out[i] = as_float(v)
        return out
