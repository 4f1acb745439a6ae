"""The drives: electric motor currents, the main diesel, and the machinery temperatures.

Electric motors (cutter, ladder pump, winches): three-phase current from the
shaft power, ``I = P / (√3 U cosφ η_m)`` (A, with P in kW and U in kV).

The main diesel drives the main pump through a gearbox. Its load is
``P_mp / (η_gear P_rated)``; the governor holds the engine-speed setpoint of
the tape with a droop, ``n_target = n_set (1 − droop · load)``, reached
through a first-order lag (``engine_time_s``). Fuel
``sfc · load · P_rated / ρ_fuel`` (l/h), charge air rising with load.

Temperatures are first-order lags towards a steady rise over ambient:
cutter-motor winding (motor room above air) and pump-motor winding with the
square of the relative current, the cutter gearbox with the relative power
over air, the underwater cutter bearing with the relative power over water,
the exhaust with the engine load over air; air and water temperatures come
from the tape.
"""

from __future__ import annotations

import math

from numba import njit

from pplc.plant.jitcache import stamp_module
from pplc.plant.lags import lagged
from pplc.plant.layout import P, S, Y


@njit(cache=True)
def motor_current_a(power_kw, voltage_kv, cos_phi, eta_m):
    """Three-phase motor current I = P / (√3 U cosφ η_m) (A)."""
    return max(power_kw, 0.0) / (math.sqrt(3.0) * voltage_kv * cos_phi * eta_m)


@njit(cache=True, inline="always")
def engine_second(st, pv, setpoint_rpm, p_mp_kw, y):
    """Main diesel over one second (load, governor droop, speed lag); returns the load (0-1)."""
    load = p_mp_kw / pv[P.GEAR_ETA] / pv[P.ENG_PRATED]
    rpm_target = setpoint_rpm * (1.0 - pv[P.DROOP] * load)
    st[S.ENGINE_RPM] = lagged(st[S.ENGINE_RPM], rpm_target, pv[P.ENG_TAU])
    y[Y.MP_RPM] = st[S.ENGINE_RPM] / pv[P.GEAR]
    y[Y.ENGINE_RPM] = st[S.ENGINE_RPM]
    y[Y.ENGINE_LOAD_PCT] = 100.0 * load
    y[Y.FUEL_L_H] = pv[P.SFC] * load * pv[P.ENG_PRATED] / 1000.0 / pv[P.FUEL_RHO]
    y[Y.CHARGE_AIR_KPA] = pv[P.CHARGE_RISE] * load
    return load


@njit(cache=True, inline="always")
def machinery_temperatures(st, pv, t_air, t_water, i_cutter, p_cutter, i_lp, load, y):
    """Winding, gearbox, bearing and exhaust temperatures, one second of their first-order lags."""
    st[S.T_C_WIND] = lagged(
        st[S.T_C_WIND],
        t_air + pv[P.C_ROOM] + pv[P.C_WIND_RISE] * (i_cutter / pv[P.C_IRATED]) ** 2,
        pv[P.C_WIND_TAU],
    )
    st[S.T_C_GEAR] = lagged(
        st[S.T_C_GEAR], t_air + pv[P.C_GEAR_RISE] * p_cutter / pv[P.C_PRATED], pv[P.C_GEAR_TAU]
    )
    st[S.T_C_BEAR] = lagged(
        st[S.T_C_BEAR], t_water + pv[P.C_BEAR_RISE] * p_cutter / pv[P.C_PRATED], pv[P.C_BEAR_TAU]
    )
    st[S.T_LP_WIND] = lagged(
        st[S.T_LP_WIND], t_water + pv[P.LP_WIND_RISE] * (i_lp / pv[P.LP_IRATED]) ** 2, pv[P.LP_WIND_TAU]
    )
    st[S.T_EXH] = lagged(st[S.T_EXH], t_air + pv[P.EXH_BASE] + pv[P.EXH_RISE] * load, pv[P.EXH_TAU])
    y[Y.CUTTER_WINDING_DEGC] = st[S.T_C_WIND]
    y[Y.CUTTER_GEARBOX_DEGC] = st[S.T_C_GEAR]
    y[Y.CUTTER_BEARING_DEGC] = st[S.T_C_BEAR]
    y[Y.LP_WINDING_DEGC] = st[S.T_LP_WIND]
    y[Y.EXHAUST_DEGC] = st[S.T_EXH]


stamp_module(__name__)  # one cache stamp for all plant modules (see pplc.plant.jitcache)
