"""One dredger in one seeded world: the object both the logs and the environment step.

:class:`Plant` holds the physics state, the slug cells, the instrument state
and the seeded :class:`~pplc.plant.disturbances.Disturbances`. Its
:meth:`Plant.step` calls the compiled physics step
(:func:`pplc.plant.physics.plant_step`) and the compiled monitoring system
(:func:`pplc.plant.sensors.measure`); ``simulate_logs`` and ``CSDPlantEnv``
use nothing else to move the plant. Between the two sits the dredging
procedure (:class:`~pplc.plant.procedure.Procedure`): during a carriage reset
or an anchor move the setpoint that reaches the winches, and the one logged,
is 0 whatever ``step`` receives (:attr:`Plant.forced_stop`).

Time: after construction the plant has run its first second (tape row 0) and
``observation`` is the display the operator sees at the start. Each
``step(setpoint)`` uses the next tape row, so step ``k`` (0-based) produces
log row ``k``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from pplc.plant.disturbances import Disturbances, rng_for
from pplc.plant.instruments import (
    CHANNEL_NAMES,
    alarm_limits,
    measurement_arrays,
)
from pplc.plant.params import KEY_START, PlantParams
from pplc.plant.physics import P, S, Y, init_operating_point, pack_params, plant_step
from pplc.plant.procedure import Procedure
from pplc.plant.sensors import INST_SIZE, measure

#: Physics output that the alarm of each concern is judged on (noise-free measurement).
ALARM_OUTPUTS: dict[str, Y] = {
    "density": Y.DENSITY_T_M3,
    "cutter_current": Y.CUTTER_CURRENT_A,
    "pump_current": Y.LP_CURRENT_A,
    "vacuum": Y.VACUUM_KPA,
    "velocity": Y.VELOCITY_M_S,
}


@lru_cache(maxsize=8)
def _constants(params: PlantParams) -> tuple[np.ndarray, dict]:
    """Packed physics constants and measurement arrays (cached: envs reset often)."""
    pv = pack_params(params)
    pv.setflags(write=False)
    m = measurement_arrays(params)
    for a in m.values():
        a.setflags(write=False)
    return pv, m


def draw_operating_point(params: PlantParams, seed: int) -> dict:
    """Seeded start: position in the soil, swing angle and direction, swing speed (m/min)."""
    rng = rng_for(seed, KEY_START)
    sw, op = params.vessel.swing, params.operator
    arc = sw.start_angle_share * sw.arc_half_angle_deg
    return {
        "advance_m": float(rng.uniform(0.0, params.soil.field_length_m)),
        "angle_deg": float(rng.uniform(-arc, arc)),
        "direction": 1 if rng.random() < 0.5 else -1,
        "speed_m_min": float(
            rng.uniform(op.start_speed_min_m_min, max(op.start_speed_max_m_min, op.start_speed_min_m_min))
        ),
    }


class Plant:
    """The dredger: ``step(setpoint_m_min) -> raw channel vector`` (see module docstring).

    Parameters
    ----------
    params : the vessel, soil, procedure, sensors and environment (the operator section is unused here).
    seed : draws the soil, the tapes and the operating point.
    sensor_faults : spikes, stuck sensors and dropouts (NaN) in the observation.
    start : optional operating point overriding the seeded one
        (keys of :func:`draw_operating_point`).
    """

    def __init__(
        self,
        params: PlantParams | None = None,
        seed: int = 0,
        sensor_faults: bool = True,
        start: dict | None = None,
    ):
        self.params = params or PlantParams()
        self.seed = int(seed)
        self.sensor_faults = bool(sensor_faults)
        self.pv, self._m = _constants(self.params)
        self.dist = Disturbances(self.params, self.seed)
        n_cells = int(self.pv[P.N1] + self.pv[P.N2])
        self.state = np.zeros(len(S))
        self.cells = np.zeros(n_cells)
        self.y = np.zeros(len(Y))
        self.inst = np.zeros(INST_SIZE)
        self.held = np.zeros(len(CHANNEL_NAMES))
        self.raw = np.zeros(len(CHANNEL_NAMES))
        self.limits = alarm_limits(self.params)
        self.start = dict(start) if start is not None else draw_operating_point(self.params, self.seed)
        exo = self.dist.rows(0)[0]
        init_operating_point(
            self.state,
            self.cells,
            self.pv,
            self.dist.modes,
            self.dist.lenses,
            exo,
            self.start["advance_m"],
            self.start["angle_deg"],
            int(self.start["direction"]),
            self.start["speed_m_min"],
        )
        self.t = 0  # tape rows used so far
        self.procedure = Procedure(self.params, self.seed, self.state[S.CARRIAGE_RESETS])
        inst0 = self.inst.copy()
        self._advance(self.start["speed_m_min"], faults=False)
        self.held[:] = self.raw  # what a sensor that sticks at once would hold
        if self.sensor_faults:  # the first display again, with the faults
            self.inst[:] = inst0
            self._measure(*self.dist.rows(0)[1:], faults=True)

    # ------------------------------------------------------------- stepping
    def _measure(self, noise, spike, drop, stuck, faults):
        m = self._m
        so = self.params.soil
        measure(
            self.y, self._exo, noise, spike, drop, stuck, faults,
            m["kind1"], m["idx1"], m["gain1"], m["kind2"], m["idx2"], m["gain2"], m["offset"],
            m["sigma"], m["res"], m["span"], m["kind"], m["derived"],
            self.params.sensors.vibration_share, so.water_density_t_m3, so.solids_density_t_m3,
            so.porosity, self.inst, self.held, self.raw,
        )  # fmt: skip

    def _advance(self, setpoint_m_min: float, faults: bool):
        exo, noise, spike, drop, stuck = self.dist.rows(self.t)
        self._exo = exo
        proc = self.procedure
        plant_step(
            self.state,
            self.cells,
            self.pv,
            self.dist.modes,
            self.dist.lenses,
            exo,
            float(proc.gate(setpoint_m_min) if proc.remaining_s else setpoint_m_min),
            self.y,
        )
        self.t += 1
        if proc.update(self.t - 1, self.state[S.CARRIAGE_RESETS]):  # the flags show the next second
            self.y[Y.CARRIAGE_RESET_FLAG], self.y[Y.ANCHOR_MOVE_FLAG] = proc.flags()
        self._measure(noise, spike, drop, stuck, faults)

    def step(self, setpoint_m_min: float) -> np.ndarray:
        """Advance one second under the swing-speed setpoint (m/min); returns the raw channel vector.

        During a forced stop of the procedure the setpoint in force is 0
        instead. The returned array is the plant's own buffer: copy it to keep it.
        """
        self._advance(setpoint_m_min, self.sensor_faults)
        return self.raw

    @property
    def observation(self) -> np.ndarray:
        """The current raw channel vector (a view; copy it to keep it)."""
        return self.raw

    # ------------------------------------------------------------ ground truth
    def alarms(self) -> dict[str, bool]:
        """Alarm state per safety concern, on the noise-free measurements."""
        out = {}
        for concern, yi in ALARM_OUTPUTS.items():
            lo, hi = self.limits[concern]
            v = self.y[yi]
            out[concern] = bool(v < lo) if lo == lo else bool(v > hi)
        return out

    @property
    def blocked(self) -> bool:
        return bool(self.state[S.BLOCKED] > 0.0)

    @property
    def production_m3_h(self) -> float:
        """Solids production at the densitometer, W = Cv A V (source eq. 1), m³/h."""
        return float(self.y[Y.PRODUCTION_M3_H])

    @property
    def setpoint_m_min(self) -> float:
        """The swing-speed setpoint in force (m/min)."""
        return float(self.state[S.SETPOINT])

    @property
    def forced_stop(self) -> str:
        """The procedure stop holding the next second: ``""``, ``"carriage_reset"`` or ``"anchor_move"``."""
        return self.procedure.mode if self.procedure.remaining_s > 0 else ""

    @property
    def forced_stop_remaining_s(self) -> int:
        """Seconds the forced stop still holds the swing (0 when none)."""
        return self.procedure.remaining_s

    @property
    def swinging(self) -> bool:
        """The cutter moved along the arc in the last second (noise-free swing speed > 0)."""
        return bool(self.y[Y.SWING_SPEED_M_MIN] > 0.0)

    @property
    def cv_pct(self) -> float:
        """True volumetric concentration at the densitometer, %."""
        return float(100.0 * self.y[Y.CV_DENS])

    # -------------------------------------------------------------- snapshots
    def snapshot(self) -> dict:
        """Copy of everything that changes while stepping (restore with :meth:`restore`)."""
        return {
            "t": self.t,
            "state": self.state.copy(),
            "cells": self.cells.copy(),
            "y": self.y.copy(),
            "inst": self.inst.copy(),
            "held": self.held.copy(),
            "raw": self.raw.copy(),
            "procedure": self.procedure.snapshot(),
        }

    def restore(self, snap: dict) -> None:
        """Return to a snapshot of this plant; the disturbances are indexed by time, so they follow."""
        self.t = snap["t"]
        for key in ("state", "cells", "y", "inst", "held", "raw"):
            getattr(self, key)[:] = snap[key]
        self.procedure.restore(snap["procedure"])
