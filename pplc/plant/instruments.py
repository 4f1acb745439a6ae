"""The dredger's instrument list: every logged channel, where its value comes from.

Each channel is measured from one or two sources, ``value = Σ gain · source +
offset``, where a source is a physics output (``Y``, the excavation) or a
column of the exogenous tape (``X`` drivers, or the channel's own background
process: drift, cycle, wander, sawtooth, steps). A few channels are *derived*
by the densitometer system from the measured density and flow (Cv, Cw,
production), as on a real dredger.

The table is data (the vessel's instrument list): per channel its unit,
subsystem, white-noise std, resolution (quantisation), span (spike size) and,
for background channels, the process that drives it. ``proc`` components:

- ``("const", c)``, ``("ou", mean, std, tau_s)`` (wander), ``("cycle", amp, period_s)``
  (random phase), ``("daily", amp, peak_hour)``, ``("drift", per_hour)``,
  ``("saw", low, high, fall_per_h, rise_per_h)`` (tank levels, compressors),
  ``("steps", std, per_hour, low, high)`` (piecewise constant),
  ``("ref", column, gain)`` and ``("absref", column, gain)`` (another column),
  ``("tide_rate", gain)`` (tidal current), ``("clip", low, high)``, ``("wrap", period)``.

  A string value ``"env.NAME"`` reads ``plant.environment.NAME``.

Roughly a quarter of the channels depend on the excavation (sources ``Y`` that
follow cutting and transport, and the derived ones); position and geometry
follow the swing; the rest run on their own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from pplc.channels import CHANNEL_TABLE_COLUMNS
from pplc.plant.params import PlantParams
from pplc.plant.physics import X, Y

KIND_ANALOG, KIND_SETPOINT, KIND_FLAG, KIND_COUNTER, KIND_DERIVED = 0, 1, 2, 3, 4
SRC_NONE, SRC_Y, SRC_X = -1, 0, 1

HOUR_S = 3600.0


@dataclass(frozen=True)
class Channel:
    name: str
    unit: str
    subsystem: str
    description: str
    terms: tuple = ()  # ((kind "y"|"x", source name, gain), ...) at most two
    offset: float = 0.0
    sigma: float = 0.0  # white-noise std, channel units
    res: float = 0.0  # resolution (quantum), 0 = none
    span: float = 1.0  # typical range, sets spike size
    kind: int = KIND_ANALOG
    proc: tuple = ()  # background process (x-sourced channels with their own column)
    derived: str = ""  # cv, cw, prod, insitu, total
    excavation: bool = False  # depends on the excavation (for documentation and tests)


def _y(
    name, unit, sub, desc, src, sigma, res, span, gain=1.0, offset=0.0, kind=KIND_ANALOG, exc=True, src2=None
):
    terms = (("y", src, gain),) + ((src2,) if src2 else ())
    return Channel(name, unit, sub, desc, terms, offset, sigma, res, span, kind, excavation=exc)


def _x(name, unit, sub, desc, proc, sigma, res, span, kind=KIND_ANALOG):
    return Channel(name, unit, sub, desc, (("x", name, 1.0),), 0.0, sigma, res, span, kind, proc=proc)


def _drv(name, unit, sub, desc, src, sigma, res, span, gain=1.0, offset=0.0, kind=KIND_ANALOG):
    return Channel(name, unit, sub, desc, (("x", src, gain),), offset, sigma, res, span, kind)


def _d(name, unit, sub, desc, derived, res, span, kind=KIND_DERIVED):
    return Channel(name, unit, sub, desc, (), 0.0, 0.0, res, span, kind, derived=derived, excavation=True)


H = HOUR_S

# fmt: off
CHANNELS: tuple[Channel, ...] = (
    # ---------------------------------------------------- position and geometry
    _y("gps_easting_m", "m", "position", "GPS antenna easting (UTM)", Y.GPS_EASTING_M, 0.05, 0.01, 10.0,
        exc=False),
    _y("gps_northing_m", "m", "position", "GPS antenna northing (UTM)", Y.GPS_NORTHING_M, 0.05, 0.01, 10.0,
        exc=False),
    _y("heading_deg", "deg", "position", "gyro heading of the hull", Y.HEADING_DEG, 0.05, 0.1, 20.0,
        exc=False),
    _y("swing_angle_deg", "deg", "position", "swing angle of the ladder from the centre line",
        Y.SWING_ANGLE_DEG, 0.05, 0.1, 20.0, exc=False),
    _y("ladder_depth_m", "m", "position", "cutter depth below the water line", Y.LADDER_DEPTH_M, 0.02, 0.01,
        2.0, exc=False),
    _y("ladder_angle_deg", "deg", "position", "ladder inclination", Y.LADDER_ANGLE_DEG, 0.03, 0.1, 2.0,
        exc=False),
    _y("spud_carriage_position_m", "m", "position", "spud-carriage stroke position", Y.CARRIAGE_M, 0.005,
        0.01, 2.0, exc=False),
    _y("total_advance_m", "m", "position", "advance of the spud since the start of the log", Y.ADVANCE_M,
        0.0, 0.01, 5.0, kind=KIND_COUNTER, exc=False),
    _drv("tide_level_m", "m", "position", "tide gauge above datum", X.TIDE_M.name, 0.01, 0.01, 1.0),
    _x("water_depth_m", "m", "position", "echo sounder under the hull",
        (("const", 15.5), ("ref", X.TIDE_M.name, 1.0), ("ou", 0.0, 0.3, 900.0)), 0.05, 0.01, 2.0),
    _x("roll_deg", "deg", "position", "hull roll", (("ou", 0.2, 0.15, 4.0), ("ou", 0.0, 0.1, 1800.0)), 0.02,
        0.01, 1.0),
    _x("pitch_deg", "deg", "position", "hull trim and pitch", (("ou", -0.3, 0.08, 5.0), ("drift", 0.004)),
        0.02, 0.01, 1.0),
    _x("draft_fore_m", "m", "position", "draft at the bow",
        (("const", 2.85), ("drift", -0.004), ("ou", 0.0, 0.01, 60.0)), 0.005, 0.001, 0.1),
    _x("draft_aft_m", "m", "position", "draft at the stern",
        (("const", 3.05), ("drift", -0.006), ("ou", 0.0, 0.01, 60.0)), 0.005, 0.001, 0.1),
    _x("gps_hdop_ratio", "-", "position", "GPS horizontal dilution of precision",
        (("ou", 0.9, 0.15, 1200.0), ("clip", 0.5, 5.0)), 0.01, 0.1, 0.5),
    _x("gps_antenna_height_m", "m", "position", "GPS antenna height above datum",
        (("const", 14.2), ("ref", X.TIDE_M.name, 1.0), ("ou", 0.0, 0.03, 30.0)), 0.02, 0.01, 0.5),
    # ----------------------------------------------------------- swing winches
    _y("swing_speed_m_min", "m/min", "swing", "swing speed at the cutter", Y.SWING_SPEED_M_MIN, 0.1, 0.1,
        10.0),
    _y("swing_speed_setpoint_m_min", "m/min", "swing", "swing-speed setpoint (operator lever)",
        Y.SETPOINT_M_MIN, 0.0, 0.1, 10.0, kind=KIND_SETPOINT),
    _y("sb_swing_winch_tension_kn", "kN", "swing", "starboard swing winch wire tension", Y.SB_TENSION_KN,
        2.0, 1.0, 150.0),
    _y("ps_swing_winch_tension_kn", "kN", "swing", "port swing winch wire tension", Y.PS_TENSION_KN, 2.0,
        1.0, 150.0),
    _y("sb_swing_winch_speed_m_min", "m/min", "swing", "starboard winch wire speed (+ hauling)",
        Y.SB_WIRE_M_MIN, 0.1, 0.1, 10.0),
    _y("ps_swing_winch_speed_m_min", "m/min", "swing", "port winch wire speed (+ hauling)", Y.PS_WIRE_M_MIN,
        0.1, 0.1, 10.0),
    _y("sb_swing_winch_current_a", "A", "swing", "starboard winch motor current", Y.SB_CURRENT_A, 1.5, 0.1,
        40.0),
    _y("ps_swing_winch_current_a", "A", "swing", "port winch motor current", Y.PS_CURRENT_A, 1.5, 0.1,
        40.0),
    _x("swing_winch_motor_temp_degc", "degC", "swing", "swing winch motor temperature",
        (("ou", 48.0, 2.0, 2400.0),), 0.2, 0.1, 10.0),
    _x("swing_winch_brake_pressure_bar", "bar", "swing", "swing winch brake release pressure",
        (("ou", 95.0, 1.5, 600.0),), 0.3, 0.1, 10.0),
    # ------------------------------------------------------------ ladder winch
    _y("ladder_winch_tension_kn", "kN", "ladder", "ladder hoist wire tension", Y.LADDER_TENSION_KN, 5.0,
        1.0, 200.0),
    _y("ladder_winch_speed_m_min", "m/min", "ladder", "ladder hoist wire speed", Y.LADDER_WIRE_M_MIN, 0.05,
        0.01, 5.0, exc=False),
    _y("ladder_winch_current_a", "A", "ladder", "ladder hoist motor current", Y.LADDER_CURRENT_A, 1.0, 0.1,
        30.0, exc=False),
    _y("ladder_depth_setpoint_m", "m", "ladder", "depth setpoint from the dredging profile",
        Y.DEPTH_SETPOINT_M, 0.0, 0.01, 2.0, kind=KIND_SETPOINT, exc=False),
    _x("ladder_hinge_bearing_temp_degc", "degC", "ladder", "ladder hinge bearing temperature",
        (("ref", X.WATER_TEMP_DEGC.name, 1.0), ("ou", 9.0, 1.0, 3600.0)), 0.2, 0.1, 5.0),
    _x("ladder_winch_oil_temp_degc", "degC", "ladder", "ladder winch gearbox oil",
        (("ou", 41.0, 1.5, 3000.0),), 0.2, 0.1, 5.0),
    # ------------------------------------------------------------------- cutter
    _y("cutter_speed_rpm", "rpm", "cutter", "cutter head speed", Y.CUTTER_RPM, 0.05, 0.1, 3.0),
    _y("cutter_torque_knm", "kNm", "cutter", "cutter shaft torque", Y.CUTTER_TORQUE_KNM, 3.0, 0.1, 150.0),
    _y("cutter_power_kw", "kW", "cutter", "cutter motor power", Y.CUTTER_POWER_KW, 6.0, 1.0, 400.0),
    _y("cutter_motor_current_a", "A", "cutter", "cutter motor current (3.3 kV)", Y.CUTTER_CURRENT_A, 1.5,
        0.1, 80.0),
    _y("cutter_motor_winding_temp_degc", "degC", "cutter", "cutter motor winding temperature",
        Y.CUTTER_WINDING_DEGC, 0.3, 0.1, 10.0),
    _y("cutter_gearbox_oil_temp_degc", "degC", "cutter", "cutter gearbox oil temperature",
        Y.CUTTER_GEARBOX_DEGC, 0.2, 0.1, 10.0),
    _y("cutter_bearing_temp_degc", "degC", "cutter", "underwater cutter bearing temperature",
        Y.CUTTER_BEARING_DEGC, 0.2, 0.1, 10.0),
    _x("cutter_motor_voltage_v", "V", "cutter", "cutter motor supply voltage",
        (("const", 3300.0), ("ou", 0.0, 12.0, 300.0)), 3.0, 1.0, 100.0),
    _x("cutter_gland_water_pressure_kpa", "kPa", "cutter", "cutter shaft gland water pressure",
        (("ou", 420.0, 8.0, 900.0),), 2.0, 1.0, 50.0),
    _x("cutter_lube_oil_pressure_kpa", "kPa", "cutter", "cutter gearbox lube oil pressure",
        (("ou", 310.0, 5.0, 1200.0), ("drift", -0.4)), 1.5, 1.0, 50.0),
    # -------------------------------------------------------------- ladder pump
    _y("ladder_pump_speed_rpm", "rpm", "ladder_pump", "underwater pump speed", Y.LP_RPM, 0.3, 0.1, 5.0),
    _y("ladder_pump_power_kw", "kW", "ladder_pump", "underwater pump motor power", Y.LP_POWER_KW, 5.0, 1.0,
        200.0),
    _y("ladder_pump_motor_current_a", "A", "ladder_pump", "underwater pump motor current (3.3 kV)",
        Y.LP_CURRENT_A, 1.2, 0.1, 50.0),
    _y("suction_vacuum_kpa", "kPa", "ladder_pump", "vacuum at the pump inlet", Y.VACUUM_KPA, 0.8, 0.1,
        30.0),
    _y("ladder_pump_discharge_pressure_kpa", "kPa", "ladder_pump", "underwater pump discharge pressure",
        Y.LP_DISCHARGE_KPA, 3.0, 1.0, 100.0),
    _y("ladder_pump_motor_winding_temp_degc", "degC", "ladder_pump", "underwater pump winding temperature",
        Y.LP_WINDING_DEGC, 0.3, 0.1, 10.0),
    _x("ladder_pump_gland_pressure_kpa", "kPa", "ladder_pump", "underwater pump gland water pressure",
        (("ou", 380.0, 6.0, 900.0),), 2.0, 1.0, 50.0),
    _x("ladder_pump_bearing_temp_degc", "degC", "ladder_pump", "underwater pump bearing temperature",
        (("ref", X.WATER_TEMP_DEGC.name, 1.0), ("ou", 14.0, 1.0, 2400.0)), 0.2, 0.1, 5.0),
    _x("ladder_pump_motor_voltage_v", "V", "ladder_pump", "underwater pump supply voltage",
        (("const", 3300.0), ("ou", 0.0, 12.0, 300.0)), 3.0, 1.0, 100.0),
    _x("ladder_pump_seal_leak_l_h", "l/h", "ladder_pump", "shaft seal leakage",
        (("ou", 1.2, 0.3, 3600.0), ("drift", 0.02), ("clip", 0.0, 20.0)), 0.05, 0.01, 1.0),
    # ------------------------------------------------------- main pump, engine
    _y("main_pump_speed_rpm", "rpm", "main_pump", "main pump speed", Y.MP_RPM, 0.3, 0.1, 10.0),
    _y("main_pump_suction_pressure_kpa", "kPa", "main_pump", "main pump inlet pressure", Y.MP_SUCTION_KPA,
        3.0, 1.0, 100.0),
    _y("main_pump_discharge_pressure_kpa", "kPa", "main_pump", "main pump discharge pressure",
        Y.MP_DISCHARGE_KPA, 5.0, 1.0, 200.0),
    _y("main_pump_power_kw", "kW", "main_pump", "main pump shaft power", Y.MP_POWER_KW, 10.0, 1.0, 400.0),
    _y("main_engine_speed_rpm", "rpm", "main_pump", "main diesel speed", Y.ENGINE_RPM, 1.0, 1.0, 30.0),
    _y("main_engine_load_pct", "%", "main_pump", "main diesel load", Y.ENGINE_LOAD_PCT, 0.5, 0.1, 15.0),
    _y("main_engine_fuel_rate_l_h", "l/h", "main_pump", "main diesel fuel rate", Y.FUEL_L_H, 3.0, 0.1,
        100.0),
    _y("main_engine_exhaust_temp_degc", "degC", "main_pump",
        "main diesel exhaust temperature after turbocharger", Y.EXHAUST_DEGC, 1.5, 1.0, 40.0),
    _y("main_engine_charge_air_pressure_kpa", "kPa", "main_pump", "main diesel charge-air pressure",
        Y.CHARGE_AIR_KPA, 2.0, 1.0, 40.0),
    _x("main_engine_coolant_temp_degc", "degC", "main_pump", "main diesel jacket water temperature",
        (("ou", 82.0, 0.8, 600.0),), 0.2, 0.1, 5.0),
    _x("main_engine_lube_oil_pressure_kpa", "kPa", "main_pump", "main diesel lube oil pressure",
        (("ou", 460.0, 6.0, 1800.0), ("drift", -0.6)), 2.0, 1.0, 50.0),
    _x("main_engine_lube_oil_temp_degc", "degC", "main_pump", "main diesel lube oil temperature",
        (("ou", 68.0, 1.0, 1800.0),), 0.2, 0.1, 5.0),
    _x("main_engine_charge_air_temp_degc", "degC", "main_pump", "main diesel charge-air temperature",
        (("ref", X.AIR_TEMP_DEGC.name, 0.4), ("ou", 38.0, 1.0, 1200.0)), 0.3, 0.1, 5.0),
    _x("main_engine_fuel_pressure_kpa", "kPa", "main_pump", "main diesel fuel supply pressure",
        (("ou", 650.0, 8.0, 300.0),), 3.0, 1.0, 50.0),
    _x("main_engine_jacket_water_pressure_kpa", "kPa", "main_pump", "main diesel jacket water pressure",
        (("ou", 290.0, 4.0, 1200.0),), 1.5, 1.0, 30.0),
    _x("main_pump_gland_pressure_kpa", "kPa", "main_pump", "main pump gland water pressure",
        (("ou", 1450.0, 15.0, 900.0),), 4.0, 1.0, 100.0),
    _x("main_pump_bearing_temp_degc", "degC", "main_pump", "main pump bearing temperature",
        (("ou", 52.0, 1.5, 3600.0), ("drift", 0.15)), 0.2, 0.1, 5.0),
    _x("main_gearbox_oil_temp_degc", "degC", "main_pump", "main pump gearbox oil temperature",
        (("ou", 58.0, 1.2, 3600.0),), 0.2, 0.1, 5.0),
    _x("main_gearbox_oil_pressure_kpa", "kPa", "main_pump", "main pump gearbox oil pressure",
        (("ou", 240.0, 4.0, 1800.0),), 1.5, 1.0, 30.0),
    # -------------------------------------------------------------- production
    _y("flow_rate_m3_h", "m3/h", "production", "mixture flow (electromagnetic flow meter)", Y.FLOW_M3_H,
        30.0, 1.0, 1000.0),
    _y("flow_velocity_m_s", "m/s", "production", "mixture velocity in the discharge pipe", Y.VELOCITY_M_S,
        0.025, 0.01, 1.0),
    _y("mixture_density_t_m3", "t/m3", "production", "mixture density (gamma densitometer)", Y.DENSITY_T_M3,
        -1.0, 0.001, 0.2),
    _d("slurry_cv_pct", "%", "production", "volumetric concentration Cv derived from density", "cv", 0.01,
        10.0),
    _d("slurry_cw_pct", "%", "production", "weight concentration Cw derived from density", "cw", 0.01,
        20.0),
    _d("production_rate_m3_h", "m3/h", "production", "solids production W = Cv A V (eq. 1)", "prod", 0.1,
        500.0),
    _d("insitu_production_m3_h", "m3/h", "production", "in-situ production (solids / (1 - n))", "insitu",
        0.1, 800.0),
    _d("production_total_m3", "m3", "production", "running total of solids production", "total", 0.1, 100.0,
        kind=KIND_COUNTER),
    _y("line_pressure_500m_kpa", "kPa", "production", "discharge line pressure 500 m from the main pump",
        Y.LINE_P_500_KPA, 4.0, 1.0, 150.0),
    _y("line_pressure_1000m_kpa", "kPa", "production", "discharge line pressure 1,000 m from the main pump",
        Y.LINE_P_1000_KPA, 4.0, 1.0, 150.0),
    _y("line_pressure_2000m_kpa", "kPa", "production", "discharge line pressure 2,000 m from the main pump",
        Y.LINE_P_2000_KPA, 3.0, 1.0, 100.0),
    _x("flow_meter_coil_temp_degc", "degC", "production", "flow meter electronics temperature",
        (("ref", X.AIR_TEMP_DEGC.name, 0.6), ("ou", 17.0, 0.5, 1800.0)), 0.1, 0.1, 3.0),
    # ------------------------------------------------------------- power plant
    _y("generator_1_power_kw", "kW", "power", "main generator 1 active power", Y.ELECTRIC_LOAD_KW, 8.0, 1.0,
        300.0, gain=0.5, src2=("x", "gen_share_kw", 1.0)),
    _y("generator_2_power_kw", "kW", "power", "main generator 2 active power", Y.ELECTRIC_LOAD_KW, 8.0, 1.0,
        300.0, gain=0.5, src2=("x", "gen_share_kw", -1.0)),
    _x("main_bus_frequency_hz", "Hz", "power", "3.3 kV bus frequency", (("ou", 50.0, 0.04, 120.0),), 0.005,
        0.01, 0.2),
    _x("main_bus_voltage_v", "V", "power", "3.3 kV bus voltage",
        (("const", 3310.0), ("ou", 0.0, 10.0, 200.0)), 2.0, 1.0, 60.0),
    _x("aux_generator_power_kw", "kW", "power", "harbour/auxiliary generator power (hotel load)",
        (("daily", 25.0, 19.0), ("ou", 160.0, 12.0, 900.0), ("steps", 15.0, 0.5, -40.0, 40.0)), 3.0, 1.0,
        60.0),
    _x("lv_bus_voltage_v", "V", "power", "440 V bus voltage", (("const", 441.0), ("ou", 0.0, 1.5, 300.0)),
        0.4, 0.1, 10.0),
    _x("battery_voltage_v", "V", "power", "24 V emergency battery", (("saw", 25.6, 27.4, 0.6, 4.0),), 0.02,
        0.01, 1.0),
    _x("generator_1_winding_temp_degc", "degC", "power", "generator 1 stator winding temperature",
        (("ou", 88.0, 2.0, 2400.0),), 0.3, 0.1, 10.0),
    _x("generator_2_winding_temp_degc", "degC", "power", "generator 2 stator winding temperature",
        (("ou", 85.0, 2.0, 2400.0),), 0.3, 0.1, 10.0),
    _x("aux_engine_coolant_temp_degc", "degC", "power", "auxiliary diesel coolant temperature",
        (("ou", 79.0, 1.0, 900.0),), 0.2, 0.1, 5.0),
    _x("aux_engine_lube_oil_pressure_kpa", "kPa", "power", "auxiliary diesel lube oil pressure",
        (("ou", 420.0, 5.0, 1800.0),), 2.0, 1.0, 40.0),
    _x("aux_engine_exhaust_temp_degc", "degC", "power", "auxiliary diesel exhaust temperature",
        (("ref", "aux_generator_power_kw", 0.9), ("ou", 240.0, 4.0, 300.0)), 1.0, 1.0, 30.0),
    _x("ups_battery_charge_pct", "%", "power", "UPS battery state of charge",
        (("saw", 88.0, 100.0, 2.0, 12.0),), 0.1, 0.1, 5.0),
    # ---------------------------------------------------- hydraulics, auxiliaries
    _y("spud_carriage_cylinder_pressure_bar", "bar", "hydraulics", "spud-carriage cylinder pressure",
        Y.SPUD_CYLINDER_BAR, 1.0, 0.1, 40.0),
    _x("hydraulic_main_pressure_bar", "bar", "hydraulics", "main hydraulic system pressure",
        (("ou", 205.0, 2.0, 300.0),), 0.5, 0.1, 20.0),
    _x("hydraulic_oil_temp_degc", "degC", "hydraulics", "hydraulic oil temperature",
        (("ou", 44.0, 1.5, 3000.0), ("daily", 1.5, 16.0)), 0.2, 0.1, 5.0),
    _x("hydraulic_oil_tank_level_pct", "%", "hydraulics", "hydraulic oil tank level",
        (("const", 78.0), ("drift", -0.05), ("ou", 0.0, 0.3, 120.0)), 0.1, 0.1, 5.0),
    _x("hydraulic_filter_dp_kpa", "kPa", "hydraulics", "hydraulic return filter differential pressure",
        (("const", 60.0), ("drift", 0.5), ("ou", 0.0, 2.0, 600.0)), 0.5, 0.1, 20.0),
    _x("working_spud_hydraulic_pressure_bar", "bar", "hydraulics", "working spud holding pressure",
        (("ou", 120.0, 2.0, 900.0),), 0.5, 0.1, 20.0),
    _x("gland_water_pump_pressure_kpa", "kPa", "hydraulics", "gland water pump discharge pressure",
        (("ou", 1600.0, 15.0, 600.0),), 5.0, 1.0, 100.0),
    _x("gland_water_flow_m3_h", "m3/h", "hydraulics", "gland water flow", (("ou", 42.0, 1.0, 600.0),), 0.3,
        0.1, 5.0),
    _x("cooling_water_inlet_temp_degc", "degC", "hydraulics", "sea-water cooling inlet temperature",
        (("ref", X.WATER_TEMP_DEGC.name, 1.0), ("ou", 0.3, 0.1, 600.0)), 0.1, 0.1, 2.0),
    _x("cooling_water_outlet_temp_degc", "degC", "hydraulics", "sea-water cooling outlet temperature",
        (("ref", X.WATER_TEMP_DEGC.name, 1.0), ("ou", 9.0, 0.8, 1200.0)), 0.1, 0.1, 3.0),
    _x("compressed_air_pressure_bar", "bar", "hydraulics", "working air receiver pressure",
        (("saw", 6.5, 8.0, 4.0, 30.0),), 0.02, 0.01, 1.0),
    _x("fuel_day_tank_level_pct", "%", "hydraulics", "fuel day tank level",
        (("saw", 35.0, 92.0, 9.0, 120.0),), 0.2, 0.1, 20.0),
    _x("fresh_water_tank_level_pct", "%", "hydraulics", "fresh water tank level",
        (("const", 64.0), ("drift", -0.6), ("ou", 0.0, 0.2, 300.0)), 0.1, 0.1, 5.0),
    _x("bilge_level_pct", "%", "hydraulics", "engine-room bilge level", (("saw", 5.0, 40.0, 6.0, 300.0),),
        0.3, 0.1, 10.0),
    _x("sewage_tank_level_pct", "%", "hydraulics", "sewage tank level", (("saw", 10.0, 85.0, 2.5, 90.0),),
        0.2, 0.1, 10.0),
    _x("fire_main_pressure_bar", "bar", "hydraulics", "fire main pressure", (("ou", 9.5, 0.1, 900.0),),
        0.03, 0.01, 1.0),
    _x("engine_room_temp_degc", "degC", "hydraulics", "engine room air temperature",
        (("ref", X.AIR_TEMP_DEGC.name, 0.5), ("ou", 24.0, 1.0, 1800.0)), 0.1, 0.1, 3.0),
    _x("control_room_temp_degc", "degC", "hydraulics", "control room air temperature",
        (("ou", 21.5, 0.4, 3600.0), ("daily", 0.6, 15.0)), 0.05, 0.1, 2.0),
    _x("hydraulic_pump_2_pressure_bar", "bar", "hydraulics", "auxiliary hydraulic pump pressure",
        (("ou", 160.0, 2.5, 600.0), ("steps", 8.0, 0.4, -15.0, 15.0)), 0.5, 0.1, 20.0),
    _x("lube_oil_separator_temp_degc", "degC", "hydraulics", "lube oil separator temperature",
        (("ou", 90.0, 1.0, 900.0), ("cycle", 1.5, 5400.0)), 0.2, 0.1, 5.0),
    _x("fuel_separator_temp_degc", "degC", "hydraulics", "fuel separator temperature",
        (("ou", 45.0, 1.2, 900.0),), 0.2, 0.1, 5.0),
    _x("hvac_supply_air_temp_degc", "degC", "hydraulics", "accommodation supply air temperature",
        (("ou", 18.0, 0.5, 600.0), ("cycle", 0.8, 1200.0)), 0.1, 0.1, 3.0),
    _x("sea_chest_pressure_kpa", "kPa", "hydraulics", "sea chest pressure",
        (("ref", X.TIDE_M.name, 2.0), ("ou", 28.0, 0.8, 300.0)), 0.3, 0.1, 5.0),
    _x("ballast_tank_level_pct", "%", "hydraulics", "fore-peak ballast tank level",
        (("steps", 6.0, 0.2, -20.0, 20.0), ("const", 55.0), ("ou", 0.0, 0.2, 600.0)), 0.1, 0.1, 10.0),
    # ------------------------------------------------------------- environment
    _x("wind_speed_m_s", "m/s", "environment", "anemometer wind speed",
        (("ou", "env.wind_mean_m_s", "env.wind_std_m_s", 900.0), ("ou", 0.0, 0.8, 5.0), ("clip", 0.0, 60.0)),
        0.2, 0.1, 5.0),
    _x("wind_direction_deg", "deg", "environment", "wind direction (from)",
        (("ou", 230.0, 25.0, 3600.0), ("ou", 0.0, 6.0, 20.0), ("wrap", 360.0)), 2.0, 1.0, 60.0),
    _x("wave_height_m", "m", "environment", "significant wave height",
        (("ou", "env.wave_height_mean_m", 0.12, 1800.0), ("ref", "wind_speed_m_s", 0.02),
         ("clip", 0.05, 10.0)),
        0.02, 0.01, 0.5),
    _x("wave_period_s", "s", "environment", "mean wave period",
        (("ou", 4.5, 0.4, 1800.0), ("clip", 1.5, 20.0)), 0.05, 0.1, 1.0),
    _drv("air_temp_degc", "degC", "environment", "air temperature", X.AIR_TEMP_DEGC.name, 0.05, 0.1, 3.0),
    _drv("water_temp_degc", "degC", "environment", "water temperature", X.WATER_TEMP_DEGC.name, 0.03, 0.1,
        1.0),
    _x("air_pressure_hpa", "hPa", "environment", "barometric pressure",
        (("ou", "env.air_pressure_hpa", 3.0, 6 * H),), 0.1, 0.1, 5.0),
    _x("relative_humidity_pct", "%", "environment", "relative humidity",
        (("ref", X.AIR_TEMP_DEGC.name, -2.5), ("ou", 105.0, 3.0, 1800.0), ("clip", 20.0, 100.0)), 0.5, 0.1,
        10.0),
    _x("current_speed_m_s", "m/s", "environment", "tidal current speed",
        (("tide_rate", 0.5), ("ou", 0.1, 0.03, 600.0), ("clip", 0.0, 5.0)), 0.02, 0.01, 0.3),
    _x("current_direction_deg", "deg", "environment", "tidal current direction (towards)",
        (("const", 150.0), ("tide_flip", 180.0), ("ou", 0.0, 8.0, 900.0), ("wrap", 360.0)), 2.0, 1.0, 60.0),
    _x("solar_radiation_w_m2", "W/m2", "environment", "global solar radiation",
        (("const", 200.0), ("daily", 450.0, 13.0), ("ou", 0.0, 40.0, 600.0), ("clip", 0.0, 1200.0)), 3.0,
        1.0, 200.0),
    _x("rain_rate_mm_h", "mm/h", "environment", "rain gauge",
        (("ou", -0.6, 0.8, 1800.0), ("clip", 0.0, 50.0)), 0.02, 0.1, 2.0),
    _x("hull_vibration_mm_s", "mm/s", "environment", "hull vibration velocity (rms)",
        (("absref", X.VIBRATION.name, 0.8), ("ou", 2.5, 0.3, 120.0), ("clip", 0.0, 50.0)), 0.05, 0.01, 2.0),
    # ---------------------------------------------------- status and setpoints
    _y("swing_direction_flag", "-", "status", "swing direction (1 starboard, 0 port)", Y.SWING_DIR_FLAG,
        0.0, 0.0, 1.0, kind=KIND_FLAG, exc=False),
    _y("spud_carriage_moving_flag", "-", "status", "spud carriage pushing (stepping)",
        Y.CARRIAGE_MOVING_FLAG, 0.0, 0.0, 1.0, kind=KIND_FLAG, exc=False),
    _y("carriage_reset_flag", "-", "status", "carriage-reset procedure (spud change), swing held at zero",
        Y.CARRIAGE_RESET_FLAG, 0.0, 0.0, 1.0, kind=KIND_FLAG, exc=False),
    _y("anchor_move_flag", "-", "status", "anchor move in progress, swing held at zero", Y.ANCHOR_MOVE_FLAG,
        0.0, 0.0, 1.0, kind=KIND_FLAG, exc=False),
    _x("cutter_running_flag", "-", "status", "cutter drive running", (("const", 1.0),), 0.0, 0.0, 1.0,
        kind=KIND_FLAG),
    _x("ladder_pump_running_flag", "-", "status", "underwater pump running", (("const", 1.0),), 0.0, 0.0,
        1.0, kind=KIND_FLAG),
    _x("main_pump_running_flag", "-", "status", "main pump running", (("const", 1.0),), 0.0, 0.0, 1.0,
        kind=KIND_FLAG),
    _drv("main_engine_speed_setpoint_rpm", "rpm", "status", "main diesel speed setpoint",
        X.ENGINE_SETPOINT_RPM.name, 0.0, 1.0, 20.0, kind=KIND_SETPOINT),
    _x("cutter_speed_setpoint_rpm", "rpm", "status", "cutter speed setpoint", (("const", 30.0),), 0.0, 0.1,
        3.0, kind=KIND_SETPOINT),
    _x("ladder_pump_speed_setpoint_rpm", "rpm", "status", "underwater pump speed setpoint",
        (("const", 400.0),), 0.0, 1.0, 10.0, kind=KIND_SETPOINT),
    _x("gland_water_pump_running_flag", "-", "status", "gland water pump running", (("const", 1.0),), 0.0,
        0.0, 1.0, kind=KIND_FLAG),
)
# fmt: on


#: Extra exogenous columns that are no channel themselves (used in two-term channels).
EXTRA_EXO: tuple[tuple[str, tuple], ...] = (("gen_share_kw", (("ou", 20.0, 15.0, 1800.0),)),)

CHANNEL_NAMES: tuple[str, ...] = tuple(c.name for c in CHANNELS)
CHANNEL_INDEX: dict[str, int] = {n: i for i, n in enumerate(CHANNEL_NAMES)}

#: Exogenous tape columns: the X drivers, then the background processes.
EXO_PROCS: tuple[tuple[str, tuple], ...] = tuple((c.name, c.proc) for c in CHANNELS if c.proc) + EXTRA_EXO
EXO_COLUMNS: tuple[str, ...] = tuple(m.name for m in X) + tuple(n for n, _ in EXO_PROCS)
EXO_INDEX: dict[str, int] = {n: i for i, n in enumerate(EXO_COLUMNS)}

#: Role and concern of the fixed channels (pplc.channels.SAFETY_CONCERNS).
TARGET_CHANNEL = "slurry_cv_pct"
ACTION_CHANNEL = "swing_speed_setpoint_m_min"
SAFETY_CHANNELS: dict[str, str] = {
    "density": "mixture_density_t_m3",
    "cutter_current": "cutter_motor_current_a",
    "pump_current": "ladder_pump_motor_current_a",
    "vacuum": "suction_vacuum_kpa",
    "velocity": "flow_velocity_m_s",
}
DERIVED_CODES = ("cv", "cw", "prod", "insitu", "total")


def alarm_limits(params: PlantParams) -> dict[str, tuple[float, float]]:
    """(alarm_low, alarm_high) per safety concern, NaN where none (docs/plant.md "Safety limits")."""
    al = params.vessel.alarms
    nan = float("nan")
    return {
        "density": (nan, al.density_high_t_m3),
        "cutter_current": (nan, al.cutter_current_high_a),
        "pump_current": (nan, al.pump_current_high_a),
        "vacuum": (nan, al.vacuum_high_kpa),
        "velocity": (params.velocity_alarm_m_s, nan),
    }


def channel_table(params: PlantParams | None = None) -> pd.DataFrame:
    """The channel table (``channels.csv``): columns ``CHANNEL_TABLE_COLUMNS``, in log order."""
    params = params or PlantParams()
    limits = alarm_limits(params)
    concern_of = {ch: c for c, ch in SAFETY_CHANNELS.items()}
    rows = []
    for c in CHANNELS:
        concern = concern_of.get(c.name, "")
        lo, hi = limits[concern] if concern else (float("nan"), float("nan"))
        role = "target" if c.name == TARGET_CHANNEL else "action" if c.name == ACTION_CHANNEL else ""
        role = "safety" if concern else role
        rows.append((c.name, c.unit, c.subsystem, c.description, lo, hi, role, concern))
    return pd.DataFrame(rows, columns=list(CHANNEL_TABLE_COLUMNS))


def measurement_arrays(params: PlantParams) -> dict[str, np.ndarray]:
    """Per-channel arrays for the compiled measurement kernel (sources, gains, noise, kinds)."""
    n = len(CHANNELS)
    sen = params.sensors
    out = {
        "kind1": np.full(n, SRC_NONE, np.int64),
        "idx1": np.zeros(n, np.int64),
        "gain1": np.zeros(n),
        "kind2": np.full(n, SRC_NONE, np.int64),
        "idx2": np.zeros(n, np.int64),
        "gain2": np.zeros(n),
        "offset": np.zeros(n),
        "sigma": np.zeros(n),
        "res": np.zeros(n),
        "span": np.zeros(n),
        "kind": np.zeros(n, np.int64),
    }
    for i, c in enumerate(CHANNELS):
        for j, (src_kind, src, gain) in enumerate(c.terms):
            k = SRC_Y if src_kind == "y" else SRC_X
            idx = int(src) if src_kind == "y" else EXO_INDEX[src]
            out[f"kind{j + 1}"][i] = k
            out[f"idx{j + 1}"][i] = idx
            out[f"gain{j + 1}"][i] = gain
        out["offset"][i] = c.offset
        sigma = sen.densitometer_noise_t_m3 if c.sigma < 0 else c.sigma * sen.noise_scale
        out["sigma"][i] = sigma
        out["res"][i] = c.res if sen.quantisation else 0.0
        out["span"][i] = c.span
        out["kind"][i] = c.kind
    out["derived"] = np.array(
        [CHANNEL_INDEX["mixture_density_t_m3"], CHANNEL_INDEX["flow_rate_m3_h"]]
        + [CHANNEL_INDEX[next(c.name for c in CHANNELS if c.derived == code)] for code in DERIVED_CODES],
        np.int64,
    )
    return out
