"""The classic automatic swing controller: a PI loop on the concentration with overriding limits.

The strong non-learning baseline, built the way commercial automatic
cutter/swing controllers work: the swing speed is what a concentration
controller asks for, unless one of the limiters (vacuum, cutter and pump
motor currents, density, flow velocity) asks for less (a *min selector*).

**The loop.** The controlled variable is the reward's target channel (the
concentration, e.g. ``slurry_cv_pct``); its goal is the reward's goal
expressed on that channel: the median concentration of the training rows the
reward's goal was taken from (safe rows at or above the goal quantile, or near
the concentration the line can hold, ``reward/spec.json`` → ``goal_method``).
A velocity-form PI::

    e_k = goal - y_f,k       (y_f: the concentration through a first-order filter of filter_s)
    u_PI = u_{k-1} + Kc (e_k - e_{k-1}) + Kc dt / tau_I e_k

integrates from ``u_{k-1}``, the setpoint *actually applied* (after the
overrides, the range and the rate limit), which is its anti-windup: the
integral is the output, so it can never wind up beyond what was applied, and
a take-over (first row, after an override or a guard's hold) is bumpless.

**Tuning** (Skogestad's SIMC rules, once, on the training split): a FOPDT
model setpoint → concentration, ``K``, ``tau``, ``theta``, identified from the
logs (:func:`pplc.controller.fopdt.identify_fopdt`); the measurement filter
adds half its time constant to the dead time (Skogestad's half rule), then
``tau_c = theta`` (SIMC's tight setting, unless given), ``Kc = tau / (K (tau_c +
theta))``, ``tau_I = min(tau, 4 (tau_c + theta))``.

**Overrides.** Concern ``i`` with safety threshold ``h_i`` (the reward spec's,
clamped to the channel table's alarms) starts to act ``margin_i =
approach_margin x`` its training range before it: from ``start_i = h_i -
margin_i`` (upper limits) or ``h_i + margin_i`` (the flow velocity's lower
one). Each is an integrating limiter of the same velocity form::

    u_i = u_{k-1} - override_gain x (high - low) x (h - start_i) / margin_i   (sign flipped: lower limit)

so it slows the swing by ``override_gain`` of the setpoint range per second
when the channel is at its threshold, and holds the channel at ``start_i``
in steady state. ``u = min(u_PI, u_1, ..., u_5)``, then the training's
:class:`~pplc.envs.action.ActionMap` (range and rate limit). ``reason`` is
``"ok"`` when the PI acted, ``"override: <channel>"`` when a limiter did.

It reads raw rows through the same :class:`~pplc.controller.guard.RowGuard`
as the learned :class:`~pplc.controller.policy.Controller` (same holds,
slow-downs and reasons; no warm-up: it needs no history). ``fit`` → ``save``
(JSON, self-contained: model, tuning, goal, limits, action map, the guard's
statistics) → ``load``, so a workflow stage fits it once and the evaluation
loads it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from pplc.controller.base import GuardedController
from pplc.controller.fopdt import FOPDT, identify_fopdt
from pplc.controller.guard import Check, CleaningParams, RowGuard, Verdict
from pplc.envs.action import ActionMap
from pplc.io import UserInputError, read_json, write_json

FORMAT = "pplc.pi_controller"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class Limit:
    """An overriding limit: ``channel``'s safety ``threshold`` on ``side``, acting ``margin`` before it."""

    channel: str
    concern: str
    side: str  # "high": alarm above, "low": alarm below
    threshold: float
    margin: float

    @property
    def start(self) -> float:
        return self.threshold - self.margin if self.side == "high" else self.threshold + self.margin


@dataclass(frozen=True)
class Tuning:
    """SIMC PI settings: ``gain`` (m/min per unit of concentration), ``integral_s``, and their basis."""

    gain: float
    integral_s: float
    tau_c_s: float
    filter_s: float
    theta_eff_s: float
    rule: str = "SIMC (Skogestad 2003): Kc = tau / (K (tau_c + theta)), tau_I = min(tau, 4 (tau_c + theta))"


def simc(model: FOPDT, tau_c_s: float | None = None, filter_s: float | None = None) -> Tuning:
    """SIMC PI tuning of ``model``; the filter (default ``theta / 2``) adds half itself to the dead time."""
    tf = model.theta_s / 2 if filter_s is None else float(filter_s)
    theta = model.theta_s + tf / 2
    tau_c = max(theta, 1.0) if tau_c_s is None else float(tau_c_s)
    if not tau_c > 0:
        raise ValueError(f"tau_c must be positive, got {tau_c}")
    kc = model.tau_s / (model.gain * (tau_c + theta))
    return Tuning(
        float(kc), float(min(model.tau_s, 4 * (tau_c + theta))), float(tau_c), float(tf), float(theta)
    )


def concentration_goal(train, spec, target: str) -> float:
    """The reward's goal on the target channel: the median of the rows the spec's goal was taken from."""
    y = train[target].to_numpy(dtype=float)
    rows = goal_rows(train, spec, y)
    if not rows.any():  # rows other than the reward's, none in its holdable band: the goal it recorded
        return float(spec.meta["goal_method"]["goal_cv_pct"])
    return float(np.median(y[rows]))


def goal_rows(train, spec, y) -> np.ndarray:
    """The training rows the spec's goal was taken from, found again from its ``goal_method``.

    The source's: the safe rows at or above the target's cut. The holdable
    goal's (:mod:`pplc.reward.goal`): the safe rows whose trailing mean of the
    target over the line's memory lies in the recorded band.
    """
    h = train[list(spec.channels)].to_numpy(dtype=float)
    method = spec.meta.get("goal_method", {})
    safe = ~spec.violations(h).any(axis=1)
    if method.get("method") == "holdable" and method.get("rows_from") == "holdable":
        from pplc.reward.goal import band_rows
        from pplc.runs import trailing_mean

        run = train["run"].to_numpy() if "run" in train.columns else np.zeros(len(y), dtype=np.int64)
        return band_rows(trailing_mean(y, run, method["window_s"]), safe, method)
    cut = method.get("target_cut")
    if cut is None:
        q = float(method.get("quantile", 0.9))
        cut = float(np.quantile(y[safe], q)) if safe.any() else float(np.quantile(y, q))
    basis = str(method.get("basis", ""))
    rows = (y >= cut) if basis.startswith("too few") else (safe & (y >= cut))
    if not rows.any():
        rows = y >= cut
    return rows


class PIController(GuardedController):
    """PI on the concentration with overriding limits (see the module docstring).

    Parameters
    ----------
    model : the identified FOPDT model (setpoint → concentration).
    target, goal : the concentration channel and its goal.
    limits : the overriding limits.
    action_map : the training's setpoint range and rate limit.
    guard : a :class:`RowGuard` of ``[target, *limit channels]`` (this order, no repeats).
    tau_c_s, filter_s : SIMC's closed-loop time constant and the measurement filter (see :func:`simc`).
    override_gain : a limiter's slow-down per second at its threshold, as a share of the setpoint range.
    meta : what the fit recorded (identification details); carried through save/load.
    **kwargs : :class:`GuardedController`'s (``channel_names``, ``timestamp``, ...).
    """

    def __init__(
        self,
        model: FOPDT,
        target: str,
        goal: float,
        limits,
        action_map: ActionMap,
        guard: RowGuard,
        *,
        tau_c_s: float | None = None,
        filter_s: float | None = None,
        override_gain: float = 0.05,
        meta: dict | None = None,
        **kwargs,
    ):
        self.overrides = [lim if isinstance(lim, Limit) else Limit(**lim) for lim in limits]
        expected = list(dict.fromkeys([target, *(lim.channel for lim in self.overrides)]))
        if list(guard.channels) != expected:
            raise ValueError(f"the guard must check {expected}, in this order")
        if not (math.isfinite(goal) and override_gain > 0):
            raise ValueError("need a finite goal and a positive override gain")
        if any(not lim.margin > 0 for lim in self.overrides):
            raise ValueError("every limit needs a positive approach margin")
        super().__init__(guard, action_map, **kwargs)
        self.model, self.target, self.goal = model, str(target), float(goal)
        self.tuning = simc(model, tau_c_s, filter_s)
        self.override_gain = float(override_gain)
        self.meta = dict(meta or {})
        pos = {c: i for i, c in enumerate(expected)}
        self._lim_idx = np.array([pos[lim.channel] for lim in self.overrides], dtype=np.int64)
        self._lim_sign = np.array([1.0 if lim.side == "high" else -1.0 for lim in self.overrides])
        self._lim_start = np.array([lim.start for lim in self.overrides])
        self._lim_margin = np.array([lim.margin for lim in self.overrides])
        self._slope = self.override_gain * (action_map.high - action_map.low) / self._lim_margin
        self._alpha = 1.0 / (1.0 + self.tuning.filter_s / action_map.dt_s)  # first-order filter, one sample
        self._restart()

    # ---- fitting -------------------------------------------------------------------
    @classmethod
    def fit(
        cls,
        frame,
        spec,
        table,
        cleaning: CleaningParams | None = None,
        *,
        approach_margin: float = 0.05,
        override_gain: float = 0.05,
        tau_c_s: float | None = None,
        filter_s: float | None = None,
        max_delay_s: int = 60,
        action_map: ActionMap | None = None,
        rate_limit_percentile: float = 99.0,
        plausible_margin: float = 0.25,
        **kwargs,
    ) -> PIController:
        """Identify, tune and set the limits on the TRAINING rows of ``frame`` (clean logs, with ``split``).

        ``spec`` is the :class:`~pplc.reward.spec.RewardSpec`, ``table`` the
        clean :class:`~pplc.channels.ChannelTable` (target and action roles).
        ``action_map`` defaults to the agents' one: the training range of the
        setpoint and the ``rate_limit_percentile`` of the operator's changes
        while dredging (:func:`pplc.envs.action.dredging_rate_limit`).
        """
        from pplc.envs.action import dredging_rate_limit

        if not 0 < approach_margin < 1:
            raise ValueError(
                f"approach_margin is a share of the training range in (0, 1), got {approach_margin}"
            )
        cleaning = CleaningParams() if cleaning is None else cleaning
        target, action = table.target, table.action
        train = frame[frame["split"] == "train"] if "split" in frame.columns else frame
        if len(train) == 0:
            raise ValueError("no training rows to fit the PI controller on")
        run = train["run"].to_numpy() if "run" in train.columns else None
        model, info = identify_fopdt(
            train[action].to_numpy(dtype=float),
            train[target].to_numpy(dtype=float),
            run,
            max_delay_s=max_delay_s,
        )
        goal = concentration_goal(train, spec, target)
        span = np.asarray(spec.maximum) - np.asarray(spec.minimum)
        limits = [
            Limit(ch, c, side, float(thr), float(approach_margin * (s if s > 0 else 1.0)))
            for ch, c, side, thr, s in zip(spec.channels, spec.concerns, spec.sides, spec.threshold, span)
        ]
        if action_map is None:
            u = train[action].to_numpy(dtype=float)
            rate = (
                dredging_rate_limit(frame, action, rate_limit_percentile)
                if "run" in frame.columns
                else math.nan
            )
            low, high = float(np.nanmin(u)), float(np.nanmax(u))
            action_map = ActionMap(low, high, rate if math.isfinite(rate) and rate > 0 else high - low)
        channels = list(dict.fromkeys([target, *spec.channels]))
        guard = RowGuard.fit(frame, channels, cleaning, plausible_margin=plausible_margin)
        meta = {
            "identification": info,
            "goal": "median target of the training rows the reward's goal was taken from",
            "approach_margin": float(approach_margin),
            "train_rows": int(len(train)),
        }
        kwargs.setdefault("action_channel", action)
        return cls(
            model,
            target,
            goal,
            limits,
            action_map,
            guard,
            tau_c_s=tau_c_s,
            filter_s=filter_s,
            override_gain=override_gain,
            meta=meta,
            **kwargs,
        )

    @classmethod
    def fit_results(cls, results, **kwargs) -> PIController:
        """:meth:`fit` on the clean logs, channel table, report and ``reward/spec.json`` under ``results``."""
        import pandas as pd

        from pplc.channels import read_channel_table
        from pplc.controller.files import results_file
        from pplc.reward.spec import RewardSpec

        report = results_file(results, "report")
        cleaning = CleaningParams.from_report(report)
        kwargs.setdefault("timestamp", read_json(report).get("roles", {}).get("timestamp", "timestamp"))
        frame = pd.read_parquet(results_file(results, "logs"))
        spec = RewardSpec.load(results_file(results, "reward"))
        table = read_channel_table(results_file(results, "channels"))
        return cls.fit(frame, spec, table, cleaning, **kwargs)

    # ---- files -----------------------------------------------------------------------
    def to_dict(self) -> dict:
        am = self.actuator.action_map
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "method": "PI on the concentration, SIMC-tuned on a FOPDT model identified from the training "
            "split; "
            "min-selected integrating override limiters; velocity form (anti-windup)",
            "target": {"channel": self.target, "goal": self.goal},
            "model": {"K": self.model.gain, "tau_s": self.model.tau_s, "theta_s": self.model.theta_s,
                      "offset": self.model.offset},
            "tuning": {**asdict(self.tuning), "Kc": self.tuning.gain, "tau_i_s": self.tuning.integral_s},
            "override_gain": self.override_gain,
            "limits": [{**asdict(lim), "start": lim.start} for lim in self.overrides],
            "action": {"channel": self.action_channel, "low_m_min": am.low, "high_m_min": am.high,
                       "rate_limit_m_min_per_s": am.rate_limit},
            "timestamp": self.timestamp,
            "safe_speed_m_min": self.actuator.safe_speed_m_min,
            "guard": self.guard.to_dict(),
            "meta": self.meta,
        }  # fmt: skip

    def save(self, path) -> Path:
        write_json(path, self.to_dict())
        return Path(path)

    @classmethod
    def from_dict(cls, d: dict, **kwargs) -> PIController:
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise ValueError(
                f"not a PI controller file (format {d.get('format') if isinstance(d, dict) else None!r})"
            )
        if int(d.get("version", 0)) > FORMAT_VERSION:
            raise ValueError(
                f"PI controller file version {d['version']} is newer than this code ({FORMAT_VERSION})"
            )
        m, t, a = d["model"], d["tuning"], d["action"]
        kwargs.setdefault("timestamp", d.get("timestamp", "timestamp"))
        kwargs.setdefault("action_channel", a.get("channel"))
        kwargs.setdefault("safe_speed_m_min", d.get("safe_speed_m_min"))
        return cls(
            FOPDT(m["K"], m["tau_s"], m["theta_s"], m.get("offset", 0.0)),
            d["target"]["channel"],
            d["target"]["goal"],
            [{k: v for k, v in lim.items() if k != "start"} for lim in d["limits"]],
            ActionMap(a["low_m_min"], a["high_m_min"], a["rate_limit_m_min_per_s"]),
            RowGuard.from_dict(d["guard"]),
            tau_c_s=t["tau_c_s"],
            filter_s=t["filter_s"],
            override_gain=d["override_gain"],
            meta=d.get("meta"),
            **kwargs,
        )

    @classmethod
    def load(cls, path, **kwargs) -> PIController:
        """A saved controller; ``kwargs`` as :class:`GuardedController`'s (e.g. ``channel_names``)."""
        path = Path(path)
        if not path.is_file():
            raise UserInputError("PI controller file not found", file=path)
        try:
            return cls.from_dict(read_json(path), **kwargs)
        except (ValueError, KeyError, TypeError) as exc:
            raise UserInputError(f"not a readable PI controller file ({exc})", file=path) from None

    # ---- the decision ----------------------------------------------------------------
    def _restart(self) -> None:
        self._y = math.nan  # the filtered concentration
        self._e = math.nan  # its error now
        self._e_prev = math.nan  # and a second before

    def _update(self, check: Check) -> None:
        if check.verdict is Verdict.HOLD:
            return  # a bridged dropout: the loop neither filters nor integrates held values
        y = float(check.values[0])
        self._y = y if self._y != self._y else self._y + self._alpha * (y - self._y)
        self._e_prev, self._e = self._e, self.goal - self._y

    def _decide(self, check: Check) -> tuple[float, str]:
        if check.verdict is Verdict.HOLD:
            return self.actuator.hold(), check.reason
        x, prev, e = check.values, self.actuator.previous, self._e
        kc, dt = self.tuning.gain, self.actuator.action_map.dt_s
        u = prev + kc * dt / self.tuning.integral_s * e
        if self._e_prev == self._e_prev:  # no proportional kick on the first row
            u += kc * (e - self._e_prev)
        limiter = prev - self._slope * self._lim_sign * (x[self._lim_idx] - self._lim_start)
        j = int(np.argmin(limiter))
        reason = "ok"
        if limiter[j] < u:
            u, reason = float(limiter[j]), f"override: {self.overrides[j].channel}"
        return self.actuator.toward(u), reason
