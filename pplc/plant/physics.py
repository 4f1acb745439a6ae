"""Physics of the cutter suction dredger, in 1 s steps (PLANT.md, "Physics").

Small named functions, each with its units and the PLANT.md equation it
implements, and one step function, :func:`plant_step`, that the log
simulation and the Gymnasium environment both call (one and the same code).
Everything is compiled with numba (``cache=True``).

Units inside: lengths m, time s, velocities m/s, flows m³/s, densities t/m³,
pressures kPa, powers kW, currents A. The pairing of t/m³ with kPa and kW is
exact: ρ[t/m³] g[m/s²] H[m] = kPa, ρ g Q H = kW, E_sp[kPa] Q[m³/s] = kW,
P[kW] / U[kV] = A.

Vectors passed to the compiled code are indexed by the ``IntEnum`` classes
below: ``P`` (constants, packed from :class:`PlantParams` by
:func:`pack_params`), ``S`` (the plant state), ``Y`` (outputs, in channel
units) and ``X`` (exogenous drivers, one row of the disturbance tape per
second). The slug cells of the line are a separate array: cell ``i`` holds the
volumetric concentration of its volume; cells ``0 .. N1-1`` run from the
suction mouth to the densitometer, ``N1 .. N1+N2-1`` through the rest of the
discharge line. The transport is a chain of well-mixed cells advected
upwind, which conserves solids exactly.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
from numba import njit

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
    SPILL REVERSALS CARRIAGE_RESETS CRITICAL_VELOCITY_M_S CAVITATION_FLAG""",
)

#: Exogenous drivers (the first columns of the disturbance tape).
X = _enum("X", "TIDE_M ENGINE_SETPOINT_RPM AIR_TEMP_DEGC WATER_TEMP_DEGC RIPPLE DEBRIS_LOSS VIBRATION")

#: Numerical tolerance: the winch reference snaps to the setpoint within this (m/s).
SPEED_TOL_M_S = 1e-4

#: Numerical settings (not physics): lens influence cut-off (in radii), guard on the
#: cutter speed ratio, largest Courant number of a cell update, smallest free area of a
#: line with a bed, and the equilibrium-velocity search (scan from, step, bisections).
LENS_CUTOFF_RADII = 4.0
MIN_SPEED_RATIO = 0.1
MAX_CELL_COURANT = 0.8
MIN_FREE_AREA = 0.05
EQUILIBRIUM_V_MAX_M_S = 12.0
EQUILIBRIUM_SCAN_M_S = 0.05
EQUILIBRIUM_BISECTIONS = 40

#: Concentrations below this count as clear water (m³/m³).
TINY_CV = 1e-15

#: Fields of the soil arrays: layer thickness, cutting energy, bank profile.
FIELD_LAYER, FIELD_ENERGY, FIELD_PROFILE = 0, 1, 2


# --------------------------------------------------------------- parameters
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


# ------------------------------------------------------------ soil and cut
@njit(cache=True)
def random_field(modes, field, theta_deg, advance_m):
    """Smooth unit-variance random field over (swing angle, advance).

    Sum of random Fourier modes, sqrt(2/M) Σ cos(k_θ θ + k_x x + φ); the
    wavenumbers (drawn with the correlation lengths) and phases come seeded.
    """
    m = modes.shape[1]
    acc = 0.0
    for j in range(m):
        acc += math.cos(modes[field, j, 0] * theta_deg + modes[field, j, 1] * advance_m + modes[field, j, 2])
    return acc * math.sqrt(2.0 / m)


@njit(cache=True)
def layer_thickness_m(pv, modes, theta_deg, advance_m):
    """Layer thickness h_layer (m) at the cutter, clipped to [min, max] (0.8-2.0 m)."""
    h = pv[P.LAYER_MEAN] + pv[P.LAYER_STD] * random_field(modes, FIELD_LAYER, theta_deg, advance_m)
    return min(max(h, pv[P.LAYER_MIN]), pv[P.LAYER_MAX])


@njit(cache=True)
def lens_weight(lenses, field_len_m, theta_deg, advance_m):
    """Largest Gaussian weight (0-1) of a hard clay lens at (θ, x); lenses repeat every field_len_m."""
    x = advance_m % field_len_m
    best = 0.0
    for j in range(lenses.shape[0]):
        dx = x - lenses[j, 1]
        if dx > 0.5 * field_len_m:
            dx -= field_len_m
        elif dx < -0.5 * field_len_m:
            dx += field_len_m
        rx = lenses[j, 3]
        if abs(dx) > LENS_CUTOFF_RADII * rx:
            continue
        dth = (theta_deg - lenses[j, 0]) / lenses[j, 2]
        w = math.exp(-((dx / rx) ** 2) - dth**2)
        if w > best:
            best = w
    return best


@njit(cache=True)
def cutting_energy_kpa(pv, modes, lenses, theta_deg, advance_m):
    """Specific cutting energy E_sp (kPa = kJ/m³): field of 200-1,200 kPa plus clay lenses up to ~1,800."""
    e = pv[P.E_MEAN] + pv[P.E_STD] * random_field(modes, FIELD_ENERGY, theta_deg, advance_m)
    e = min(max(e, pv[P.E_MIN]), pv[P.E_MAX])
    w = lens_weight(lenses, pv[P.FIELD_LEN], theta_deg, advance_m)
    return e + w * max(pv[P.LENS_E] - e, 0.0)


@njit(cache=True)
def bank_depth_m(pv, modes, advance_m):
    """Dredging depth below datum following the bank profile (m)."""
    return pv[P.DEPTH_MEAN] + pv[P.DEPTH_AMP] * random_field(modes, FIELD_PROFILE, 0.0, advance_m)


@njit(cache=True)
def cutting_production_m3_s(swing_speed_m_s, step_m, layer_m):
    """In-situ production Q_cut = v_swing · step · h_layer (m³/s), PLANT.md "Cutting"."""
    return swing_speed_m_s * step_m * layer_m


@njit(cache=True)
def spillage_fraction(swing_speed_m_min, cutter_speed_ratio, spill_min, spill_max, spill_speed_m_min):
    """Spillage (5-30 %), rising with swing speed relative to cutter rpm (ratio n/n0)."""
    r = swing_speed_m_min / max(cutter_speed_ratio, MIN_SPEED_RATIO) / spill_speed_m_min
    return spill_min + (spill_max - spill_min) * (1.0 - math.exp(-r))


@njit(cache=True)
def choked_cv(cv, cv_choke, knee_ratio):
    """Cv leaving the mixing zone, capped smoothly near ``cv_choke`` (0.35, choking) above its knee."""
    knee = knee_ratio * cv_choke
    if cv <= knee:
        return cv
    return knee + (cv_choke - knee) * math.tanh((cv - knee) / (cv_choke - knee))


# ------------------------------------------------------------------ mixture
@njit(cache=True)
def mixture_density_t_m3(cv, rho_w, rho_s):
    """ρ_m = ρ_w + Cv (ρ_s − ρ_w), t/m³."""
    return rho_w + cv * (rho_s - rho_w)


@njit(cache=True)
def weight_concentration(cv, rho_w, rho_s):
    """Cw = Cv ρ_s / ρ_m (fraction)."""
    return cv * rho_s / mixture_density_t_m3(cv, rho_w, rho_s)


@njit(cache=True)
def critical_velocity_m_s(f_l, d_m, s_rel, g):
    """V_c = F_L sqrt(2 g D (s − 1)), m/s (about 3.8 m/s for the default line)."""
    return f_l * math.sqrt(2.0 * g * d_m * (s_rel - 1.0))


# -------------------------------------------------------------- hydraulics
@njit(cache=True)
def water_gradient(v_m_s, d_m, lam, g):
    """Darcy-Weisbach hydraulic gradient of water, i_w = λ V² / (2 g D) (m water per m)."""
    return lam * v_m_s * v_m_s / (2.0 * g * d_m)


@njit(cache=True)
def durand_solids_term(cv, v_m_s, d_m, s_rel, cx, k, term_max, g):
    """Durand's heterogeneous term K Cv ψ^−1.5, ψ = V² √Cx / (g D (s−1)); capped at term_max.

    The mixture gradient is i_m = i_w (1 + this term) (PLANT.md "Line resistance").
    """
    if cv <= 0.0:
        return 0.0
    v = max(v_m_s, 1e-3)
    psi = v * v * math.sqrt(cx) / (g * d_m * (s_rel - 1.0))
    return min(k * cv * psi**-1.5, term_max)


@njit(cache=True)
def pump_water_head_m(q_m3_s, speed_ratio, h0_m, k_s2_m5):
    """Water head H(Q, n) = (n/n0)² H0 − k Q² (affinity laws), m."""
    return speed_ratio * speed_ratio * h0_m - k_s2_m5 * q_m3_s * q_m3_s


@njit(cache=True)
def solids_head_factor(cv, slope, f_min):
    """Solids derating of the pump head, f = max(1 − slope·Cv, f_min) (0.85-1.0)."""
    return max(1.0 - slope * cv, f_min)


@njit(cache=True)
def pump_pressure_kpa(rho_m_t_m3, head_m, solids_factor, g):
    """Mixture pressure rise of a pump, Δp = ρ_m g H f (kPa)."""
    return rho_m_t_m3 * g * head_m * solids_factor


@njit(cache=True)
def shaft_power_kw(rho_m_t_m3, q_m3_s, head_m, eta, g):
    """Pump shaft power P = ρ_m g Q H / η (kW), H the water head."""
    return rho_m_t_m3 * g * q_m3_s * max(head_m, 0.0) / eta


@njit(cache=True)
def motor_current_a(power_kw, voltage_kv, cos_phi, eta_m):
    """Three-phase motor current I = P / (√3 U cosφ η_m) (A)."""
    return max(power_kw, 0.0) / (math.sqrt(3.0) * voltage_kv * cos_phi * eta_m)


@njit(cache=True)
def suction_vacuum_kpa(rho_m, rho_w, z_s_m, xi_in, lam, l_s_m, d_s_m, v_s_m_s, g):
    """Vacuum at the pump inlet, (ρ_m − ρ_w) g z_s + (1 + ξ_in + λ L_s/D_s) ρ_m V_s²/2 (kPa)."""
    return (rho_m - rho_w) * g * z_s_m + (1.0 + xi_in + lam * l_s_m / d_s_m) * rho_m * v_s_m_s * v_s_m_s / 2.0


@njit(cache=True)
def cavitation_factor(vacuum_kpa, cavitation_kpa, loss_per_kpa, min_share):
    """Fraction of the pump head left when the vacuum exceeds the cavitation limit (~80 kPa)."""
    return max(1.0 - loss_per_kpa * max(vacuum_kpa - cavitation_kpa, 0.0), min_share)


@njit(cache=True)
def plug_pressure_kpa(plug, v_m_s, plug_kpa, plug_v_m_s):
    """Resistance of a blocked line, plug · p_plug · tanh(V / v_plug) (kPa)."""
    return plug * plug_kpa * math.tanh(max(v_m_s, 0.0) / plug_v_m_s)


@njit(cache=True)
def cutter_power_kw(p0_kw, e_sp_kpa, q_cut_m3_s, eta_c):
    """Cutter power P_c = P_0 + E_sp Q_cut / η_c (kW), PLANT.md "Cutter power"."""
    return p0_kw + e_sp_kpa * q_cut_m3_s / eta_c


@njit(cache=True)
def first_order_factor(dt_s, tau_s):
    """Exact discrete factor of a first-order lag, 1 − exp(−dt/τ)."""
    return 1.0 - math.exp(-dt_s / max(tau_s, 1e-9))


@njit(cache=True)
def cell_means(cells, pv):
    """Concentrations along the line: suction pipe, riser, densitometer, line mean, outlet."""
    n1 = int(pv[P.N1])
    n_suc = int(pv[P.N_SUC])
    n = cells.shape[0]
    cv_sp = 0.0
    for i in range(n_suc):
        cv_sp += cells[i]
    cv_sp /= n_suc
    cv_r = 0.0
    for i in range(n_suc, n1):
        cv_r += cells[i]
    cv_r /= n1 - n_suc
    s1 = 0.0
    for i in range(n1):
        s1 += cells[i]
    s2 = 0.0
    for i in range(n1, n):
        s2 += cells[i]
    cv_line = (s1 * pv[P.DX1] + s2 * pv[P.DX2]) / (n1 * pv[P.DX1] + (n - n1) * pv[P.DX2])
    return cv_sp, cv_r, cells[n1 - 1], cv_line, cells[n - 1]


@njit(cache=True)
def pressures_kpa(
    pv, v, cv_sp, cv_r, cv_d, cv_line, cv_out, depth_m, bed_frac, plug, xi_extra, n_lp, n_mp, cav
):
    """Pressure balance of the line at discharge velocity v (m/s).

    Returns (dp_ladder, dp_main, H_ladder, H_main, vacuum, riser, friction,
    lift, exit, plug) in kPa (heads in m). PLANT.md "Pumps", "Line
    resistance", "Suction vacuum": pumps in series on the mixture; system =
    suction vacuum + mixture column in the ladder riser + Durand friction over
    the discharge line (raised by a bed) + static lift with the line-mean
    density + exit velocity head + plug of a blocked line.
    """
    g = pv[P.G]
    rw, rs = pv[P.RHO_W], pv[P.RHO_S]
    q = v * pv[P.A_DIS]
    h_l = pump_water_head_m(q, n_lp, pv[P.LP_H0], pv[P.LP_K]) * cav
    h_m = pump_water_head_m(q, n_mp, pv[P.MP_H0], pv[P.MP_K])
    rho_sp = mixture_density_t_m3(cv_sp, rw, rs)
    rho_d = mixture_density_t_m3(cv_d, rw, rs)
    dp_l = pump_pressure_kpa(rho_sp, h_l, solids_head_factor(cv_sp, pv[P.LP_FS_SLOPE], pv[P.LP_FS_MIN]), g)
    dp_m = pump_pressure_kpa(rho_d, h_m, solids_head_factor(cv_d, pv[P.MP_FS_SLOPE], pv[P.MP_FS_MIN]), g)
    v_s = q / pv[P.A_SUC]
    vac = suction_vacuum_kpa(
        rho_sp, rw, pv[P.Z_S], pv[P.XI_IN] + xi_extra, pv[P.LAMBDA], pv[P.L_SUC], pv[P.D_SUC], v_s, g
    )
    pump_depth = max(depth_m - pv[P.Z_S], 0.0)
    riser = (mixture_density_t_m3(cv_r, rw, rs) - rw) * g * pump_depth
    i_w = water_gradient(v, pv[P.D_DIS], pv[P.LAMBDA], g)
    term = durand_solids_term(
        cv_line, v, pv[P.D_DIS], pv[P.S_REL], pv[P.CX], pv[P.DURAND_K], pv[P.DURAND_MAX], g
    )
    friction = rw * g * i_w * (1.0 + term) * (1.0 + pv[P.BED_GAIN] * bed_frac) * pv[P.L_DIS]
    rho_line = mixture_density_t_m3(cv_line, rw, rs)
    lift = rho_line * g * pv[P.LIFT]
    exit_ = mixture_density_t_m3(cv_out, rw, rs) * v * v / 2.0
    plug_dp = plug_pressure_kpa(plug, v, pv[P.PLUG_KPA], pv[P.PLUG_V])
    return dp_l, dp_m, h_l, h_m, vac, riser, friction, lift, exit_, plug_dp


@njit(cache=True)
def flow_acceleration_m_s2(pv, dp_pumps_kpa, dp_system_kpa, cv_line):
    """Line inertia, ρ L dV/dt = Δp_pump − Δp_line (PLANT.md "Flow"), returns dV/dt."""
    rho_line = mixture_density_t_m3(cv_line, pv[P.RHO_W], pv[P.RHO_S])
    return (dp_pumps_kpa - dp_system_kpa) / (rho_line * pv[P.L_INERTIA])


@njit(cache=True)
def advect_cells(cells, pv, q_m3_s, cv_in, dt):
    """Upwind transport through the slug cells; returns the Cv that left the outlet.

    Solids are conserved exactly: Σ V_i ΔC_i = Q dt (C_in − C_out).
    """
    n1 = int(pv[P.N1])
    n = cells.shape[0]
    r1 = q_m3_s * dt / pv[P.VOL1]
    r2 = q_m3_s * dt / pv[P.VOL2]
    splits = int(max(r1, r2) / MAX_CELL_COURANT) + 1
    r1 /= splits
    r2 /= splits
    out = 0.0
    for _ in range(splits):
        out += cells[n - 1]
        for i in range(n - 1, 0, -1):
            r = r1 if i < n1 else r2
            cells[i] += r * (cells[i - 1] - cells[i])
        cells[0] += r1 * (cv_in - cells[0])
    return out / splits


@njit(cache=True)
def bed_fraction(pv, bed_m3, n_cells):
    """Share of the line's cross-section taken by the bed (solids + pores)."""
    vol = (n_cells - pv[P.N1]) * pv[P.VOL2]
    return bed_m3 / ((1.0 - pv[P.POROSITY]) * vol)


@njit(cache=True)
def flush_tiny_cells(cells, pv):
    """Zero concentrations below TINY_CV (no denormals on water); returns the solids removed (m³)."""
    n1 = int(pv[P.N1])
    removed = 0.0
    for i in range(cells.shape[0]):
        if 0.0 < cells[i] < TINY_CV:
            removed += cells[i] * (pv[P.VOL1] if i < n1 else pv[P.VOL2])
            cells[i] = 0.0
    return removed


@njit(cache=True)
def bed_exchange_m3(cells, pv, v_m_s, bed_m3, dt):
    """Bed in the discharge line; returns the new bed volume (m³ solids).

    The flow over a bed of area share β runs at V/(1 − β). Below V_c solids
    settle out of the transported mixture (rate ∝ (1 − V_bed/V_c) Cv); above
    the erosion velocity (a fraction of V_c) the flow picks the bed up again
    (rate ∝ (V_bed/V_e − 1) bed). Solids only move between cells and bed.
    """
    n1 = int(pv[P.N1])
    n = cells.shape[0]
    vc = pv[P.V_CRIT]
    v_bed = v_m_s / max(1.0 - bed_fraction(pv, bed_m3, n), MIN_FREE_AREA)
    if v_bed < vc:
        frac = pv[P.BED_DEP] * (1.0 - v_bed / vc) * dt
        dep = 0.0
        for i in range(n1, n):
            d = cells[i] * frac
            cells[i] -= d
            dep += d
        bed_m3 += dep * pv[P.VOL2]
    ve = pv[P.BED_ERO_V] * vc
    if bed_m3 > 0.0 and v_bed > ve:
        ero = min(bed_m3, pv[P.BED_ERO] * (v_bed / ve - 1.0) * bed_m3 * dt)
        add = ero / ((n - n1) * pv[P.VOL2])
        for i in range(n1, n):
            cells[i] += add
        bed_m3 -= ero
    if bed_m3 < TINY_CV:  # a vanishing bed goes back into the flow
        add = bed_m3 / ((n - n1) * pv[P.VOL2])
        for i in range(n1, n):
            cells[i] += add
        bed_m3 = 0.0
    return bed_m3


@njit(cache=True)
def line_inventory_m3(cells, pv, bed_m3):
    """Solids volume held in the line (cells + bed), m³."""
    n1 = int(pv[P.N1])
    s = 0.0
    for i in range(cells.shape[0]):
        s += cells[i] * (pv[P.VOL1] if i < n1 else pv[P.VOL2])
    return s + bed_m3


@njit(cache=True)
def line_pressure_at_kpa(cells, pv, v, p_start_kpa, x_m, bed_frac):
    """Gauge pressure x m downstream of the main pump: its discharge minus Durand friction so far."""
    n1 = int(pv[P.N1])
    n = cells.shape[0]
    g = pv[P.G]
    i_w = water_gradient(v, pv[P.D_DIS], pv[P.LAMBDA], g)
    p = p_start_kpa
    dist = 0.0
    for i in range(n1, n):
        if dist >= x_m:
            break
        dx = min(pv[P.DX2], x_m - dist)
        term = durand_solids_term(
            cells[i], v, pv[P.D_DIS], pv[P.S_REL], pv[P.CX], pv[P.DURAND_K], pv[P.DURAND_MAX], g
        )
        p -= pv[P.RHO_W] * g * i_w * (1.0 + term) * (1.0 + pv[P.BED_GAIN] * bed_frac) * dx
        dist += dx
    return p


# -------------------------------------------------------------------- swing
@njit(cache=True)
def swing_substep(st, pv, setpoint_m_s, dt):
    """Winches follow the setpoint (lag, acceleration limit); brake, stand, step and reverse at arc ends.

    Returns 1 when the cutter arrived at an arc end in this sub-step (a step is taken).
    """
    st[S.REF] += (setpoint_m_s - st[S.REF]) * min(dt / pv[P.WINCH_LAG], 1.0)
    if abs(st[S.REF] - setpoint_m_s) < SPEED_TOL_M_S:
        st[S.REF] = setpoint_m_s
    if st[S.DWELL] > 0.0:
        st[S.SPEED] = 0.0
        st[S.DWELL] -= dt
        if st[S.DWELL] <= 0.0:
            st[S.DWELL] = 0.0
            st[S.DIR] = -st[S.DIR]
        return 0
    r = pv[P.R_SWING]
    a = pv[P.ACCEL]
    d = st[S.DIR]
    dist = max((pv[P.ARC_RAD] - d * st[S.ANGLE]) * r, 0.0)
    target = min(max(st[S.REF], 0.0), math.sqrt(2.0 * a * dist))
    v = st[S.SPEED] + min(max(target - st[S.SPEED], -a * dt), a * dt)
    v = max(v, 0.0)
    st[S.SPEED] = v
    st[S.ANGLE] += d * v * dt / r
    if d * st[S.ANGLE] >= pv[P.ARC_RAD] - 1e-6 or (dist < 1e-3 and st[S.REF] > 0.0):
        st[S.ANGLE] = d * pv[P.ARC_RAD]
        st[S.SPEED] = 0.0
        st[S.DWELL] = max(pv[P.DWELL], dt)
        st[S.ADVANCE] += pv[P.STEP]
        st[S.CARRIAGE] += pv[P.STEP]
        if st[S.CARRIAGE] > pv[P.STROKE] + 1e-9:
            st[S.CARRIAGE] = pv[P.STEP]
            st[S.CARRIAGE_RESETS] += 1.0
        st[S.REVERSALS] += 1.0
        return 1
    return 0


@njit(cache=True)
def ladder_update(st, pv, depth_set_m, dt):
    """Ladder winch follows the bank profile and tide, rate-limited with a dead band."""
    err = depth_set_m - st[S.DEPTH]
    if abs(err) > pv[P.DEPTH_DEADBAND]:
        st[S.DEPTH_MOVING] = 1.0
    elif abs(err) < pv[P.DEADBAND_RELEASE] * pv[P.DEPTH_DEADBAND]:
        st[S.DEPTH_MOVING] = 0.0
    rate = 0.0
    if st[S.DEPTH_MOVING] > 0.0:
        rate = min(max(err / dt, -pv[P.LADDER_SPEED]), pv[P.LADDER_SPEED])
    st[S.DEPTH] += rate * dt
    st[S.DEPTH_RATE] = rate


# --------------------------------------------------------------------- step
@njit(cache=True)
def plant_step(st, cells, pv, modes, lenses, exo, setpoint_m_min, y):
    """Advance the plant by one second under a swing-speed setpoint (m/min); fill outputs ``y``.

    ``exo`` is this second's row of the disturbance tape (columns ``X``).
    """
    g = pv[P.G]
    rw, rs = pv[P.RHO_W], pv[P.RHO_S]
    n_sub = int(pv[P.SUBSTEPS])
    dt = 1.0 / n_sub
    sp = min(max(setpoint_m_min, 0.0), pv[P.SP_MAX])
    st[S.SETPOINT] = sp
    sp_m_s = sp / 60.0

    # ladder follows the bank profile and the tide (per second)
    depth_set = bank_depth_m(pv, modes, st[S.ADVANCE]) + exo[X.TIDE_M]
    ladder_update(st, pv, depth_set, 1.0)

    # soil at the cutter this second
    theta_deg = math.degrees(st[S.ANGLE])
    h = layer_thickness_m(pv, modes, theta_deg, st[S.ADVANCE])
    e_sp = cutting_energy_kpa(pv, modes, lenses, theta_deg, st[S.ADVANCE])
    n_c_ratio = st[S.CUTTER_RPM] / pv[P.C_RPM]
    n_lp = st[S.LP_RPM] / pv[P.LP_RPM]
    n_mp = st[S.ENGINE_RPM] / pv[P.GEAR] / pv[P.MP_RPM]
    cav = cavitation_factor(st[S.VACUUM], pv[P.CAV_KPA], pv[P.CAV_LOSS], pv[P.CAV_MIN])
    bed_frac = bed_fraction(pv, st[S.BED], cells.shape[0])
    xi_extra = exo[X.DEBRIS_LOSS]

    q_cut_mean = 0.0
    spill_mean = 0.0
    cv_mouth_mean = 0.0
    moving = 0.0
    for _ in range(n_sub):
        if st[S.DWELL] > 0.0:
            moving = 1.0
        swing_substep(st, pv, sp_m_s, dt)
        v_sw = st[S.SPEED]
        q_cut = cutting_production_m3_s(v_sw, pv[P.STEP], h)
        spill = spillage_fraction(v_sw * 60.0, n_c_ratio, pv[P.SPILL_MIN], pv[P.SPILL_MAX], pv[P.SPILL_V])
        qs = (1.0 - pv[P.POROSITY]) * (1.0 - spill) * q_cut
        v = st[S.VEL]
        q = v * pv[P.A_DIS]
        # mixing zone at the suction mouth (lag V_mix / Q, 5-15 s) and choking cap
        cv_mouth = choked_cv(st[S.C_MIX], pv[P.CV_CHOKE], pv[P.CHOKE_KNEE])
        st[S.C_MIX] += dt * (qs - q * cv_mouth) / pv[P.V_MIX]
        st[S.C_MIX] = min(max(st[S.C_MIX], 0.0), pv[P.CV_MIX_MAX])
        if st[S.C_MIX] < TINY_CV:
            st[S.C_MIX] = 0.0
        # slug transport (PLANT.md "Transport delay") and solids accounting
        cv_left = advect_cells(cells, pv, q, cv_mouth, dt)
        st[S.SOLIDS_IN] += q * cv_mouth * dt
        st[S.SOLIDS_OUT] += q * cv_left * dt
        st[S.BED] = bed_exchange_m3(cells, pv, v, st[S.BED], dt)
        # flow (line inertia)
        cv_sp, cv_r, cv_d, cv_line, cv_out = cell_means(cells, pv)
        dp_l, dp_m, h_l, h_m, vac, riser, fric, lift, exit_, plug_dp = pressures_kpa(
            pv,
            v,
            cv_sp,
            cv_r,
            cv_d,
            cv_line,
            cv_out,
            st[S.DEPTH],
            bed_frac,
            st[S.PLUG],
            xi_extra,
            n_lp,
            n_mp,
            cav,
        )
        acc = flow_acceleration_m_s2(pv, dp_l + dp_m, vac + riser + fric + lift + exit_ + plug_dp, cv_line)
        st[S.VEL] = max(v + acc * dt, pv[P.V_MIN])
        q_cut_mean += q_cut
        spill_mean += spill
        cv_mouth_mean += cv_mouth
    q_cut_mean /= n_sub
    st[S.SOLIDS_OUT] += flush_tiny_cells(cells, pv)
    spill_mean /= n_sub
    cv_mouth_mean /= n_sub
    v = st[S.VEL]
    q = v * pv[P.A_DIS]
    st[S.T] += 1.0

    # final pressure state of this second
    cv_sp, cv_r, cv_d, cv_line, cv_out = cell_means(cells, pv)
    bed_frac = bed_fraction(pv, st[S.BED], cells.shape[0])
    dp_l, dp_m, h_l, h_m, vac, riser, fric, lift, exit_, plug_dp = pressures_kpa(
        pv,
        v,
        cv_sp,
        cv_r,
        cv_d,
        cv_line,
        cv_out,
        st[S.DEPTH],
        bed_frac,
        st[S.PLUG],
        xi_extra,
        n_lp,
        n_mp,
        cav,
    )
    st[S.VACUUM] = vac

    # deposition limit and blockage (PLANT.md "Deposition and blockage")
    vc = pv[P.V_CRIT]
    if st[S.BLOCKED] > 0.0:
        if q_cut_mean <= 0.0:  # not cutting: pumping water, the plug is flushed out
            st[S.PLUG] *= 1.0 - first_order_factor(1.0, pv[P.PLUG_TAU])
        if st[S.PLUG] < pv[P.PLUG_CLEAR]:
            st[S.PLUG] = 0.0
            st[S.BLOCKED] = 0.0
            st[S.LOW_V_TIMER] = 0.0
    else:
        if v < pv[P.BLOCK_RATIO] * vc and cv_mouth_mean > pv[P.FLUSH_CV]:  # fed solids settle into a plug
            st[S.LOW_V_TIMER] += 1.0
        else:
            st[S.LOW_V_TIMER] = 0.0
        if st[S.LOW_V_TIMER] >= pv[P.BLOCK_TIME]:
            st[S.BLOCKED] = 1.0
            st[S.PLUG] = 1.0
            st[S.BLOCKAGES] += 1.0

    # machinery: pumps, engine, cutter (per second)
    rho_sp = mixture_density_t_m3(cv_sp, rw, rs)
    rho_d = mixture_density_t_m3(cv_d, rw, rs)
    p_lp = shaft_power_kw(rho_sp, q, h_l, pv[P.LP_ETA], g)
    p_mp = shaft_power_kw(rho_d, q, h_m, pv[P.MP_ETA], g)
    st[S.LP_P] = p_lp
    st[S.MP_P] = p_mp
    st[S.LP_RPM] = pv[P.LP_RPM] * (1.0 - pv[P.LP_SLIP] * p_lp / pv[P.LP_PRATED])
    load = p_mp / pv[P.GEAR_ETA] / pv[P.ENG_PRATED]
    rpm_target = exo[X.ENGINE_SETPOINT_RPM] * (1.0 - pv[P.DROOP] * load)
    st[S.ENGINE_RPM] += (rpm_target - st[S.ENGINE_RPM]) * first_order_factor(1.0, pv[P.ENG_TAU])
    p_c = cutter_power_kw(pv[P.C_P0], e_sp, q_cut_mean, pv[P.C_ETA]) * (1.0 + pv[P.C_RIPPLE] * exo[X.RIPPLE])
    p_c = max(p_c, 0.0)
    st[S.CUTTER_P] = p_c
    st[S.CUTTER_RPM] = pv[P.C_RPM] * (1.0 - pv[P.C_DROOP] * p_c / pv[P.C_PRATED])
    i_c = motor_current_a(p_c, pv[P.C_KV], pv[P.C_PF], pv[P.C_ETAM])
    i_lp = motor_current_a(p_lp, pv[P.LP_KV], pv[P.LP_PF], pv[P.LP_ETAM])

    # swing winches: the hauling side carries the cutting side force and the drag
    v_sw_m_min = st[S.SPEED] * 60.0
    side_kn = pv[P.SIDE_FACTOR] * e_sp * pv[P.STEP] * h if st[S.SPEED] > 0.0 else 0.0
    haul_kn = pv[P.PRETENSION] + side_kn + pv[P.DRAG] * v_sw_m_min
    wire_m_s = st[S.SPEED] * pv[P.WIRE_RATIO]
    p_winch = haul_kn * wire_m_s / pv[P.WINCH_ETA]
    i_haul = pv[P.WINCH_I0] + motor_current_a(p_winch, pv[P.WINCH_KV], pv[P.WINCH_PF], 1.0)
    i_slack = pv[P.WINCH_I0]
    starboard = st[S.DIR] > 0.0

    # ladder winch
    angle_rad = math.asin(min(max((st[S.DEPTH] - pv[P.HINGE_DEPTH]) / pv[P.LADDER_LEN], 0.0), 1.0))
    t_ladder = pv[P.LADDER_WEIGHT] * math.cos(angle_rad) * pv[P.HOIST_SHARE] - pv[P.REACTION] * side_kn
    lw_wire = st[S.DEPTH_RATE] * pv[P.LW_WIRE]
    p_lw = abs(t_ladder * lw_wire) / pv[P.LW_ETA]
    i_lw = pv[P.LW_I0] + motor_current_a(p_lw, pv[P.LW_KV], pv[P.LW_PF], 1.0)

    # thermal lags (air and water temperatures from the tape)
    t_air, t_water = exo[X.AIR_TEMP_DEGC], exo[X.WATER_TEMP_DEGC]
    st[S.T_C_WIND] += (
        t_air + pv[P.C_ROOM] + pv[P.C_WIND_RISE] * (i_c / pv[P.C_IRATED]) ** 2 - st[S.T_C_WIND]
    ) * (first_order_factor(1.0, pv[P.C_WIND_TAU]))
    st[S.T_C_GEAR] += (t_air + pv[P.C_GEAR_RISE] * p_c / pv[P.C_PRATED] - st[S.T_C_GEAR]) * (
        first_order_factor(1.0, pv[P.C_GEAR_TAU])
    )
    st[S.T_C_BEAR] += (t_water + pv[P.C_BEAR_RISE] * p_c / pv[P.C_PRATED] - st[S.T_C_BEAR]) * (
        first_order_factor(1.0, pv[P.C_BEAR_TAU])
    )
    st[S.T_LP_WIND] += (t_water + pv[P.LP_WIND_RISE] * (i_lp / pv[P.LP_IRATED]) ** 2 - st[S.T_LP_WIND]) * (
        first_order_factor(1.0, pv[P.LP_WIND_TAU])
    )
    st[S.T_EXH] += (t_air + pv[P.EXH_BASE] + pv[P.EXH_RISE] * load - st[S.T_EXH]) * (
        first_order_factor(1.0, pv[P.EXH_TAU])
    )

    # densitometer (gamma source, first-order lag) on the true density at its cell
    rho_true = mixture_density_t_m3(cv_d, rw, rs)
    st[S.RHO_MEAS] += (rho_true - st[S.RHO_MEAS]) * first_order_factor(1.0, pv[P.DENS_TAU])
    prod_m3_s = cv_d * q
    st[S.PROD_TOTAL] += prod_m3_s

    # pressures along the line
    pump_depth = max(st[S.DEPTH] - pv[P.Z_S], 0.0)
    p_lp_dis = rw * g * pump_depth - vac + dp_l
    p_mp_in = dp_l - vac - riser
    p_mp_dis = p_mp_in + dp_m

    heading = pv[P.HEADING0] + theta_deg
    spud_e = pv[P.SPUD_E0] + st[S.ADVANCE] * math.sin(math.radians(pv[P.HEADING0]))
    spud_n = pv[P.SPUD_N0] + st[S.ADVANCE] * math.cos(math.radians(pv[P.HEADING0]))

    y[Y.GPS_EASTING_M] = spud_e + pv[P.ANTENNA] * math.sin(math.radians(heading))
    y[Y.GPS_NORTHING_M] = spud_n + pv[P.ANTENNA] * math.cos(math.radians(heading))
    y[Y.HEADING_DEG] = heading % 360.0
    y[Y.SWING_ANGLE_DEG] = math.degrees(st[S.ANGLE])
    y[Y.LADDER_DEPTH_M] = st[S.DEPTH]
    y[Y.LADDER_ANGLE_DEG] = math.degrees(angle_rad)
    y[Y.CARRIAGE_M] = st[S.CARRIAGE]
    y[Y.ADVANCE_M] = st[S.ADVANCE]
    y[Y.SWING_SPEED_M_MIN] = v_sw_m_min
    y[Y.SETPOINT_M_MIN] = sp
    y[Y.SB_TENSION_KN] = haul_kn if starboard else pv[P.PRETENSION]
    y[Y.PS_TENSION_KN] = pv[P.PRETENSION] if starboard else haul_kn
    y[Y.SB_WIRE_M_MIN] = (wire_m_s if starboard else -wire_m_s) * 60.0
    y[Y.PS_WIRE_M_MIN] = (-wire_m_s if starboard else wire_m_s) * 60.0
    y[Y.SB_CURRENT_A] = i_haul if starboard else i_slack
    y[Y.PS_CURRENT_A] = i_slack if starboard else i_haul
    y[Y.LADDER_TENSION_KN] = t_ladder
    y[Y.LADDER_WIRE_M_MIN] = lw_wire * 60.0
    y[Y.LADDER_CURRENT_A] = i_lw
    y[Y.DEPTH_SETPOINT_M] = depth_set
    y[Y.CUTTER_RPM] = st[S.CUTTER_RPM]
    y[Y.CUTTER_TORQUE_KNM] = p_c / (2.0 * math.pi * st[S.CUTTER_RPM] / 60.0)
    y[Y.CUTTER_POWER_KW] = p_c
    y[Y.CUTTER_CURRENT_A] = i_c
    y[Y.CUTTER_WINDING_DEGC] = st[S.T_C_WIND]
    y[Y.CUTTER_GEARBOX_DEGC] = st[S.T_C_GEAR]
    y[Y.CUTTER_BEARING_DEGC] = st[S.T_C_BEAR]
    y[Y.LP_RPM] = st[S.LP_RPM]
    y[Y.LP_POWER_KW] = p_lp
    y[Y.LP_CURRENT_A] = i_lp
    y[Y.VACUUM_KPA] = vac
    y[Y.LP_DISCHARGE_KPA] = p_lp_dis
    y[Y.LP_WINDING_DEGC] = st[S.T_LP_WIND]
    y[Y.MP_RPM] = st[S.ENGINE_RPM] / pv[P.GEAR]
    y[Y.MP_SUCTION_KPA] = p_mp_in
    y[Y.MP_DISCHARGE_KPA] = p_mp_dis
    y[Y.MP_POWER_KW] = p_mp
    y[Y.ENGINE_RPM] = st[S.ENGINE_RPM]
    y[Y.ENGINE_LOAD_PCT] = 100.0 * load
    y[Y.FUEL_L_H] = pv[P.SFC] * load * pv[P.ENG_PRATED] / 1000.0 / pv[P.FUEL_RHO]
    y[Y.EXHAUST_DEGC] = st[S.T_EXH]
    y[Y.CHARGE_AIR_KPA] = pv[P.CHARGE_RISE] * load
    y[Y.FLOW_M3_H] = q * 3600.0
    y[Y.VELOCITY_M_S] = v
    y[Y.DENSITY_T_M3] = st[S.RHO_MEAS]
    y[Y.LINE_P_500_KPA] = line_pressure_at_kpa(cells, pv, v, p_mp_dis, min(500.0, pv[P.L_DIS]), bed_frac)
    y[Y.LINE_P_1000_KPA] = line_pressure_at_kpa(cells, pv, v, p_mp_dis, min(1000.0, pv[P.L_DIS]), bed_frac)
    y[Y.LINE_P_2000_KPA] = line_pressure_at_kpa(cells, pv, v, p_mp_dis, min(2000.0, pv[P.L_DIS]), bed_frac)
    y[Y.ELECTRIC_LOAD_KW] = p_c / pv[P.C_ETAM] + p_lp / pv[P.LP_ETAM] + p_winch + p_lw
    y[Y.SPUD_CYLINDER_BAR] = pv[P.SPUD_BAR0] + pv[P.SPUD_BAR_KN] * side_kn
    y[Y.SWING_DIR_FLAG] = 1.0 if starboard else 0.0
    y[Y.CARRIAGE_MOVING_FLAG] = moving
    y[Y.CV_MOUTH] = cv_mouth_mean
    y[Y.CV_DENS] = cv_d
    y[Y.RHO_DENS] = rho_true
    y[Y.CV_LINE] = cv_line
    y[Y.BED_FRACTION] = bed_frac
    y[Y.PLUG] = st[S.PLUG]
    y[Y.BLOCKED] = st[S.BLOCKED]
    y[Y.BLOCKAGES] = st[S.BLOCKAGES]
    y[Y.SOLIDS_IN_M3] = st[S.SOLIDS_IN]
    y[Y.SOLIDS_OUT_M3] = st[S.SOLIDS_OUT]
    y[Y.INVENTORY_M3] = line_inventory_m3(cells, pv, st[S.BED])
    y[Y.PRODUCTION_M3_H] = prod_m3_s * 3600.0
    y[Y.PRODUCTION_TOTAL_M3] = st[S.PROD_TOTAL]
    y[Y.QCUT_M3_H] = q_cut_mean * 3600.0
    y[Y.LAYER_M] = h
    y[Y.ENERGY_KPA] = e_sp
    y[Y.SPILL] = spill_mean
    y[Y.REVERSALS] = st[S.REVERSALS]
    y[Y.CARRIAGE_RESETS] = st[S.CARRIAGE_RESETS]
    y[Y.CRITICAL_VELOCITY_M_S] = vc
    y[Y.CAVITATION_FLAG] = 1.0 if vac > pv[P.CAV_KPA] else 0.0


# ---------------------------------------------------------- operating point
@njit(cache=True)
def equilibrium_velocity_m_s(pv, cv, depth_m, n_lp, n_mp, xi_extra):
    """Steady discharge velocity with a uniform Cv in the whole line (highest root of Δp_pump = Δp_sys)."""
    v = EQUILIBRIUM_V_MAX_M_S
    step = EQUILIBRIUM_SCAN_M_S
    f_prev = -1.0
    while v > pv[P.V_MIN]:
        dp_l, dp_m, h_l, h_m, vac, riser, fric, lift, exit_, plug_dp = pressures_kpa(
            pv, v, cv, cv, cv, cv, cv, depth_m, 0.0, 0.0, xi_extra, n_lp, n_mp, 1.0
        )
        f = dp_l + dp_m - (vac + riser + fric + lift + exit_)
        if f > 0.0:
            lo, hi = v, v + step
            for _ in range(EQUILIBRIUM_BISECTIONS):
                mid = 0.5 * (lo + hi)
                dp_l, dp_m, h_l, h_m, vac, riser, fric, lift, exit_, plug_dp = pressures_kpa(
                    pv, mid, cv, cv, cv, cv, cv, depth_m, 0.0, 0.0, xi_extra, n_lp, n_mp, 1.0
                )
                if dp_l + dp_m - (vac + riser + fric + lift + exit_) > 0.0:
                    lo = mid
                else:
                    hi = mid
            return 0.5 * (lo + hi)
        f_prev = f
        v -= step
    return pv[P.V_MIN] + 0.0 * f_prev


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
