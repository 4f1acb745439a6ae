"""Rollouts on the ground-truth plant, restored to the log's state at each start (beyond the source).

The logs of the ``simulate`` stage are the operator model driving the plant
of one seed, second by second (:func:`pplc.plant.simulate.run_simulation`).
:func:`replay` repeats that once, with the sensor faults the logs have, and at
each start row keeps a snapshot of the plant (its procedure state included),
a copy of the operator, and the raw rows just before the start (what a
deployed controller has seen when it takes over). Every controller is then
run from the restored snapshot; the disturbances are tapes indexed by time,
so all of them meet the same soil, tide, engine setpoints and sensor faults
second for second.

Log row ``k`` is the display after plant second ``k``; the start of a window
ending at row ``t`` is plant second ``t + 1``, acted on with row ``t`` in view.

A plant controller is ``act(obs, t) -> setpoint (m/min)``: the operator model
continuing, or a deployable :class:`pplc.controller.Controller` /
:class:`pplc.controller.PIController` fed the raw row (what is evaluated is
what would be deployed).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from pplc.evaluate.trajectory import Trajectory


@dataclass
class PlantStart:
    """The plant at one start: the snapshot, the operator's copy, the last raw rows, the log row."""

    row: int  # log row in view at the start (plant second row + 1 is the first action)
    snapshot: dict
    operator: object
    history: np.ndarray  # (warmup, channels) raw rows up to and including ``row``
    setpoint_m_min: float  # the setpoint in force at the start


def replay(params, seed: int, rows, warmup: int) -> tuple[object, list[PlantStart]]:
    """Replay the operator over the log up to the last start; a :class:`PlantStart` at each row."""
    from pplc.plant.core import Plant
    from pplc.plant.operator import Operator

    rows = sorted(int(r) for r in rows)
    wanted = set(rows)
    plant = Plant(params, seed, sensor_faults=True)
    operator = Operator(params, seed)
    obs = plant.observation
    n_ch = len(obs)
    ring = np.full((warmup, n_ch), np.nan)
    out = []
    for k in range(rows[-1] + 1):
        obs = plant.step(operator.act(obs, k)[0])
        ring[k % warmup] = obs
        if k in wanted:
            order = [(k - j) % warmup for j in range(min(warmup, k + 1) - 1, -1, -1)]
            out.append(
                PlantStart(
                    row=k,
                    snapshot=plant.snapshot(),
                    operator=copy.deepcopy(operator),
                    history=ring[order].copy(),
                    setpoint_m_min=plant.setpoint_m_min,
                )
            )
    return plant, out


def truth(plant) -> tuple[np.ndarray, float, float, float]:
    """Noise-free safety channels (the alarm outputs, in the reward's order), Cv %, production, in-situ."""
    from pplc.plant.core import ALARM_OUTPUTS
    from pplc.plant.layout import Y

    h = np.array([plant.y[ALARM_OUTPUTS[c]] for c in ALARM_OUTPUTS])
    return h, plant.cv_pct, plant.production_m3_h, float(plant.y[Y.QCUT_M3_H])


def run_controller(plant, start: PlantStart, act, seconds: int, max_setpoint: float, meta=None) -> Trajectory:
    """``seconds`` of ``act(obs, t)`` on ``plant`` restored to ``start``."""
    from pplc.plant.layout import Y

    plant.restore(start.snapshot)
    obs = plant.observation
    h0 = truth(plant)[0]
    sp = np.zeros(seconds)
    h = np.zeros((seconds, 5))
    cv, prod, insitu = np.zeros(seconds), np.zeros(seconds), np.zeros(seconds)
    swinging = np.zeros(seconds, dtype=bool)
    forced = np.zeros(seconds, dtype=bool)
    blocked = np.zeros(seconds, dtype=bool)
    for j in range(seconds):
        t = start.row + 1 + j
        a = float(act(obs, t))
        if not np.isfinite(a):
            raise RuntimeError(f"controller {meta} returned a non-finite setpoint at t={t}")
        obs = plant.step(min(max(a, 0.0), max_setpoint))
        h[j], cv[j], prod[j], insitu[j] = truth(plant)
        sp[j] = plant.setpoint_m_min
        swinging[j] = plant.y[Y.SWING_SPEED_M_MIN] > 0.0
        forced[j] = bool(plant.forced_stop)
        blocked[j] = plant.blocked
    return Trajectory(
        setpoint_m_min=sp,
        h=h,
        concentration_pct=cv,
        production_m3_h=prod,
        insitu_production_m3_h=insitu,
        swinging=swinging,
        forced_stop=forced,
        blocked=blocked,
        h0=h0,
        meta={**(meta or {}), "start": start.row},
    )


def operator_controller(start: PlantStart):
    """The operator model continuing from the start (a fresh copy: its state is the log's)."""
    op = copy.deepcopy(start.operator)
    return lambda obs, t: op.act(obs, t)[0]


def row_controller(ctrl, start: PlantStart, channel_names, warmup: int | None = None):
    """A deployable controller on raw rows, warmed up on the rows before the start.

    It is reset, shown the last ``warmup`` rows of the ``history`` (all
    without ``warmup``; while the operator was in charge: nothing is
    decided), and takes over from the setpoint in force, from which its rate
    limit moves. A predictive guard (:meth:`prime`) also takes in the rows
    before those: the line's memory is longer than a controller's warm-up.
    Rows go in on the controller's fast path (``act_array``) in the plant's
    channel order.
    """
    ctrl.set_channel_names(channel_names)
    ctrl.reset()
    history = start.history
    t0 = start.row - len(history) + 1
    first = 0 if warmup is None else max(len(history) - int(warmup), 0)
    if first and hasattr(ctrl, "prime"):
        ctrl.prime(history[:first])
    for j in range(first, len(history)):
        ctrl.observe_array(history[j], float(t0 + j))
    ctrl.take_over(start.setpoint_m_min)

    def act(obs, t):
        return ctrl.act_array(obs, float(t))[0]

    return act
