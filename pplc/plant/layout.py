"""Layout of the vectors the compiled plant passes around, and the packing of its constants.

The compiled code (numba) takes plain float arrays; these ``IntEnum`` classes
name their slots:

- ``P``: constants, packed from :class:`~pplc.plant.params.PlantParams` by
  :func:`pack_params` (parameters plus derived constants: pipe areas, cell
  volumes, the grain drag coefficient, rated currents);
- ``S``: the plant state (swing, ladder, line, machinery, counters);
- ``Y``: the outputs of a step, in the units of their channels, plus ground
  truth that no sensor shows (true Cv along the line, bed, plug, solids
  accounting); the last two, the procedure's status flags, are written by
  :class:`~pplc.plant.core.Plant` from :mod:`pplc.plant.procedure`, not by the
  compiled step;
- ``X``: exogenous drivers, the first columns of the disturbance tape (one row
  per second).

Units inside: lengths m, time s, velocities m/s, flows m³/s, densities t/m³,
pressures kPa, powers kW, currents A. The pairing of t/m³ with kPa and kW is
exact: ρ[t/m³] g[m/s²] H[m] = kPa, ρ g Q H = kW, E_sp[kPa] Q[m³/s] = kW,
P[kW] / U[kV] = A.

The compiled functions read these indices as compile-time constants: after a
change here every cached function must recompile, which
:mod:`pplc.plant.jitcache` sees to.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

from pplc.plant.params import (
    FERGUSON_CHURCH_C1,
    FERGUSON_CHURCH_C2,
    GRAVITY_M_S2,
    WATER_VISCOSITY_M2_S,
    PlantParams,
)


def _enum(name: str, members: str) -> type[IntEnum]:
    return IntEnum(name, [(m, i) for i, m in enumerate(members.split())])


#: Constant vector (packed parameters and derived constants).
P = _enum(
    "P",
    """G RHO_W RHO_S S_REL POROSITY CX
    D_DIS A_DIS L_DIS LIFT D_SUC A_SUC L_SUC Z_S XI_IN LAMBDA DURAND_K DURAND_MAX V_CRIT
    BED_DEP BED_ERO BED_ERO_V BED_GAIN BLOCK_RATIO BLOCK_TIME PLUG_KPA PLUG_V PLUG_TAU PLUG_CLEAR FLUSH_CV
    V_MIX CV_CHOKE CHOKE_KNEE CV_MIX_MAX V_MIN N1 N2 N_SUC VOL1 VOL2 DX1 DX2 SUBSTEPS L_INERTIA
    R_SWING ARC_RAD STEP STROKE WINCH_LAG ACCEL DWELL SP_MAX HEADING0 SPUD_E0 SPUD_N0
    ANTENNA PRETENSION SIDE_FACTOR DRAG WIRE_RATIO WINCH_ETA WINCH_KV WINCH_PF WINCH_I0
    SPUD_BAR0 SPUD_BAR_KN
    DEPTH_MEAN DEPTH_AMP LADDER_LEN HINGE_DEPTH LADDER_SPEED DEPTH_DEADBAND DEADBAND_RELEASE HOIST_SHARE
    LADDER_WEIGHT
    REACTION LW_ETA LW_KV LW_PF LW_I0 LW_WIRE
    C_PRATED C_P0 C_ETA C_RPM C_DROOP C_KV C_PF C_ETAM C_RIPPLE C_IRATED
    C_ROOM C_WIND_RISE C_WIND_TAU C_GEAR_RISE C_GEAR_TAU C_BEAR_RISE C_BEAR_TAU
    LP_H0 LP_K LP_RPM LP_SLIP LP_ETA LP_FS_SLOPE LP_FS_MIN LP_PRATED LP_KV LP_PF LP_ETAM
    LP_IRATED CAV_KPA CAV_LOSS CAV_MIN LP_WIND_RISE LP_WIND_TAU
    MP_H0 MP_K MP_RPM MP_ETA MP_FS_SLOPE MP_FS_MIN GEAR GEAR_ETA ENG_PRATED ENG_RPM DROOP
    ENG_TAU SFC FUEL_RHO EXH_BASE EXH_RISE EXH_TAU CHARGE_RISE RISER_LEN
    LAYER_MEAN LAYER_STD LAYER_MIN LAYER_MAX E_MEAN E_STD E_MIN E_MAX SPILL_MIN SPILL_MAX
    SPILL_V FIELD_LEN LENS_E DENS_TAU""",
)

#: Plant state vector.
S = _enum(
    "S",
    """T ANGLE DIR SPEED REF DWELL ADVANCE CARRIAGE SETPOINT DEPTH DEPTH_RATE DEPTH_MOVING
    C_MIX VEL BED PLUG BLOCKED LOW_V_TIMER BLOCKAGES RHO_MEAS ENGINE_RPM LP_RPM CUTTER_RPM
    T_C_WIND T_C_GEAR T_C_BEAR T_LP_WIND T_EXH SOLIDS_IN SOLIDS_OUT PROD_TOTAL VACUUM
    REVERSALS CARRIAGE_RESETS CUTTER_P LP_P MP_P""",
)

#: Outputs of a step, in the units of their channels (plus ground truth).
Y = _enum(
    "Y",
    """GPS_EASTING_M GPS_NORTHING_M HEADING_DEG SWING_ANGLE_DEG LADDER_DEPTH_M LADDER_ANGLE_DEG
    CARRIAGE_M ADVANCE_M SWING_SPEED_M_MIN SETPOINT_M_MIN SB_TENSION_KN PS_TENSION_KN
    SB_WIRE_M_MIN PS_WIRE_M_MIN SB_CURRENT_A PS_CURRENT_A LADDER_TENSION_KN LADDER_WIRE_M_MIN
    LADDER_CURRENT_A DEPTH_SETPOINT_M CUTTER_RPM CUTTER_TORQUE_KNM CUTTER_POWER_KW
    CUTTER_CURRENT_A CUTTER_WINDING_DEGC CUTTER_GEARBOX_DEGC CUTTER_BEARING_DEGC LP_RPM
    LP_POWER_KW LP_CURRENT_A VACUUM_KPA LP_DISCHARGE_KPA LP_WINDING_DEGC MP_RPM MP_SUCTION_KPA
    MP_DISCHARGE_KPA MP_POWER_KW ENGINE_RPM ENGINE_LOAD_PCT FUEL_L_H EXHAUST_DEGC CHARGE_AIR_KPA
    FLOW_M3_H VELOCITY_M_S DENSITY_T_M3 LINE_P_500_KPA LINE_P_1000_KPA LINE_P_2000_KPA
    ELECTRIC_LOAD_KW SPUD_CYLINDER_BAR SWING_DIR_FLAG CARRIAGE_MOVING_FLAG
    CV_MOUTH CV_DENS RHO_DENS CV_LINE BED_FRACTION PLUG BLOCKED BLOCKAGES SOLIDS_IN_M3
    SOLIDS_OUT_M3 INVENTORY_M3 PRODUCTION_M3_H PRODUCTION_TOTAL_M3 QCUT_M3_H LAYER_M ENERGY_KPA
    SPILL REVERSALS CARRIAGE_RESETS CRITICAL_VELOCITY_M_S CAVITATION_FLAG
    CARRIAGE_RESET_FLAG ANCHOR_MOVE_FLAG""",
)

#: Exogenous drivers (the first columns of the disturbance tape).
X = _enum("X", "TIDE_M ENGINE_SETPOINT_RPM AIR_TEMP_DEGC WATER_TEMP_DEGC RIPPLE DEBRIS_LOSS VIBRATION")


# ------------------------------------------------------------------ packing
def settling_velocity_m_s(d50_m: float, s_rel: float) -> float:
    """Settling velocity of a natural grain (Ferguson & Church 2004), m/s."""
    r = s_rel - 1.0
    num = r * GRAVITY_M_S2 * d50_m**2
    den = FERGUSON_CHURCH_C1 * WATER_VISCOSITY_M2_S + math.sqrt(
        0.75 * FERGUSON_CHURCH_C2 * r * GRAVITY_M_S2 * d50_m**3
    )
    return num / den


def drag_coefficient_cx(d50_m: float, s_rel: float) -> float:
    """Durand's grain drag coefficient C_x = 4/3 g d (s-1) / w² (dimensionless)."""
    w = settling_velocity_m_s(d50_m, s_rel)
    return 4.0 / 3.0 * GRAVITY_M_S2 * d50_m * (s_rel - 1.0) / w**2


def pack_params(params: PlantParams) -> np.ndarray:
    """Constant vector ``P`` of the compiled physics, from the parameter set."""
    v, so = params.vessel, params.soil
    pl, sw, la, cu, lp, mp = v.pipeline, v.swing, v.ladder, v.cutter, v.ladder_pump, v.main_pump
    s_rel = so.solids_density_t_m3 / so.water_density_t_m3
    a_dis = math.pi / 4.0 * pl.discharge_diameter_m**2
    a_suc = math.pi / 4.0 * pl.suction_diameter_m**2
    n1, n2 = pl.cells_to_densitometer, pl.cells_in_line
    dis_to_dens = max(pl.densitometer_distance_m - pl.suction_length_m, 1.0)
    vol_seg1 = a_suc * pl.suction_length_m + a_dis * dis_to_dens
    rest = max(pl.discharge_length_m - dis_to_dens, 1.0)
    sqrt3 = math.sqrt(3.0)
    d = dict(
        G=GRAVITY_M_S2,
        RHO_W=so.water_density_t_m3,
        RHO_S=so.solids_density_t_m3,
        S_REL=s_rel,
        POROSITY=so.porosity,
        CX=drag_coefficient_cx(so.d50_mm * 1e-3, s_rel),
        D_DIS=pl.discharge_diameter_m,
        A_DIS=a_dis,
        L_DIS=pl.discharge_length_m,
        LIFT=pl.delivery_lift_m,
        D_SUC=pl.suction_diameter_m,
        A_SUC=a_suc,
        L_SUC=pl.suction_length_m,
        Z_S=pl.suction_mouth_below_pump_m,
        XI_IN=pl.suction_inlet_loss,
        LAMBDA=pl.friction_factor,
        DURAND_K=pl.durand_k,
        DURAND_MAX=pl.durand_term_max,
        V_CRIT=params.critical_velocity_m_s,
        BED_DEP=pl.bed_deposition_per_s,
        BED_ERO=pl.bed_erosion_per_s,
        BED_ERO_V=pl.bed_erosion_velocity_ratio,
        BED_GAIN=pl.bed_resistance_gain,
        BLOCK_RATIO=pl.blockage_velocity_ratio,
        BLOCK_TIME=pl.blockage_time_s,
        PLUG_KPA=pl.plug_pressure_kpa,
        PLUG_V=pl.plug_velocity_m_s,
        PLUG_TAU=pl.plug_flush_time_s,
        PLUG_CLEAR=pl.plug_clear_level,
        FLUSH_CV=pl.flush_cv,
        V_MIX=pl.mixing_volume_m3,
        CV_CHOKE=pl.cv_choke,
        CHOKE_KNEE=pl.choke_knee_ratio,
        CV_MIX_MAX=pl.cv_mix_max,
        V_MIN=pl.min_velocity_m_s,
        N1=n1,
        N2=n2,
        N_SUC=max(1, min(n1 - 1, round(n1 * a_suc * pl.suction_length_m / vol_seg1))),
        VOL1=vol_seg1 / n1,
        VOL2=a_dis * rest / n2,
        DX1=dis_to_dens / n1,
        DX2=rest / n2,
        SUBSTEPS=pl.substeps,
        L_INERTIA=pl.discharge_length_m + pl.suction_length_m * a_dis / a_suc,
        R_SWING=sw.radius_m,
        ARC_RAD=math.radians(sw.arc_half_angle_deg),
        STEP=sw.step_m,
        STROKE=sw.carriage_stroke_m,
        WINCH_LAG=sw.winch_lag_s,
        ACCEL=sw.acceleration_m_s2,
        DWELL=sw.reversal_dwell_s,
        SP_MAX=sw.max_speed_m_min,
        HEADING0=sw.heading_deg,
        SPUD_E0=sw.spud_easting_m,
        SPUD_N0=sw.spud_northing_m,
        ANTENNA=sw.antenna_from_spud_m,
        PRETENSION=sw.winch_pretension_kn,
        SIDE_FACTOR=sw.side_force_factor,
        DRAG=sw.drag_kn_per_m_min,
        WIRE_RATIO=sw.wire_speed_ratio,
        WINCH_ETA=sw.winch_efficiency,
        WINCH_KV=sw.winch_voltage_kv,
        WINCH_PF=sw.winch_power_factor,
        WINCH_I0=sw.winch_idle_current_a,
        SPUD_BAR0=sw.spud_cylinder_base_bar,
        SPUD_BAR_KN=sw.spud_cylinder_bar_per_kn,
        DEPTH_MEAN=la.depth_mean_m,
        DEPTH_AMP=la.depth_amplitude_m,
        LADDER_LEN=la.length_m,
        HINGE_DEPTH=la.hinge_depth_m,
        LADDER_SPEED=la.winch_speed_m_min / 60.0,
        DEPTH_DEADBAND=la.depth_deadband_m,
        DEADBAND_RELEASE=la.deadband_release_ratio,
        HOIST_SHARE=la.hoist_weight_share,
        LADDER_WEIGHT=la.submerged_weight_kn,
        REACTION=la.reaction_factor,
        LW_ETA=la.winch_efficiency,
        LW_KV=la.winch_voltage_kv,
        LW_PF=la.winch_power_factor,
        LW_I0=la.winch_idle_current_a,
        LW_WIRE=la.winch_wire_ratio,
        C_PRATED=cu.rated_power_kw,
        C_P0=cu.idle_fraction * cu.rated_power_kw,
        C_ETA=cu.cutting_efficiency,
        C_RPM=cu.speed_rpm,
        C_DROOP=cu.speed_droop,
        C_KV=cu.motor_voltage_kv,
        C_PF=cu.power_factor,
        C_ETAM=cu.motor_efficiency,
        C_RIPPLE=cu.torque_ripple,
        C_IRATED=cu.rated_power_kw / (sqrt3 * cu.motor_voltage_kv * cu.power_factor * cu.motor_efficiency),
        C_ROOM=cu.motor_room_above_air_degc,
        C_WIND_RISE=cu.winding_rise_degc,
        C_WIND_TAU=cu.winding_time_s,
        C_GEAR_RISE=cu.gearbox_rise_degc,
        C_GEAR_TAU=cu.gearbox_time_s,
        C_BEAR_RISE=cu.bearing_rise_degc,
        C_BEAR_TAU=cu.bearing_time_s,
        LP_H0=lp.shutoff_head_m,
        LP_K=lp.head_coeff_s2_m5,
        LP_RPM=lp.speed_rpm,
        LP_SLIP=lp.speed_slip,
        LP_ETA=lp.efficiency,
        LP_FS_SLOPE=lp.solids_factor_slope,
        LP_FS_MIN=lp.solids_factor_min,
        LP_PRATED=lp.rated_power_kw,
        LP_KV=lp.motor_voltage_kv,
        LP_PF=lp.power_factor,
        LP_ETAM=lp.motor_efficiency,
        LP_IRATED=lp.rated_power_kw / (sqrt3 * lp.motor_voltage_kv * lp.power_factor * lp.motor_efficiency),
        CAV_KPA=lp.cavitation_vacuum_kpa,
        CAV_LOSS=lp.cavitation_head_loss_per_kpa,
        CAV_MIN=lp.cavitation_min_head_share,
        LP_WIND_RISE=lp.winding_rise_degc,
        LP_WIND_TAU=lp.winding_time_s,
        MP_H0=mp.shutoff_head_m,
        MP_K=mp.head_coeff_s2_m5,
        MP_RPM=mp.speed_rpm,
        MP_ETA=mp.efficiency,
        MP_FS_SLOPE=mp.solids_factor_slope,
        MP_FS_MIN=mp.solids_factor_min,
        GEAR=mp.gear_ratio,
        GEAR_ETA=mp.gear_efficiency,
        ENG_PRATED=mp.engine_rated_power_kw,
        ENG_RPM=mp.engine_speed_rpm,
        DROOP=mp.governor_droop,
        ENG_TAU=mp.engine_time_s,
        SFC=mp.fuel_sfc_g_kwh,
        FUEL_RHO=mp.fuel_density_kg_l,
        EXH_BASE=mp.exhaust_base_degc,
        EXH_RISE=mp.exhaust_rise_degc,
        EXH_TAU=mp.exhaust_time_s,
        CHARGE_RISE=mp.charge_air_rise_kpa,
        RISER_LEN=mp.suction_riser_length_m,
        LAYER_MEAN=so.layer_mean_m,
        LAYER_STD=so.layer_std_m,
        LAYER_MIN=so.layer_min_m,
        LAYER_MAX=so.layer_max_m,
        E_MEAN=so.energy_mean_kpa,
        E_STD=so.energy_std_kpa,
        E_MIN=so.energy_min_kpa,
        E_MAX=so.energy_max_kpa,
        SPILL_MIN=so.spill_min,
        SPILL_MAX=so.spill_max,
        SPILL_V=so.spill_speed_m_min,
        FIELD_LEN=so.field_length_m,
        LENS_E=so.lens_energy_kpa,
        DENS_TAU=params.sensors.densitometer_lag_s,
    )
    missing = [m.name for m in P if m.name not in d]
    extra = [k for k in d if k not in P.__members__]
    if missing or extra:  # pragma: no cover - a programming error
        raise RuntimeError(f"pack_params: missing {missing}, extra {extra}")
    vec = np.empty(len(P))
    for m in P:
        vec[m] = float(d[m.name])
    return vec
