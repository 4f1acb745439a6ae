"""The predictive guard: caps any controller's setpoint where the line model foresees a threshold crossed.

A controller decides on what it sees now; the line answers over minutes
(``docs/plant.md``). :class:`PredictiveGuard` wraps any
:class:`~pplc.controller.base.GuardedController` (a learned policy, the PI
loop) and, every second the controller acts:

1. takes the controller's setpoint ``s`` (rate-limited as always);
2. asks the :class:`~pplc.controller.forecast.LineForecast`, for candidate
   setpoints held from now on (``s`` and a grid below it down to the range's
   low end, ``step_m_min`` apart), where each checked safety channel will be
   at each lead;
3. keeps the fastest candidate whose every checked prediction, plus its
   margin, stays on the safe side of the reward's safety threshold (none
   does: the lowest);
4. puts out ``min(s, that candidate)``, moved to from the previous setpoint
   through the same :class:`~pplc.envs.action.ActionMap` (the guard slows down
   no faster than any controller may), and makes it the wrapped controller's
   setpoint in force (``take_over``), so its rate limit goes on from there.

It never raises the setpoint it was given, never returns NaN, and counts the
seconds it acted (``interventions``). Its reason says when it acted:
``"guard: velocity in 120 s"`` (the first channel and lead that ruled out the
controller's setpoint). Until its history holds ``min_rows`` seconds it lets
the controller's setpoint through (``"... (guard warm-up)"`` is not added:
the controller's own reason stands).
"""

from __future__ import annotations

import math

import numpy as np

from pplc.controller.forecast import LineForecast, LineState
from pplc.controller.guard import as_float
from pplc.io import UserInputError, read_json


class PredictiveGuard:
    """``inner``'s setpoints, capped where the line model foresees a crossing (see the module docstring).

    Parameters
    ----------
    inner : the wrapped controller (``act_array`` / ``act`` / ``observe_array`` / ``take_over``).
    forecast : the calibrated line model (``forecast/model.json``).
    thresholds : the reward's safety thresholds, in ``forecast.channels`` order.
    step_m_min : spacing of the candidate setpoints below the controller's.
    min_rows : seconds of history before the guard acts.
    """

    def __init__(
        self, inner, forecast: LineForecast, thresholds, *, step_m_min: float = 0.5, min_rows: int = 60
    ):
        self.inner = inner
        self.forecast = forecast
        self.thresholds = np.asarray(thresholds, dtype=float)
        if self.thresholds.shape != (len(forecast.channels),):
            raise ValueError("one threshold per forecast channel")
        if not step_m_min > 0:
            raise ValueError(f"step_m_min must be positive, got {step_m_min}")
        self.step_m_min = float(step_m_min)
        self.state = LineState(forecast, min_rows=min_rows)
        self._high = np.array([s == "high" for s in forecast.sides])[:, None, None]
        self._checked = forecast.checked[:, :, None]
        self._margin = forecast.margin[:, :, None]
        self.interventions = 0  # stretches of seconds the guard acted
        self.seconds_acted = 0
        self._acted = False
        self.proposed = math.nan
        self._set_indices(None)

    @classmethod
    def from_files(cls, inner, forecast_path, reward_path, **kwargs) -> PredictiveGuard:
        """Wrap ``inner`` with ``forecast/model.json`` and the thresholds of ``reward/spec.json``."""
        from pplc.reward.spec import RewardSpec

        try:
            forecast = LineForecast.from_dict(read_json(forecast_path))
        except (ValueError, KeyError, TypeError) as exc:
            raise UserInputError(f"not a line forecast: {exc}", file=forecast_path) from None
        spec = RewardSpec.load(reward_path)
        if tuple(spec.channels) != tuple(forecast.channels):
            raise UserInputError(
                "the forecast's channels are not the reward's safety channels", file=forecast_path
            )
        return cls(inner, forecast, spec.threshold, **kwargs)

    # ---- the controller interface, delegated ------------------------------------------
    @property
    def channels(self) -> list[str]:
        return list(dict.fromkeys([*self.inner.channels, *self._own_channels()]))

    @property
    def timestamp(self) -> str:
        return self.inner.timestamp

    @property
    def action_channel(self):
        return self.inner.action_channel

    @property
    def limits(self) -> tuple[float, float]:
        return self.inner.limits

    def _own_channels(self) -> list[str]:
        f = self.forecast
        return [f.target, *f.channels]

    def set_channel_names(self, channel_names=None) -> None:
        self.inner.set_channel_names(channel_names)
        self._set_indices(self.inner.channel_names)

    def _set_indices(self, names) -> None:
        position = {n: i for i, n in enumerate(names or [])}
        self._idx = np.array([position.get(c, -1) for c in self._own_channels()], dtype=np.int64)

    def reset(self, setpoint_m_min: float | None = None) -> None:
        self.inner.reset(setpoint_m_min)
        self.state.reset()
        self._acted = False

    def take_over(self, setpoint_m_min: float) -> None:
        self.inner.take_over(setpoint_m_min)

    def prime(self, rows) -> None:
        """Take in rows from before the wrapped controller's history (raw rows in ``channel_names`` order).

        Only the guard's own history advances; their setpoint is the row's
        action channel (the operator's lever).
        """
        if hasattr(self.inner, "prime"):  # a learned controller's line memory
            self.inner.prime(rows)
        lever = self.inner._action_idx
        for row in rows:
            v = np.asarray(row, dtype=np.float64).reshape(-1)
            self._push_array(v, float(v[lever]) if 0 <= lever < len(v) else math.nan)

    def observe_array(self, values, t) -> None:
        self.inner.observe_array(values, t)
        self._push_array(values)

    def observe(self, row) -> None:
        self.inner.observe(row)
        self._push_row(row)

    # A row shows the dredger after a second under the setpoint put out for the row before: that
    # setpoint (the previous output, which the guard made the controller's own) goes into the history.
    def act_array(self, values, t) -> tuple[float, str]:
        previous = self.inner.actuator.previous
        setpoint, reason = self.inner.act_array(values, t)
        self._push_array(values, previous)
        return self._cap(setpoint, reason, previous)

    def act(self, row) -> tuple[float, str]:
        previous = self.inner.actuator.previous
        setpoint, reason = self.inner.act(row)
        self._push_row(row, previous)
        return self._cap(setpoint, reason, previous)

    # ---- the guard --------------------------------------------------------------------
    def _push_array(self, values, setpoint: float | None = None) -> None:
        try:
            v = np.asarray(values, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            v = np.array([as_float(x) for x in values]) if hasattr(values, "__iter__") else np.array([])
        got = np.array([v[i] if 0 <= i < len(v) else math.nan for i in self._idx])
        self._push(got, setpoint)

    def _push_row(self, row, setpoint: float | None = None) -> None:
        get = getattr(row, "get", None)
        values = []
        for name in self._own_channels():
            try:
                values.append(as_float(get(name, None)) if callable(get) else math.nan)
            except Exception:  # a mapping that fails on lookup is a missing reading, as in the controllers
                values.append(math.nan)
        self._push(np.array(values), setpoint)

    def _push(self, got: np.ndarray, setpoint: float | None) -> None:
        # the setpoint in force; None: the controller's actuator's (the operator's lever, or the take-over)
        sp = setpoint if setpoint is not None else self.inner.actuator.previous
        self.state.push(got[0], math.nan if sp is None else float(sp), got[1:])

    def _cap(self, setpoint: float, reason: str, previous) -> tuple[float, str]:
        self.proposed = setpoint  # what the wrapped controller asked for this second
        low, _ = self.limits
        if not self.state.ready or setpoint <= low:
            self._acted = False
            return setpoint, reason
        candidates = np.arange(setpoint, low - 1e-9, -self.step_m_min)
        if candidates[-1] > low:
            candidates = np.append(candidates, low)
        pred = self.forecast.predict(self.state.now(), candidates)  # (channels, leads, candidates)
        beyond = np.where(self._high, pred + self._margin > self.thresholds[:, None, None],
                          pred - self._margin < self.thresholds[:, None, None])  # fmt: skip
        beyond &= self._checked
        beyond |= ~np.isfinite(pred) & self._checked
        bad = beyond.any(axis=(0, 1))
        if not bad[0]:
            self._acted = False
            return setpoint, reason
        ok = np.flatnonzero(~bad)
        cap = float(candidates[ok[0]]) if len(ok) else float(candidates[-1])
        amap = self.inner.actuator.action_map
        start = setpoint if previous is None else previous
        out = min(setpoint, float(amap.to_setpoint(amap.to_action(cap), start)))
        if not math.isfinite(out):  # cannot happen through the ActionMap; never hand on a NaN
            return setpoint, reason
        self.inner.take_over(out)
        self.seconds_acted += 1
        self.interventions += not self._acted
        self._acted = True
        k, j = np.argwhere(beyond[:, :, 0])[0]
        return out, f"guard: {self.forecast.concerns[k]} in {self.forecast.leads_s[j]} s"
