"""The parameter set of the embedded dredger: vessel, soil, operator, sensors.

Every number the plant uses lives here (docs/plant.md: "every number a config
value"). The dataclasses mirror the ``plant:`` section of ``config.yaml``; each
leaf carries its unit in its name, a description and a sensible range in its
field metadata, from which :func:`plant_schema` builds the JSON schema
(``workflow/schemas/plant.schema.yaml``). :meth:`PlantParams.from_config` reads
a nested dict as in the schema: missing keys take the defaults, unknown keys
and out-of-range values raise ``ValueError`` naming the key.

Sections (top-level keys of ``plant:``):

- ``vessel``: ``pipeline``, ``swing``, ``ladder``, ``cutter``, ``ladder_pump``,
  ``main_pump``, ``alarms``;
- ``soil``: densities, grain, layer-thickness and cutting-energy fields, lenses,
  spillage, debris;
- ``operator``: the human at the controls (target Cv, personality, timing,
  the stops of its own choice);
- ``procedure``: the stops the dredging procedure imposes whoever holds the
  lever (carriage resets, anchor moves);
- ``sensors``: imperfections of the monitoring system (noise, vibration,
  densitometer, quantisation, dropouts, spikes, stuck sensors);
- ``environment``: tide, wind, waves, temperatures, engine-setpoint changes.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from pplc import params as P
from pplc.params import param, section

#: Standard gravity, m/s² (a physical constant, not a vessel parameter).
GRAVITY_M_S2 = 9.81
#: Kinematic viscosity of water, m²/s (for the grain settling velocity).
WATER_VISCOSITY_M2_S = 1.0e-6
#: Ferguson & Church (2004) constants for natural sand grains.
FERGUSON_CHURCH_C1 = 18.0
FERGUSON_CHURCH_C2 = 1.0
#: Logs start here (tz-naive, 1 Hz).
LOG_START = "2024-01-01 00:00:00"
#: Seconds per disturbance-tape chunk: tapes are generated chunk by chunk from
#: (seed, chunk index), so the first hour of a 12 h log equals a 1 h log.
TAPE_CHUNK_S = 3600
#: Substream keys of a seed (numpy SeedSequence entropy ``[seed, key, ...]``).
KEY_SOIL, KEY_EXOGENOUS, KEY_SENSORS, KEY_OPERATOR, KEY_START, KEY_PROCEDURE = 1, 2, 3, 4, 5, 6


def _p(default: float | int | bool, lo: float | None, hi: float | None, doc: str):
    """A leaf parameter: default, inclusive range [lo, hi] and description (:func:`pplc.params.param`)."""
    return param(default, doc, minimum=lo, maximum=hi)


def _section(cls, doc: str):
    return section(cls, doc)


# --------------------------------------------------------------------- vessel
@dataclass(frozen=True)
class PipelineParams:
    discharge_diameter_m: float = _p(0.65, 0.2, 1.5, "discharge pipe inner diameter D")
    discharge_length_m: float = _p(2500.0, 100.0, 20000.0, "floating + shore line length")
    delivery_lift_m: float = _p(5.0, -10.0, 50.0, "outlet height above the water line")
    suction_diameter_m: float = _p(0.70, 0.2, 1.5, "suction pipe inner diameter D_s")
    suction_length_m: float = _p(25.0, 2.0, 100.0, "suction pipe length L_s")
    suction_mouth_below_pump_m: float = _p(8.0, 0.0, 30.0, "z_s: suction mouth below pump inlet")
    suction_inlet_loss: float = _p(0.8, 0.0, 10.0, "xi_in: entrance loss coefficient of the suction mouth")
    densitometer_distance_m: float = _p(
        60.0, 10.0, 500.0, "densitometer distance downstream of the suction mouth"
    )
    friction_factor: float = _p(0.011, 0.005, 0.05, "Darcy friction factor lambda for water")
    durand_k: float = _p(81.0, 10.0, 300.0, "K of the Durand heterogeneous-slurry term")
    durand_term_max: float = _p(6.0, 1.0, 50.0, "cap of K Cv psi^-1.5 (Durand is not valid far below V_c)")
    critical_velocity_fl: float = _p(0.85, 0.3, 2.0, "F_L of V_c = F_L sqrt(2 g D (s-1))")
    bed_deposition_per_s: float = _p(0.004, 0.0, 1.0, "fraction of line solids settling per s at V = 0")
    bed_erosion_per_s: float = _p(
        0.02, 0.0, 1.0, "fraction of the bed eroded per s at twice the erosion velocity"
    )
    bed_erosion_velocity_ratio: float = _p(0.35, 0.05, 1.0, "a bed erodes above this fraction of V_c")
    bed_resistance_gain: float = _p(12.0, 0.0, 200.0, "friction multiplier per unit bed area fraction")
    blockage_velocity_ratio: float = _p(0.7, 0.1, 1.0, "the line blocks below this fraction of V_c ...")
    blockage_time_s: float = _p(60.0, 1.0, 3600.0, "... held for this long")
    plug_pressure_kpa: float = _p(2500.0, 100.0, 20000.0, "resistance of a blocked line (plug)")
    plug_velocity_m_s: float = _p(0.3, 0.01, 2.0, "velocity scale of the plug resistance")
    plug_flush_time_s: float = _p(150.0, 1.0, 3600.0, "time constant of flushing the plug (swing stopped)")
    plug_clear_level: float = _p(0.02, 0.0, 1.0, "the blockage is over when the plug has flushed below this")
    flush_cv: float = _p(0.02, 0.0, 0.2, "suction Cv below which the line counts as flushing")
    mixing_volume_m3: float = _p(14.0, 1.0, 100.0, "mixing zone at the cutter (lag = volume / flow)")
    cv_choke: float = _p(0.35, 0.1, 0.6, "Cv cap at the suction (choking)")
    cv_mix_max: float = _p(0.5, 0.1, 0.6, "highest Cv the mixing zone holds; the rest spills")
    choke_knee_ratio: float = _p(0.8, 0.1, 1.0, "the choking cap starts bending at this share of cv_choke")
    min_velocity_m_s: float = _p(0.05, 0.0, 1.0, "numerical floor of the line velocity")
    cells_to_densitometer: int = _p(12, 2, 200, "slug cells between suction mouth and densitometer")
    cells_in_line: int = _p(48, 4, 1000, "slug cells in the rest of the discharge line")
    substeps: int = _p(10, 1, 100, "physics sub-steps per 1 s step")


@dataclass(frozen=True)
class SwingParams:
    radius_m: float = _p(60.0, 10.0, 200.0, "swing radius, spud to cutter")
    arc_half_angle_deg: float = _p(35.0, 5.0, 80.0, "swing arc is +/- this angle")
    step_m: float = _p(1.5, 0.2, 5.0, "advance per swing (step)")
    carriage_stroke_m: float = _p(4.5, 1.0, 12.0, "spud-carriage stroke; reset when full")
    winch_lag_s: float = _p(3.0, 0.1, 30.0, "first-order lag of the winches on the setpoint")
    acceleration_m_s2: float = _p(0.03, 0.001, 1.0, "acceleration limit at the cutter")
    reversal_dwell_s: float = _p(6.0, 0.0, 60.0, "stand-still at the arc end while stepping and reversing")
    start_angle_share: float = _p(0.8, 0.0, 1.0, "a run starts within this share of the arc")
    max_speed_m_min: float = _p(25.0, 1.0, 60.0, "highest swing-speed setpoint")
    heading_deg: float = _p(90.0, 0.0, 360.0, "dredging direction (heading at zero swing angle)")
    spud_easting_m: float = _p(500000.0, 0.0, 1.0e6, "UTM easting of the spud at the start")
    spud_northing_m: float = _p(5760000.0, 0.0, 1.0e7, "UTM northing of the spud at the start")
    antenna_from_spud_m: float = _p(45.0, 0.0, 200.0, "GPS antenna distance from the spud")
    winch_pretension_kn: float = _p(60.0, 0.0, 1000.0, "wire pretension of both swing winches")
    side_force_factor: float = _p(0.08, 0.0, 2.0, "swing force per (E_sp x step x layer), kN/(kPa m2)")
    drag_kn_per_m_min: float = _p(2.0, 0.0, 50.0, "hull drag of the swing, kN per m/min")
    wire_speed_ratio: float = _p(0.9, 0.1, 2.0, "winch wire speed per cutter swing speed")
    winch_efficiency: float = _p(0.85, 0.3, 1.0, "winch drive efficiency")
    winch_voltage_kv: float = _p(0.69, 0.2, 11.0, "winch motor voltage")
    winch_power_factor: float = _p(0.85, 0.3, 1.0, "winch motor cos phi")
    winch_idle_current_a: float = _p(25.0, 0.0, 500.0, "winch current at stand-still")
    spud_cylinder_base_bar: float = _p(40.0, 0.0, 400.0, "carriage cylinder pressure without cutting")
    spud_cylinder_bar_per_kn: float = _p(0.25, 0.0, 5.0, "carriage cylinder pressure per kN side force")


@dataclass(frozen=True)
class LadderParams:
    depth_mean_m: float = _p(14.0, 2.0, 40.0, "mean dredging depth below datum")
    depth_amplitude_m: float = _p(1.0, 0.0, 10.0, "amplitude of the bank profile")
    profile_length_m: float = _p(
        40.0, 1.0, 1000.0, "correlation length of the bank profile along the advance"
    )
    length_m: float = _p(40.0, 5.0, 100.0, "ladder length, hinge to cutter")
    hinge_depth_m: float = _p(2.0, 0.0, 10.0, "hinge depth below the water line")
    winch_speed_m_min: float = _p(2.0, 0.1, 20.0, "ladder hoist speed (depth change)")
    depth_deadband_m: float = _p(0.1, 0.0, 2.0, "depth error tolerated before the ladder moves")
    deadband_release_ratio: float = _p(
        0.25, 0.0, 1.0, "the ladder stops once the depth error is this share of the dead band"
    )
    hoist_weight_share: float = _p(0.5, 0.0, 1.0, "share of the ladder weight on the hoist wire")
    submerged_weight_kn: float = _p(1800.0, 100.0, 20000.0, "submerged ladder weight")
    reaction_factor: float = _p(0.3, 0.0, 2.0, "vertical cutting reaction per unit side force")
    winch_efficiency: float = _p(0.8, 0.3, 1.0, "ladder winch efficiency")
    winch_voltage_kv: float = _p(0.69, 0.2, 11.0, "ladder winch motor voltage")
    winch_power_factor: float = _p(0.85, 0.3, 1.0, "ladder winch cos phi")
    winch_idle_current_a: float = _p(15.0, 0.0, 500.0, "ladder winch holding current")
    winch_wire_ratio: float = _p(4.0, 0.5, 20.0, "wire speed per depth rate (reeving)")


@dataclass(frozen=True)
class CutterParams:
    rated_power_kw: float = _p(1000.0, 50.0, 10000.0, "cutter motor rated power")
    idle_fraction: float = _p(0.15, 0.0, 0.5, "P_0: idle power as a fraction of rated")
    cutting_efficiency: float = _p(0.8, 0.2, 1.0, "eta_c of P_c = P_0 + E_sp Q_cut / eta_c")
    speed_rpm: float = _p(30.0, 5.0, 100.0, "cutter speed at no load")
    speed_droop: float = _p(0.03, 0.0, 0.3, "relative speed drop at rated power")
    motor_voltage_kv: float = _p(3.3, 0.4, 11.0, "motor voltage U")
    power_factor: float = _p(0.86, 0.3, 1.0, "cos phi")
    motor_efficiency: float = _p(0.95, 0.5, 1.0, "eta_m")
    torque_ripple: float = _p(0.03, 0.0, 0.5, "relative torque ripple (std)")
    motor_room_above_air_degc: float = _p(
        12.0, -20.0, 60.0, "motor room temperature above the air temperature"
    )
    winding_rise_degc: float = _p(80.0, 0.0, 200.0, "winding temperature rise at rated current")
    winding_time_s: float = _p(1200.0, 10.0, 20000.0, "winding thermal time constant")
    gearbox_rise_degc: float = _p(35.0, 0.0, 150.0, "gearbox oil rise at rated power")
    gearbox_time_s: float = _p(2400.0, 10.0, 50000.0, "gearbox thermal time constant")
    bearing_rise_degc: float = _p(15.0, 0.0, 150.0, "underwater bearing rise at rated power")
    bearing_time_s: float = _p(900.0, 10.0, 50000.0, "bearing thermal time constant")


@dataclass(frozen=True)
class LadderPumpParams:
    shutoff_head_m: float = _p(38.0, 5.0, 200.0, "H0: water head at zero flow and nominal speed")
    head_coeff_s2_m5: float = _p(4.0, 0.0, 100.0, "k of H = (n/n0)^2 H0 - k Q^2")
    speed_rpm: float = _p(400.0, 50.0, 2000.0, "n0: nominal speed")
    speed_slip: float = _p(0.01, 0.0, 0.1, "relative speed drop at rated power")
    efficiency: float = _p(0.735, 0.3, 1.0, "pump efficiency eta")
    solids_factor_slope: float = _p(0.5, 0.0, 2.0, "head derating per unit Cv")
    solids_factor_min: float = _p(0.85, 0.5, 1.0, "lowest solids head factor")
    rated_power_kw: float = _p(1000.0, 50.0, 10000.0, "motor rated power")
    motor_voltage_kv: float = _p(3.3, 0.4, 11.0, "motor voltage U")
    power_factor: float = _p(0.86, 0.3, 1.0, "cos phi")
    motor_efficiency: float = _p(0.95, 0.5, 1.0, "eta_m")
    cavitation_vacuum_kpa: float = _p(80.0, 20.0, 100.0, "vacuum above which the pump cavitates")
    cavitation_head_loss_per_kpa: float = _p(0.05, 0.0, 1.0, "relative head lost per kPa above that")
    cavitation_min_head_share: float = _p(0.2, 0.0, 1.0, "head left at worst when cavitating")
    winding_rise_degc: float = _p(60.0, 0.0, 200.0, "winding rise at rated current")
    winding_time_s: float = _p(1500.0, 10.0, 20000.0, "winding thermal time constant")


@dataclass(frozen=True)
class MainPumpParams:
    shutoff_head_m: float = _p(89.0, 5.0, 300.0, "H0: water head at zero flow and nominal speed")
    head_coeff_s2_m5: float = _p(10.0, 0.0, 200.0, "k of H = (n/n0)^2 H0 - k Q^2")
    speed_rpm: float = _p(300.0, 50.0, 2000.0, "n0: nominal pump speed")
    efficiency: float = _p(0.84, 0.3, 1.0, "pump efficiency eta")
    solids_factor_slope: float = _p(0.5, 0.0, 2.0, "head derating per unit Cv")
    solids_factor_min: float = _p(0.85, 0.5, 1.0, "lowest solids head factor")
    gear_ratio: float = _p(3.333, 1.0, 20.0, "engine speed per pump speed")
    gear_efficiency: float = _p(0.97, 0.5, 1.0, "gearbox efficiency")
    engine_rated_power_kw: float = _p(2600.0, 100.0, 20000.0, "diesel rated power")
    engine_speed_rpm: float = _p(1000.0, 100.0, 3000.0, "engine nominal speed")
    governor_droop: float = _p(0.04, 0.0, 0.2, "relative speed drop at rated load")
    engine_time_s: float = _p(3.0, 0.1, 60.0, "engine speed time constant")
    fuel_sfc_g_kwh: float = _p(205.0, 100.0, 400.0, "specific fuel consumption")
    fuel_density_kg_l: float = _p(0.85, 0.7, 1.0, "fuel density")
    exhaust_base_degc: float = _p(120.0, 0.0, 400.0, "exhaust temperature above air at zero load")
    exhaust_rise_degc: float = _p(280.0, 0.0, 600.0, "exhaust temperature rise at rated load")
    exhaust_time_s: float = _p(60.0, 1.0, 3600.0, "exhaust thermal time constant")
    charge_air_rise_kpa: float = _p(260.0, 0.0, 600.0, "charge-air pressure at rated load")
    suction_riser_length_m: float = _p(35.0, 0.0, 200.0, "pipe from ladder pump to main pump")


@dataclass(frozen=True)
class AlarmParams:
    density_high_t_m3: float = _p(1.45, 1.05, 2.0, "density alarm, t/m3 (Cv about 26 %)")
    cutter_current_high_a: float = _p(170.0, 10.0, 2000.0, "cutter motor current alarm")
    pump_current_high_a: float = _p(180.0, 10.0, 2000.0, "underwater-pump motor current alarm")
    vacuum_high_kpa: float = _p(65.0, 10.0, 100.0, "suction vacuum alarm")
    velocity_low_ratio: float = _p(1.1, 0.5, 2.0, "velocity alarm below this multiple of V_c")


@dataclass(frozen=True)
class VesselParams:
    pipeline: PipelineParams = _section(PipelineParams, "suction and discharge line, slurry transport")
    swing: SwingParams = _section(SwingParams, "swing geometry and winches, spud carriage, position")
    ladder: LadderParams = _section(LadderParams, "ladder, bank profile, ladder winch")
    cutter: CutterParams = _section(CutterParams, "cutter head and its motor")
    ladder_pump: LadderPumpParams = _section(LadderPumpParams, "underwater (ladder) pump, 3.3 kV motor")
    main_pump: MainPumpParams = _section(MainPumpParams, "diesel-driven main pump")
    alarms: AlarmParams = _section(AlarmParams, "alarm limits of the five safety concerns")


# ----------------------------------------------------------------------- soil
@dataclass(frozen=True)
class SoilParams:
    water_density_t_m3: float = _p(1.025, 0.99, 1.1, "rho_w")
    solids_density_t_m3: float = _p(2.65, 1.5, 3.5, "rho_s")
    porosity: float = _p(0.40, 0.1, 0.8, "in-situ porosity n")
    d50_mm: float = _p(0.2, 0.01, 20.0, "median grain size")
    layer_mean_m: float = _p(1.5, 0.1, 5.0, "mean layer thickness h_layer")
    layer_std_m: float = _p(0.25, 0.0, 2.0, "std of the layer-thickness field")
    layer_min_m: float = _p(0.8, 0.05, 5.0, "thinnest layer")
    layer_max_m: float = _p(2.0, 0.1, 8.0, "thickest layer")
    energy_mean_kpa: float = _p(440.0, 10.0, 5000.0, "mean specific cutting energy E_sp")
    energy_std_kpa: float = _p(160.0, 0.0, 2000.0, "std of the E_sp field")
    energy_min_kpa: float = _p(200.0, 1.0, 5000.0, "lowest E_sp")
    energy_max_kpa: float = _p(1200.0, 10.0, 5000.0, "highest E_sp outside lenses")
    lenses_per_100m: float = _p(0.45, 0.0, 100.0, "hard clay lenses per 100 m of advance")
    lens_energy_kpa: float = _p(1800.0, 10.0, 10000.0, "peak E_sp of a lens")
    lens_length_m: float = _p(6.0, 0.1, 100.0, "lens radius along the advance")
    lens_width_deg: float = _p(8.0, 0.1, 90.0, "lens radius along the swing arc")
    lens_size_spread: float = _p(0.4, 0.0, 0.9, "lens radii vary by +/- this share")
    angle_correlation_deg: float = _p(
        10.0, 0.5, 180.0, "correlation length of the fields over the swing angle"
    )
    advance_correlation_m: float = _p(12.0, 0.5, 1000.0, "correlation length of the fields over the advance")
    field_modes: int = _p(24, 4, 512, "random Fourier modes per field")
    field_length_m: float = _p(
        3000.0, 100.0, 100000.0, "advance over which lenses are laid out (then repeat)"
    )
    spill_min: float = _p(0.05, 0.0, 0.9, "spillage at very low swing speed")
    spill_max: float = _p(0.30, 0.0, 0.95, "spillage at very high swing speed")
    spill_speed_m_min: float = _p(25.0, 1.0, 100.0, "swing speed (at rated cutter rpm) of the spillage rise")
    debris_per_hour: float = _p(1.5, 0.0, 60.0, "debris/clay balls clogging the suction mouth, per hour")
    debris_inlet_loss: float = _p(1.2, 0.0, 20.0, "mean extra inlet loss coefficient of a clog")
    debris_decay_s: float = _p(60.0, 1.0, 3600.0, "time constant of a clog clearing")
    debris_large_share: float = _p(0.12, 0.0, 1.0, "share of clogs that are large (stones, clay balls)")
    debris_large_inlet_loss: float = _p(7.0, 0.0, 50.0, "mean extra inlet loss of a large clog")
    debris_large_spread: float = _p(0.4, 0.0, 0.9, "large clogs vary by +/- this share")


# ------------------------------------------------------------------- operator
@dataclass(frozen=True)
class OperatorParams:
    target_cv_pct: float = _p(18.0, 1.0, 35.0, "concentration the operator aims for")
    cv_band_pct: float = _p(0.5, 0.0, 10.0, "dead band around the target")
    aggressiveness: float = _p(0.5, 0.0, 1.0, "mean personality: 0 careful, 1 aggressive")
    attention: float = _p(0.7, 0.0, 1.0, "mean personality: 0 distracted, 1 attentive")
    personality_spread: float = _p(0.1, 0.0, 0.5, "std of the seeded personality around the means")
    warn_scale_careful: float = _p(
        1.5, 0.0, 5.0, "warning margins are multiplied by this at aggressiveness 0 ..."
    )
    warn_scale_aggressive: float = _p(0.5, 0.0, 5.0, "... and by this at aggressiveness 1")
    max_speed_scale_careful: float = _p(
        0.85, 0.1, 2.0, "max_speed_m_min is multiplied by this at aggressiveness 0 ..."
    )
    max_speed_scale_aggressive: float = _p(1.15, 0.1, 2.0, "... and by this at aggressiveness 1")
    look_scale_distracted: float = _p(
        1.3, 0.1, 5.0, "look intervals are multiplied by this at attention 0 ..."
    )
    look_scale_attentive: float = _p(0.7, 0.1, 5.0, "... and by this at attention 1")
    lapse_scale_distracted: float = _p(1.5, 0.0, 10.0, "lapse rate is multiplied by this at attention 0 ...")
    lapse_scale_attentive: float = _p(0.5, 0.0, 10.0, "... and by this at attention 1")
    look_min_s: float = _p(2.0, 0.5, 60.0, "shortest interval between looks at the displays")
    look_max_s: float = _p(6.0, 0.5, 120.0, "longest interval between looks")
    reaction_min_s: float = _p(3.0, 0.0, 60.0, "shortest reaction delay")
    reaction_max_s: float = _p(10.0, 0.0, 120.0, "longest reaction delay")
    fatigue_per_hour: float = _p(0.04, 0.0, 1.0, "relative lengthening of reactions per hour on shift")
    lapses_per_hour: float = _p(2.0, 0.0, 60.0, "attention lapses per hour at attention 0.5")
    lapse_min_s: float = _p(20.0, 0.0, 600.0, "shortest lapse")
    lapse_max_s: float = _p(60.0, 0.0, 1200.0, "longest lapse")
    slow_min_pct: float = _p(20.0, 0.0, 100.0, "cut near an alarm, aggressive operator")
    slow_max_pct: float = _p(50.0, 0.0, 100.0, "cut near an alarm, careful operator")
    speedup_min_pct: float = _p(5.0, 0.0, 100.0, "nudge up when low and calm, careful operator")
    speedup_max_pct: float = _p(10.0, 0.0, 100.0, "nudge up when low and calm, aggressive operator")
    trim_pct: float = _p(5.0, 0.0, 50.0, "nudge down when above the target band")
    trend_horizon_s: float = _p(12.0, 0.0, 120.0, "how far ahead the operator extrapolates trends")
    trend_window_s: float = _p(10.0, 1.0, 120.0, "the operator judges trends over this window")
    display_smoothing_s: float = _p(
        3.0, 0.0, 60.0, "the operator reads displays as a trend line smoothed over this"
    )
    warn_density_t_m3: float = _p(
        0.015, 0.0, 0.3, "density warning margin below its alarm (at aggressiveness 0.5)"
    )
    warn_cutter_current_a: float = _p(18.0, 0.0, 100.0, "cutter current warning margin")
    warn_pump_current_a: float = _p(3.0, 0.0, 100.0, "pump current warning margin")
    warn_vacuum_kpa: float = _p(4.0, 0.0, 40.0, "vacuum warning margin")
    warn_velocity_m_s: float = _p(0.08, 0.0, 2.0, "velocity warning margin above its alarm")
    calm_factor: float = _p(
        2.0, 1.0, 10.0, "all counts as calm beyond this many warning margins from the alarms"
    )
    calm_after_slow_s: float = _p(30.0, 0.0, 600.0, "no speeding up this long after slowing down")
    # 0.3: every concern then alarms at least once in 12 h on 18 of seeds 0-19 (0.15: on 11), so the
    # logs hold the limits the reward must learn (docs/plant.md, "The operator at the controls")
    push_probability: float = _p(
        0.3, 0.0, 1.0, "chance (at aggressiveness 0.5) that a warning is knowingly ridden out"
    )
    push_min_s: float = _p(10.0, 0.0, 300.0, "shortest ride-out of a warning")
    push_max_s: float = _p(30.0, 0.0, 600.0, "longest ride-out of a warning")
    min_speed_m_min: float = _p(3.0, 0.0, 20.0, "lowest setpoint while dredging")
    max_speed_m_min: float = _p(20.0, 1.0, 60.0, "highest setpoint the operator uses (aggressiveness 0.5)")
    resume_speed_m_min: float = _p(8.0, 0.0, 30.0, "setpoint after a flush (or a stop from standstill)")
    resume_spread: float = _p(0.15, 0.0, 0.9, "resume speeds vary by this share")
    start_speed_min_m_min: float = _p(9.0, 0.0, 60.0, "a run starts swinging between this ...")
    start_speed_max_m_min: float = _p(14.0, 0.0, 60.0, "... and this speed")
    max_pending_nudges: int = _p(2, 1, 10, "nudges the operator has decided but not yet made, at most")
    step_stop_probability: float = _p(
        0.35,
        0.0,
        1.0,
        "chance of the operator's own stepping stop at an arc end (carriage resets are the procedure's)",
    )
    step_stop_min_s: float = _p(60.0, 0.0, 1800.0, "shortest stepping stop")
    step_stop_max_s: float = _p(180.0, 0.0, 3600.0, "longest stepping stop")
    blockage_velocity_ratio: float = _p(0.5, 0.0, 1.0, "displayed velocity / V_c taken as a blockage")
    blockage_detect_s: int = _p(
        5, 1, 600, "seconds of collapsed flow before the operator calls it a blockage"
    )
    flush_velocity_ratio: float = _p(
        1.05,
        0.5,
        3.0,
        "flushing is done when the velocity stays above this multiple of V_c for flush_min_s to flush_max_s",
    )
    flush_min_s: float = _p(180.0, 0.0, 3600.0, "shortest such time")
    flush_max_s: float = _p(420.0, 0.0, 7200.0, "longest such time")


# ------------------------------------------------------------------ procedure
@dataclass(frozen=True)
class ProcedureParams:
    """The stops the dredging procedure imposes, whoever holds the lever (:mod:`pplc.plant.procedure`).

    Drawn from the plant seed only, never from the actions, so every controller
    run from one seed meets the same k-th carriage-reset duration and the same
    anchor-move schedule. A duration of 0 (or no anchor moves) switches a stop off.
    """

    carriage_reset_min_s: float = _p(
        60.0, 0.0, 3600.0, "shortest carriage reset (spuds changed, carriage back), swing held at zero"
    )
    carriage_reset_max_s: float = _p(180.0, 0.0, 3600.0, "longest carriage reset")
    anchor_moves_per_12h: float = _p(1.5, 0.0, 20.0, "anchor moves per 12 h shift (on a seeded schedule)")
    anchor_move_min_s: float = _p(600.0, 0.0, 7200.0, "shortest anchor move, swing held at zero")
    anchor_move_max_s: float = _p(1200.0, 0.0, 7200.0, "longest anchor move")
    anchor_first_min_share: float = _p(
        0.15, 0.0, 1.0, "the first anchor move comes after at least this share of the mean gap"
    )
    anchor_gap_spread: float = _p(0.5, 0.0, 0.99, "gaps between anchor moves vary by +/- this share")


# -------------------------------------------------------------------- sensors
@dataclass(frozen=True)
class SensorParams:
    noise_scale: float = _p(1.0, 0.0, 10.0, "multiplies every channel's white-noise std")
    vibration_share: float = _p(0.35, 0.0, 1.0, "share of the noise that is the common hull vibration")
    vibration_time_s: float = _p(2.0, 0.1, 600.0, "correlation time of the hull vibration")
    densitometer_noise_t_m3: float = _p(0.01, 0.0, 0.1, "gamma densitometer noise std")
    densitometer_lag_s: float = _p(3.0, 0.0, 60.0, "gamma densitometer time constant")
    quantisation: bool = _p(True, None, None, "round each channel to its resolution")
    dropouts_per_channel_hour: float = _p(0.2, 0.0, 60.0, "NaN runs per channel and hour")
    dropout_min_s: int = _p(1, 1, 3600, "shortest dropout")
    dropout_max_s: int = _p(30, 1, 3600, "longest dropout")
    spikes_per_channel_hour: float = _p(0.3, 0.0, 360.0, "single-sample spikes per analog channel and hour")
    spike_min_span: float = _p(0.3, 0.0, 10.0, "smallest spike, in units of the channel's span")
    spike_max_span: float = _p(1.0, 0.0, 10.0, "largest spike, in units of the channel's span")
    stuck_per_hour: float = _p(0.25, 0.0, 60.0, "stuck-sensor episodes per hour (all channels together)")
    stuck_min_s: int = _p(120, 1, 36000, "shortest stuck episode")
    stuck_max_s: int = _p(1200, 1, 36000, "longest stuck episode")


# ---------------------------------------------------------------- environment
@dataclass(frozen=True)
class EnvironmentParams:
    tide_amplitude_m: float = _p(1.0, 0.0, 10.0, "semi-diurnal tide amplitude")
    tide_period_h: float = _p(12.42, 1.0, 48.0, "tide period")
    tide_overtide_ratio: float = _p(0.15, 0.0, 1.0, "quarter-diurnal overtide, share of the tide amplitude")
    wind_mean_m_s: float = _p(6.0, 0.0, 40.0, "mean wind speed")
    wind_std_m_s: float = _p(2.0, 0.0, 20.0, "std of the wind speed")
    wave_height_mean_m: float = _p(0.5, 0.0, 5.0, "mean significant wave height")
    air_temp_mean_degc: float = _p(12.0, -30.0, 45.0, "mean air temperature")
    air_temp_daily_degc: float = _p(4.0, 0.0, 20.0, "daily air temperature amplitude")
    air_temp_peak_hour: float = _p(15.0, 0.0, 24.0, "hour of the daily air temperature maximum")
    air_temp_wander_degc: float = _p(0.5, 0.0, 10.0, "std of the air temperature wander")
    air_temp_wander_time_s: float = _p(1800.0, 1.0, 86400.0, "correlation time of the air temperature wander")
    water_temp_degc: float = _p(11.0, -2.0, 35.0, "water temperature")
    water_temp_daily_share: float = _p(
        0.1, 0.0, 1.0, "daily water temperature amplitude, share of the air one"
    )
    water_temp_wander_degc: float = _p(0.15, 0.0, 5.0, "std of the water temperature wander")
    water_temp_wander_time_s: float = _p(
        7200.0, 1.0, 86400.0, "correlation time of the water temperature wander"
    )
    air_pressure_hpa: float = _p(1013.0, 950.0, 1060.0, "mean air pressure")
    engine_setpoint_changes_per_hour: float = _p(
        0.3, 0.0, 20.0, "main-engine speed setpoint changes per hour"
    )
    engine_setpoint_step_pct: float = _p(1.5, 0.0, 20.0, "std of one engine setpoint change")
    engine_setpoint_range_pct: float = _p(5.0, 0.0, 30.0, "engine setpoint stays within this below rated")


# ----------------------------------------------------------------- top level
@dataclass(frozen=True)
class PlantParams:
    """All parameters of the embedded dredger (the ``plant:`` config section)."""

    vessel: VesselParams = _section(VesselParams, "the dredger's machinery and geometry")
    soil: SoilParams = _section(SoilParams, "the soil being dredged")
    operator: OperatorParams = _section(OperatorParams, "the human operator model")
    procedure: ProcedureParams = _section(
        ProcedureParams, "stops the dredging procedure imposes (carriage resets, anchor moves)"
    )
    sensors: SensorParams = _section(SensorParams, "imperfections of the monitoring system")
    environment: EnvironmentParams = _section(EnvironmentParams, "tide, weather, engine setpoint")

    @classmethod
    def from_config(cls, d: dict | None) -> PlantParams:
        """Build from a nested dict as in ``plant.schema.yaml``.

        Missing keys take the defaults; an unknown key, a wrong type or a value
        out of its range raises :class:`~pplc.io.UserInputError` (a ``ValueError``)
        naming the key (``plant.a.b``).
        """
        return P.parse(cls, d or {}, "plant")

    def to_dict(self) -> dict:
        """Nested plain dict (the inverse of :meth:`from_config`)."""
        return dataclasses.asdict(self)

    # derived quantities used in several places
    @property
    def critical_velocity_m_s(self) -> float:
        """V_c = F_L sqrt(2 g D (s - 1)) (docs/plant.md, deposition)."""
        pl, so = self.vessel.pipeline, self.soil
        s = so.solids_density_t_m3 / so.water_density_t_m3
        return pl.critical_velocity_fl * math.sqrt(2.0 * GRAVITY_M_S2 * pl.discharge_diameter_m * (s - 1.0))

    @property
    def velocity_alarm_m_s(self) -> float:
        """Flow-velocity alarm, ``velocity_low_ratio`` x V_c (about 4.2 m/s)."""
        return self.vessel.alarms.velocity_low_ratio * self.critical_velocity_m_s


def plant_schema() -> dict:
    """JSON schema (draft 2020-12) of the ``plant:`` section, from the dataclasses."""
    schema = P.schema(PlantParams)
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "plant",
        **schema,
    }


SCHEMA_HEADER = """\
# JSON schema (draft 2020-12) of the `plant:` section of config.yaml.
# Generated from the dataclasses in pplc/plant/params.py: regenerate with
#   python -m pplc.plant.params > workflow/schemas/plant.schema.yaml
# (tests/test_plant.py checks that this file and the dataclasses agree).
# Every level rejects unknown keys; every leaf has a type, a range and its default.
"""


def schema_yaml() -> str:
    """The text of ``workflow/schemas/plant.schema.yaml``."""
    import yaml

    return SCHEMA_HEADER + yaml.safe_dump(plant_schema(), sort_keys=False, width=100, allow_unicode=True)


if __name__ == "__main__":  # pragma: no cover
    print(schema_yaml(), end="")
