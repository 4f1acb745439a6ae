"""The human operator at the swing lever (docs/plant.md "The operator at the controls").

A rule-following person, not an optimiser. The personality (aggressiveness,
attention) is drawn from the seed around the configured means. The operator
sees only the displays, i.e. the raw channel vector (the same vector the
environment returns as observation, NaN where a sensor dropped out), and
moves the swing-speed setpoint:

- looks every 2-6 s (longer when less attentive), reacts 3-10 s later
  (longer with fatigue over the shift), nudges the setpoint in steps;
- judges trends: extrapolates each display a few seconds ahead;
- slows 20-50 % (careful → more) when density, vacuum or a motor current
  approach their alarm or the velocity drops towards its alarm (within a
  warning margin, wider for careful operators); trims 5 % when Cv is above
  the target band; speeds up 5-10 % when Cv is below the band and all is
  calm (every safety display beyond ``calm_factor`` warning margins, no
  slow-down in the last ``calm_after_slow_s``). The loop delay (mixing,
  transport to the densitometer, looking and reacting) makes it oscillate
  with a period of 1-2 min;
- has attention lapses of 20-60 s now and then (more when tired), and now and
  then knowingly rides out a warning for 10-30 s (more when aggressive);
- stops of its own choice: a stepping stop at an arc end by chance (1-3 min,
  pumps on water; not at a carriage reset, which is the procedure's); after a
  blockage, stops and flushes until the flow is back;
- the stops of the dredging procedure (carriage reset, anchor move) are the
  plant's (:mod:`pplc.plant.procedure`): while the displays show
  ``carriage_reset_flag`` or ``anchor_move_flag`` the operator holds the lever
  at 0, and when the flag clears resumes at about the former speed, as after a
  stepping stop. ``events`` records these stops too, under the procedure's
  kind names (``"carriage_reset"``, ``"anchor_move"``), as seen on the displays.

Comparing with a learned controller from identical states and disturbances.
The plant's disturbances (soil, tide, weather, engine setpoint, debris,
sensor faults) are tapes indexed by time and drawn from the plant seed
only, never from the actions. So:

1. ``CSDPlantEnv.reset(options={"log_seed": s, "start_s": t0})`` replays this
   operator (``Operator(params, s)``, exactly as ``simulate_logs(hours, s)``
   did) for ``t0`` seconds on the plant of seed ``s``: the plant is then in
   the state of the log at row ``t0``.
2. From there, either keep stepping the env with ``env.unwrapped.operator``
   (its state continues; with ``sensor_faults=True`` this reproduces the log
   rows ``t0, t0+1, ...`` exactly), or with a learned controller. Both see the
   same disturbances second for second.
3. Or snapshot the plant (``env.unwrapped.plant.snapshot()``) and the
   operator (``copy.deepcopy(operator)``), run one controller, restore, run
   the other.

``act(obs, t)`` takes the raw channel vector and ``t``, the seconds since the
start of the shift (the log row index; for an env episode started without
replay, the step count), and returns the setpoint as ``np.ndarray`` of shape
(1,), float32, in m/min, ready for ``env.step``.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from pplc.plant.disturbances import rng_for
from pplc.plant.instruments import CHANNEL_INDEX, SAFETY_CHANNELS, TARGET_CHANNEL, alarm_limits
from pplc.plant.params import KEY_OPERATOR, PlantParams
from pplc.plant.procedure import ANCHOR_MOVE, CARRIAGE_RESET

HOUR_S = 3600.0

#: Modes: dredging, the operator's own stops, and waiting out a stop of the procedure.
DREDGE, STEP_STOP, FLUSH = "dredge", "step_stop", "flush"
PROCEDURE_STOPS = (CARRIAGE_RESET, ANCHOR_MOVE)
#: Stops whose end the operator resumes from at about the former speed.
RESUME_FORMER = (STEP_STOP, *PROCEDURE_STOPS)


class Operator:
    """Seeded model of the human operator (see the module docstring).

    Parameters
    ----------
    params : :class:`PlantParams` (the ``operator`` section, the alarm limits, V_c).
    seed : draws the personality and the operator's timing.

    Attributes
    ----------
    aggressiveness, attention : the drawn personality (0-1).
    events : list of ``(kind, t_start, t_end)`` of its stepping stops, flushes, lapses and
        warnings ridden out, and of the procedure stops it saw (``"carriage_reset"``,
        ``"anchor_move"``; from the first display showing the flag to the first clear one).
    """

    def __init__(self, params: PlantParams | None = None, seed: int = 0):
        self.params = params or PlantParams()
        op = self.params.operator
        rng = rng_for(seed, KEY_OPERATOR, 0)
        self.aggressiveness = float(
            np.clip(op.aggressiveness + op.personality_spread * rng.normal(), 0.0, 1.0)
        )
        self.attention = float(np.clip(op.attention + op.personality_spread * rng.normal(), 0.0, 1.0))
        self._rng = rng_for(seed, KEY_OPERATOR, 1)
        a = self.aggressiveness
        margin = (
            op.warn_scale_careful + (op.warn_scale_aggressive - op.warn_scale_careful) * a
        )  # careful: earlier
        lim = alarm_limits(self.params)
        warn = {
            "density": op.warn_density_t_m3,
            "cutter_current": op.warn_cutter_current_a,
            "pump_current": op.warn_pump_current_a,
            "vacuum": op.warn_vacuum_kpa,
            "velocity": op.warn_velocity_m_s,
        }
        #: per concern: (side, warning level, calm level); "high" concerns alarm above their limit
        self.levels: dict[str, tuple[str, float, float]] = {}
        for concern, (lo, hi) in lim.items():
            m = warn[concern] * margin
            if hi == hi:
                self.levels[concern] = ("high", hi - m, hi - op.calm_factor * m)
            else:
                self.levels[concern] = ("low", lo + m, lo + op.calm_factor * m)
        self.slow_frac = (op.slow_max_pct - (op.slow_max_pct - op.slow_min_pct) * a) / 100.0
        self.speedup_frac = (op.speedup_min_pct + (op.speedup_max_pct - op.speedup_min_pct) * a) / 100.0
        self.max_speed = op.max_speed_m_min * (
            op.max_speed_scale_careful + (op.max_speed_scale_aggressive - op.max_speed_scale_careful) * a
        )
        self.push_probability = min(op.push_probability * a / 0.5, 1.0)  # configured at aggressiveness 0.5
        self._push_until = -1.0
        att = self.attention
        self.look_scale = (
            op.look_scale_distracted + (op.look_scale_attentive - op.look_scale_distracted) * att
        )
        lapse_scale = op.lapse_scale_distracted + (op.lapse_scale_attentive - op.lapse_scale_distracted) * att
        self.lapse_rate_s = op.lapses_per_hour * lapse_scale / HOUR_S
        self.v_c = self.params.critical_velocity_m_s
        self._smooth_gain = 1.0 - math.exp(-1.0 / max(op.display_smoothing_s, 1e-6))
        self._idx = {c: CHANNEL_INDEX[ch] for c, ch in SAFETY_CHANNELS.items()}
        self._i_cv = CHANNEL_INDEX[TARGET_CHANNEL]
        self._i_moving = CHANNEL_INDEX["spud_carriage_moving_flag"]
        self._i_flags = {
            CARRIAGE_RESET: CHANNEL_INDEX["carriage_reset_flag"],
            ANCHOR_MOVE: CHANNEL_INDEX["anchor_move_flag"],
        }
        self._open = -1  # index in events of the stop in progress
        self._i_carriage = CHANNEL_INDEX["spud_carriage_position_m"]
        self._i_speed = CHANNEL_INDEX["swing_speed_m_min"]
        self.setpoint = None  # taken from the display at the first look
        self.mode = DREDGE
        self.mode_until = 0.0
        self._before_stop = 0.0
        self.events: list[tuple[str, float, float]] = []
        self._display: dict[str, float] = {}
        self._history: dict[str, deque] = {}
        self._trend_n = max(int(round(op.trend_window_s)), 1) + 1
        self._next_look = 0.0
        self._lapse_until = -1.0
        self._pending: list[tuple[float, float]] = []  # (apply at, setpoint), in order
        self._smooth: dict[str, float] = {}
        self._last_slow = -1e9
        self._prev_moving = 0.0
        self._prev_carriage = None
        self._low_flow_s = 0
        self._flow_ok_s = 0
        self._flush_s = 0.0

    # --------------------------------------------------------------- helpers
    def _read(self, obs, name, i, smooth=True):
        """The display as the operator perceives it: the last shown value, smoothed like a trend line."""
        v = float(obs[i])
        if v == v:  # not NaN: the display shows a value
            self._display[name] = v
        v = self._display.get(name, math.nan)
        if v != v or not smooth:
            return v
        s = self._smooth.get(name, v)
        s += (v - s) * self._smooth_gain
        self._smooth[name] = s
        return s

    def _fatigue(self, t):
        return 1.0 + self.params.operator.fatigue_per_hour * t / HOUR_S

    def _begin(self, mode, t, duration):
        if self.mode == DREDGE:
            self._before_stop = self.setpoint
        else:  # one stop runs into another (a flag shows up during a stepping stop, a blockage)
            self._close(t)
        self.mode = mode
        self.mode_until = t + duration
        self._pending = []
        self._open = len(self.events)
        self.events.append((mode, float(t), float(t + duration)))

    def _close(self, t):
        """The stop in progress ends at ``t`` (if it was open-ended or runs on)."""
        if self._open >= 0:
            kind, t0, t1 = self.events[self._open]
            self.events[self._open] = (kind, t0, min(t1, float(t)))
            self._open = -1

    def _resume(self, t):
        op = self.params.operator
        self._close(t)
        if self.mode in RESUME_FORMER and self._before_stop > 0.0:  # back to about the former speed
            self.setpoint = self._before_stop * self._rng.uniform(1.0 - op.resume_spread, 1.0)
        else:
            self.setpoint = op.resume_speed_m_min * self._rng.uniform(
                1.0 - op.resume_spread, 1.0 + op.resume_spread
            )
        self.mode = DREDGE
        self._next_look = t + self._rng.uniform(op.look_min_s, op.look_max_s)

    # ------------------------------------------------------------------- act
    def act(self, obs, t: float) -> np.ndarray:
        """Setpoint (m/min, shape (1,), float32) for the next second, given the displays ``obs`` at ``t``."""
        # the displays as the environment shows them (float32), so logs and env replays agree exactly
        sp = self._decide(np.asarray(obs, dtype=np.float32).astype(np.float64), float(t))
        return np.array([sp], dtype=np.float32)

    __call__ = act

    def _decide(self, obs, t):
        op = self.params.operator
        vals = {c: self._read(obs, c, i) for c, i in self._idx.items()}
        cv = self._read(obs, "cv", self._i_cv)
        for k, v in (*vals.items(), ("cv", cv)):
            self._history.setdefault(k, deque(maxlen=self._trend_n)).append(v)
        moving = self._read(obs, "moving", self._i_moving, smooth=False)
        carriage = self._read(obs, "carriage", self._i_carriage, smooth=False)
        forced = ""  # a stop of the procedure on the displays?
        for kind, i in self._i_flags.items():
            if self._read(obs, kind, i, smooth=False) > 0.5:
                forced = kind
        if self.setpoint is None:
            shown = self._read(obs, "speed", self._i_speed, smooth=False)
            self.setpoint = shown if shown == shown else op.resume_speed_m_min
        arrived = moving > 0.5 and self._prev_moving <= 0.5
        carriage_reset = (
            arrived
            and self._prev_carriage is not None
            and carriage == carriage
            and carriage < self._prev_carriage
        )
        self._prev_moving = moving if moving == moving else self._prev_moving
        if carriage == carriage:
            self._prev_carriage = carriage

        # blockage: flow collapsed on the display -> stop and flush
        vel = vals["velocity"]
        if vel == vel and vel < op.blockage_velocity_ratio * self.v_c:
            self._low_flow_s += 1
        else:
            self._low_flow_s = 0
        if self.mode != FLUSH and self._low_flow_s >= op.blockage_detect_s:
            self._begin(FLUSH, t, math.inf)
            self._flow_ok_s = 0
            self._flush_s = self._rng.uniform(op.flush_min_s, op.flush_max_s)
        if self.mode == FLUSH:
            flowing = vel == vel and vel > op.flush_velocity_ratio * self.v_c
            self._flow_ok_s = self._flow_ok_s + 1 if flowing else 0
            if self._flow_ok_s >= self._flush_s:
                self._resume(t)
            else:
                return 0.0

        # the procedure holds the swing: lever at 0 until the flag clears
        if forced:
            if self.mode != forced:
                self._begin(forced, t, math.inf)
            return 0.0
        if self.mode in PROCEDURE_STOPS:
            self._resume(t)

        if self.mode == STEP_STOP:
            if t < self.mode_until:
                return 0.0
            self._resume(t)

        # arc end reached (not a carriage reset, the procedure's): a stepping stop by chance
        if arrived and not carriage_reset and self._rng.random() < op.step_stop_probability:
            self._begin(STEP_STOP, t, self._rng.uniform(op.step_stop_min_s, op.step_stop_max_s))
            return 0.0

        # decided nudges take effect after the reaction time
        while self._pending and t >= self._pending[0][0]:
            self.setpoint = self._pending.pop(0)[1]

        if t >= self._next_look and t >= self._lapse_until:
            self._look(vals, cv, t)
        return self.setpoint

    def _look(self, vals, cv, t):
        op = self.params.operator
        rng = self._rng
        interval = rng.uniform(op.look_min_s, op.look_max_s) * self.look_scale
        self._next_look = t + interval
        # an attention lapse: the operator looks away for a while
        if rng.random() < self.lapse_rate_s * interval * self._fatigue(t):
            lapse = rng.uniform(op.lapse_min_s, op.lapse_max_s)
            self._lapse_until = t + lapse
            self._next_look = self._lapse_until
            self.events.append(("lapse", float(t), float(t + lapse)))
            return
        now = dict(vals, cv=cv)
        proj = {}
        for k, v in now.items():  # trend over the last trend_window_s of the smoothed display
            hist = self._history.get(k)
            slope = 0.0
            if hist and len(hist) > 1 and hist[0] == hist[0] and v == v:
                slope = (v - hist[0]) / (len(hist) - 1)
            proj[k] = v + slope * op.trend_horizon_s

        def beyond(k, level):
            side = self.levels[k][0]
            return any(v == v and (v > level if side == "high" else v < level) for v in (now[k], proj[k]))

        warn = any(beyond(k, lv[1]) for k, lv in self.levels.items())
        calm = (
            not any(beyond(k, lv[2]) for k, lv in self.levels.items())
            and t - self._last_slow > op.calm_after_slow_s
        )
        reaction = rng.uniform(op.reaction_min_s, op.reaction_max_s) * self._fatigue(t)
        base = self._pending[-1][1] if self._pending else self.setpoint
        new = None
        if warn and t < self._push_until:
            pass  # riding out a warning, knowingly
        elif warn and rng.random() < self.push_probability:
            self._push_until = t + rng.uniform(op.push_min_s, op.push_max_s)
            self.events.append(("push", float(t), float(self._push_until)))
        elif warn:  # something approaches its alarm: slow down 20-50 % (once per reaction)
            if t - self._last_slow > reaction + op.look_max_s:
                new = base * (1.0 - self.slow_frac)
                self._last_slow = t
        elif proj["cv"] == proj["cv"]:
            if (
                proj["cv"] > op.target_cv_pct + op.cv_band_pct and len(self._pending) < op.max_pending_nudges
            ):  # trim
                new = base * (1.0 - op.trim_pct / 100.0)
            elif (
                proj["cv"] < op.target_cv_pct - op.cv_band_pct
                and calm
                and len(self._pending) < op.max_pending_nudges
            ):
                new = base * (1.0 + self.speedup_frac)  # low and calm: nudge up
        if new is not None:
            new = min(max(new, op.min_speed_m_min), self.max_speed)
            when = max(t + reaction, self._pending[-1][0] if self._pending else t)
            self._pending.append((when, round(new, 1)))

    # ------------------------------------------------------------- summary
    def counts(self) -> dict[str, int]:
        """Events so far: its own stepping stops, flushes, lapses and warnings ridden out, and the
        carriage resets and anchor moves of the procedure it waited out."""
        out = {STEP_STOP: 0, FLUSH: 0, "lapse": 0, "push": 0, CARRIAGE_RESET: 0, ANCHOR_MOVE: 0}
        for kind, _, _ in self.events:
            out[kind] += 1
        return out

    def stop_seconds(self, until: float = math.inf) -> dict[str, float]:
        """Seconds of stepping stops, flushes and seen procedure stops so far (open ones up to ``until``)."""
        out = dict.fromkeys((STEP_STOP, FLUSH, *PROCEDURE_STOPS), 0.0)
        for kind, t0, t1 in self.events:
            if kind in out:
                out[kind] += max(min(t1, until) - t0, 0.0)
        return out
