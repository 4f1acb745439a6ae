"""The cutter suction dredger in 1 s steps: the step that orchestrates the subsystems.

:func:`plant_step` is the one step the log simulation and the Gymnasium
environment both call (:class:`pplc.plant.core.Plant`); it calls the
subsystems in order, each a small compiled function in the module of its
concept (the equations are in their docstrings and in ``docs/plant.md``):

- :mod:`pplc.plant.layout`: the vectors ``P`` (constants, :func:`pack_params`),
  ``S`` (state), ``Y`` (outputs), ``X`` (tape drivers); units;
- :mod:`pplc.plant.soil`: layer thickness, cutting energy, lenses, bank profile;
- :mod:`pplc.plant.winches`: swing (setpoint following, braking, arc ends,
  steps, spud carriage), swing-winch loads and position, ladder;
- :mod:`pplc.plant.cutting`: production, spillage, solids feed, cutter drive;
- :mod:`pplc.plant.transport`: mixture and mixing zone, slug cells (transport
  delay), bed and blockage, densitometer and production;
- :mod:`pplc.plant.hydraulics`: line resistance (Darcy-Weisbach + Durand),
  pressure balance, flow inertia, steady velocity;
- :mod:`pplc.plant.pumps`: head curves, affinity laws, cavitation, suction
  vacuum, pump power;
- :mod:`pplc.plant.drives`: motor currents, the main diesel, temperatures;
- :mod:`pplc.plant.lags`: first-order lags.

A second: the ladder follows the bank and the tide; the soil at the cutter
and the machine speeds are taken; then ``substeps`` sub-steps (10) of swing,
cutting, mixing, slug transport with bed exchange and flow inertia; then, at
the end of the second, the pressure balance, the blockage state, pumps,
engine, cutter, winches, temperatures, densitometer and the outputs ``Y``.
:func:`init_operating_point` sets a steady start.

Everything is compiled with numba (``cache=True``); the cached functions of
all these modules share one source stamp (:mod:`pplc.plant.jitcache`), so an
edit to any of them recompiles them all. Speed: every compiled call that
passes arrays costs numba's reference counting (NRT increments and
decrements); one such wrapper per subsystem and sub-step made the step 20 %
slower (7.0 against 5.8 µs). So :func:`substeps` calls the subsystems' own
functions directly, and the once-a-second subsystem functions that take the
state arrays are inlined (``inline="always"``). The names this module had
before the split into subsystems stay importable from here.
"""

from __future__ import annotations

import math

from numba import njit

from pplc.plant.cutting import (
    MIN_SPEED_RATIO,
    cutter_power_kw,
    cutter_second,
    cutting_production_m3_s,
    side_force_kn,
    solids_feed_m3_s,
    spillage_fraction,
)
from pplc.plant.drives import engine_second, machinery_temperatures, motor_current_a
from pplc.plant.hydraulics import (
    EQUILIBRIUM_BISECTIONS,
    EQUILIBRIUM_SCAN_M_S,
    EQUILIBRIUM_V_MAX_M_S,
    durand_solids_term,
    equilibrium_velocity_m_s,
    flow_acceleration_m_s2,
    line_pressure_at_kpa,
    line_pressures,
    plug_pressure_kpa,
    pressures_kpa,
    water_gradient,
)
from pplc.plant.jitcache import stamp_module
from pplc.plant.lags import first_order_factor
from pplc.plant.layout import P, S, X, Y, drag_coefficient_cx, pack_params, settling_velocity_m_s
from pplc.plant.pumps import (
    cavitation_factor,
    pump_pressure_kpa,
    pump_speed_ratios,
    pump_water_head_m,
    pumps_second,
    shaft_power_kw,
    solids_head_factor,
    suction_vacuum_kpa,
)
from pplc.plant.soil import (
    FIELD_ENERGY,
    FIELD_LAYER,
    FIELD_PROFILE,
    LENS_CUTOFF_RADII,
    bank_depth_m,
    cutting_energy_kpa,
    layer_thickness_m,
    lens_weight,
    random_field,
)
from pplc.plant.transport import (
    MAX_CELL_COURANT,
    MIN_FREE_AREA,
    TINY_CV,
    advect_cells,
    bed_exchange_m3,
    bed_fraction,
    blockage_update,
    cell_means,
    choked_cv,
    critical_velocity_m_s,
    flush_tiny_cells,
    line_inventory_m3,
    line_second,
    mixing_zone_cv,
    mixture_density_t_m3,
    weight_concentration,
)
from pplc.plant.winches import SPEED_TOL_M_S, ladder_second, ladder_update, swing_second, swing_substep

__all__ = [
    # the vectors and the step
    "P", "S", "X", "Y", "pack_params", "plant_step", "init_operating_point",
    # importable from here as before the split
    "EQUILIBRIUM_BISECTIONS", "EQUILIBRIUM_SCAN_M_S", "EQUILIBRIUM_V_MAX_M_S", "FIELD_ENERGY",
    "FIELD_LAYER", "FIELD_PROFILE", "LENS_CUTOFF_RADII", "MAX_CELL_COURANT", "MIN_FREE_AREA",
    "MIN_SPEED_RATIO", "SPEED_TOL_M_S", "TINY_CV", "advect_cells", "bank_depth_m", "bed_exchange_m3",
    "bed_fraction", "cavitation_factor", "cell_means", "choked_cv", "critical_velocity_m_s",
    "cutter_power_kw", "cutting_energy_kpa", "cutting_production_m3_s", "drag_coefficient_cx",
    "durand_solids_term", "equilibrium_velocity_m_s", "first_order_factor", "flow_acceleration_m_s2",
    "flush_tiny_cells", "ladder_update", "layer_thickness_m", "lens_weight", "line_inventory_m3",
    "line_pressure_at_kpa", "mixture_density_t_m3", "motor_current_a", "plug_pressure_kpa",
    "pressures_kpa", "pump_pressure_kpa", "pump_water_head_m", "random_field", "settling_velocity_m_s",
    "shaft_power_kw", "solids_head_factor", "spillage_fraction", "suction_vacuum_kpa", "swing_substep",
    "water_gradient", "weight_concentration",
]  # fmt: skip


# --------------------------------------------------------------------- step
@njit(cache=True)
def plant_step(st, cells, pv, modes, lenses, exo, setpoint_m_min, y):
    """Advance the plant by one second under a swing-speed setpoint (m/min); fill outputs ``y``.

    ``exo`` is this second's row of the disturbance tape (columns ``X``).
    """
    sp = min(max(setpoint_m_min, 0.0), pv[P.SP_MAX])
    st[S.SETPOINT] = sp

    # the ladder follows the bank profile and the tide (once per second)
    depth_set = bank_depth_m(pv, modes, st[S.ADVANCE]) + exo[X.TIDE_M]
    ladder_update(st, pv, depth_set, 1.0)

    # held over the second: soil at the cutter, machine speeds, cavitation, bed, debris
    theta_deg = math.degrees(st[S.ANGLE])
    h = layer_thickness_m(pv, modes, theta_deg, st[S.ADVANCE])
    e_sp = cutting_energy_kpa(pv, modes, lenses, theta_deg, st[S.ADVANCE])
    n_c_ratio = st[S.CUTTER_RPM] / pv[P.C_RPM]
    n_lp, n_mp = pump_speed_ratios(st, pv)
    cav = cavitation_factor(st[S.VACUUM], pv[P.CAV_KPA], pv[P.CAV_LOSS], pv[P.CAV_MIN])
    xi_extra = exo[X.DEBRIS_LOSS]

    # swing, cut, mix, transport and flow in sub-steps
    q_cut, spill, cv_mouth, moving = substeps(
        st, cells, pv, sp / 60.0, h, n_c_ratio, n_lp, n_mp, cav, xi_extra
    )
    st[S.SOLIDS_OUT] += flush_tiny_cells(cells, pv)
    st[S.T] += 1.0
    v = st[S.VEL]
    q = v * pv[P.A_DIS]

    # the line at the end of the second: pressure balance, blockage
    cv_sp, cv_r, cv_d, cv_line, cv_out = cell_means(cells, pv)
    bed_frac = bed_fraction(pv, st[S.BED], cells.shape[0])
    dp_l, dp_m, h_l, h_m, vac, riser, _, _, _, _ = pressures_kpa(
        pv, v, cv_sp, cv_r, cv_d, cv_line, cv_out,
        st[S.DEPTH], bed_frac, st[S.PLUG], xi_extra, n_lp, n_mp, cav,
    )  # fmt: skip
    st[S.VACUUM] = vac
    blockage_update(st, pv, v, q_cut, cv_mouth)

    # machinery and winches (each writes its outputs)
    p_lp, p_mp, i_lp, p_mp_dis = pumps_second(st, pv, cv_sp, cv_d, q, h_l, h_m, dp_l, dp_m, vac, riser, y)
    load = engine_second(st, pv, exo[X.ENGINE_SETPOINT_RPM], p_mp, y)
    p_c, i_c = cutter_second(st, pv, e_sp, h, q_cut, spill, exo[X.RIPPLE], y)
    side_kn = side_force_kn(pv, e_sp, h, st[S.SPEED])
    p_winch = swing_second(st, pv, sp, theta_deg, side_kn, moving, y)
    p_lw = ladder_second(st, pv, depth_set, side_kn, y)
    machinery_temperatures(st, pv, exo[X.AIR_TEMP_DEGC], exo[X.WATER_TEMP_DEGC], i_c, p_c, i_lp, load, y)

    # densitometer, production and the line's outputs; the electric load
    line_second(st, cells, pv, v, q, cv_d, cv_line, bed_frac, cv_mouth, y)
    line_pressures(cells, pv, v, p_mp_dis, bed_frac, y)
    y[Y.ELECTRIC_LOAD_KW] = p_c / pv[P.C_ETAM] + p_lp / pv[P.LP_ETAM] + p_winch + p_lw


@njit(cache=True, inline="always")
def substeps(st, cells, pv, setpoint_m_s, layer_m, cutter_speed_ratio, n_lp, n_mp, cav, xi_extra):
    """The sub-steps of a second: swing, cut, mix at the mouth, move the slugs, accelerate the flow.

    The soil, machine speeds, cavitation, debris and the bed's share of the
    cross-section (for the resistance) are held from the start of the second.
    Returns the second's means of the cut volume (m³/s), the spillage and the
    mouth Cv, and 1.0 if the cutter stood at an arc end (stepping) in it.
    """
    n_sub = int(pv[P.SUBSTEPS])
    dt = 1.0 / n_sub
    bed_frac = bed_fraction(pv, st[S.BED], cells.shape[0])
    q_cut_sum = 0.0
    spill_sum = 0.0
    cv_mouth_sum = 0.0
    moving = 0.0
    for _ in range(n_sub):
        if st[S.DWELL] > 0.0:
            moving = 1.0
        # winches and cutting
        swing_substep(st, pv, setpoint_m_s, dt)
        v_sw = st[S.SPEED]
        q_cut = cutting_production_m3_s(v_sw, pv[P.STEP], layer_m)
        spill = spillage_fraction(
            v_sw * 60.0, cutter_speed_ratio, pv[P.SPILL_MIN], pv[P.SPILL_MAX], pv[P.SPILL_V]
        )
        qs = solids_feed_m3_s(q_cut, spill, pv[P.POROSITY])
        # mixing zone, slug transport with solids accounting, bed
        v = st[S.VEL]
        q = v * pv[P.A_DIS]
        cv_mouth = choked_cv(st[S.C_MIX], pv[P.CV_CHOKE], pv[P.CHOKE_KNEE])
        st[S.C_MIX] = mixing_zone_cv(st[S.C_MIX], qs, q, cv_mouth, dt, pv[P.V_MIX], pv[P.CV_MIX_MAX])
        cv_left = advect_cells(cells, pv, q, cv_mouth, dt)
        st[S.SOLIDS_IN] += q * cv_mouth * dt
        st[S.SOLIDS_OUT] += q * cv_left * dt
        st[S.BED] = bed_exchange_m3(cells, pv, v, st[S.BED], dt)
        # flow: line inertia under the pressure balance
        cv_sp, cv_r, cv_d, cv_line, cv_out = cell_means(cells, pv)
        dp_l, dp_m, _, _, vac, riser, fric, lift, exit_, plug_dp = pressures_kpa(
            pv, v, cv_sp, cv_r, cv_d, cv_line, cv_out,
            st[S.DEPTH], bed_frac, st[S.PLUG], xi_extra, n_lp, n_mp, cav,
        )  # fmt: skip
        acc = flow_acceleration_m_s2(pv, dp_l + dp_m, vac + riser + fric + lift + exit_ + plug_dp, cv_line)
        st[S.VEL] = max(v + acc * dt, pv[P.V_MIN])
        q_cut_sum += q_cut
        spill_sum += spill
        cv_mouth_sum += cv_mouth
    return q_cut_sum / n_sub, spill_sum / n_sub, cv_mouth_sum / n_sub, moving


# ---------------------------------------------------------- operating point
@njit(cache=True)
def init_operating_point(st, cells, pv, modes, lenses, exo, advance_m, angle_deg, direction, speed_m_min):
    """Set a steady operating point: swinging at ``speed_m_min``, the line full of the resulting mixture."""
    st[:] = 0.0
    st[S.ANGLE] = math.radians(angle_deg)
    st[S.DIR] = 1.0 if direction >= 0 else -1.0
    sp = min(max(speed_m_min, 0.0), pv[P.SP_MAX])
    st[S.SPEED] = sp / 60.0
    st[S.REF] = sp / 60.0
    st[S.SETPOINT] = sp
    st[S.ADVANCE] = advance_m
    st[S.CARRIAGE] = pv[P.STEP] * (
        1.0 + (int(advance_m / pv[P.STEP]) % max(int(pv[P.STROKE] / pv[P.STEP]), 1))
    )
    st[S.DEPTH] = bank_depth_m(pv, modes, advance_m) + exo[X.TIDE_M]
    st[S.ENGINE_RPM] = exo[X.ENGINE_SETPOINT_RPM]
    st[S.LP_RPM] = pv[P.LP_RPM]
    st[S.CUTTER_RPM] = pv[P.C_RPM]
    h = layer_thickness_m(pv, modes, angle_deg, advance_m)
    q_cut = cutting_production_m3_s(sp / 60.0, pv[P.STEP], h)
    spill = spillage_fraction(sp, 1.0, pv[P.SPILL_MIN], pv[P.SPILL_MAX], pv[P.SPILL_V])
    qs = (1.0 - pv[P.POROSITY]) * (1.0 - spill) * q_cut
    v = 5.0
    cv = 0.0
    for _ in range(25):
        q = v * pv[P.A_DIS]
        c_mix = min(qs / q, pv[P.CV_MIX_MAX])
        cv = choked_cv(c_mix, pv[P.CV_CHOKE], pv[P.CHOKE_KNEE])
        n_mp = st[S.ENGINE_RPM] / pv[P.GEAR] / pv[P.MP_RPM]
        v = equilibrium_velocity_m_s(pv, cv, st[S.DEPTH], 1.0, n_mp, exo[X.DEBRIS_LOSS])
        rho = mixture_density_t_m3(cv, pv[P.RHO_W], pv[P.RHO_S])
        h_m = pump_water_head_m(v * pv[P.A_DIS], n_mp, pv[P.MP_H0], pv[P.MP_K])
        load = (
            shaft_power_kw(rho, v * pv[P.A_DIS], h_m, pv[P.MP_ETA], pv[P.G])
            / pv[P.GEAR_ETA]
            / pv[P.ENG_PRATED]
        )
        st[S.ENGINE_RPM] = exo[X.ENGINE_SETPOINT_RPM] * (1.0 - pv[P.DROOP] * load)
    cells[:] = cv
    st[S.C_MIX] = min(qs / (v * pv[P.A_DIS]), pv[P.CV_MIX_MAX])
    st[S.VEL] = v
    st[S.RHO_MEAS] = mixture_density_t_m3(cv, pv[P.RHO_W], pv[P.RHO_S])
    # thermal states at their steady values for this load
    e_sp = cutting_energy_kpa(pv, modes, lenses, angle_deg, advance_m)
    p_c = cutter_power_kw(pv[P.C_P0], e_sp, q_cut, pv[P.C_ETA])
    i_c = motor_current_a(p_c, pv[P.C_KV], pv[P.C_PF], pv[P.C_ETAM])
    q = v * pv[P.A_DIS]
    rho = st[S.RHO_MEAS]
    h_l = pump_water_head_m(q, 1.0, pv[P.LP_H0], pv[P.LP_K])
    p_lp = shaft_power_kw(rho, q, h_l, pv[P.LP_ETA], pv[P.G])
    i_lp = motor_current_a(p_lp, pv[P.LP_KV], pv[P.LP_PF], pv[P.LP_ETAM])
    n_mp = st[S.ENGINE_RPM] / pv[P.GEAR] / pv[P.MP_RPM]
    h_m = pump_water_head_m(q, n_mp, pv[P.MP_H0], pv[P.MP_K])
    load = shaft_power_kw(rho, q, h_m, pv[P.MP_ETA], pv[P.G]) / pv[P.GEAR_ETA] / pv[P.ENG_PRATED]
    t_air, t_water = exo[X.AIR_TEMP_DEGC], exo[X.WATER_TEMP_DEGC]
    st[S.T_C_WIND] = t_air + pv[P.C_ROOM] + pv[P.C_WIND_RISE] * (i_c / pv[P.C_IRATED]) ** 2
    st[S.T_C_GEAR] = t_air + pv[P.C_GEAR_RISE] * p_c / pv[P.C_PRATED]
    st[S.T_C_BEAR] = t_water + pv[P.C_BEAR_RISE] * p_c / pv[P.C_PRATED]
    st[S.T_LP_WIND] = t_water + pv[P.LP_WIND_RISE] * (i_lp / pv[P.LP_IRATED]) ** 2
    st[S.T_EXH] = t_air + pv[P.EXH_BASE] + pv[P.EXH_RISE] * load
    st[S.CUTTER_P] = p_c
    st[S.LP_P] = p_lp
    st[S.CUTTER_RPM] = pv[P.C_RPM] * (1.0 - pv[P.C_DROOP] * p_c / pv[P.C_PRATED])
    st[S.LP_RPM] = pv[P.LP_RPM] * (1.0 - pv[P.LP_SLIP] * p_lp / pv[P.LP_PRATED])
    vc, vr, vd, vl, vo = cell_means(cells, pv)
    dp = pressures_kpa(pv, v, vc, vr, vd, vl, vo, st[S.DEPTH], 0.0, 0.0, exo[X.DEBRIS_LOSS], 1.0, n_mp, 1.0)
    st[S.VACUUM] = dp[4]


stamp_module(__name__)  # one cache stamp for all plant modules (see pplc.plant.jitcache)
