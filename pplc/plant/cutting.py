"""Cutting: in-situ production, spillage, the solids fed to the suction, the cutter drive.

The cutter swings through the bank at ``v_swing`` and cuts a step (advance per
swing) over the layer thickness:

    Q_cut = v_swing · step · h_layer            (m³/s, in-situ volume).

Not all of it reaches the suction mouth: spillage rises with the swing speed
relative to the cutter speed, from ``spill_min`` (5 %) to ``spill_max`` (30 %),

    spill = s_min + (s_max − s_min) (1 − exp(−(v_swing / (n/n0)) / v_spill)),

and of the cut volume only the grains, ``1 − n`` (porosity n), are solids:
the suction is fed ``q_s = (1 − n)(1 − spill) Q_cut``.

Cutter power and current: ``P_c = P_0 + E_sp Q_cut / η_c`` (kW; E_sp in kPa
= kJ/m³), times a torque ripple ``1 + r ξ`` (ξ from the tape); the motor
slows with load, ``n = n0 (1 − droop P_c / P_rated)``; torque ``P_c / ω``;
current ``I = P_c / (√3 U cosφ η_m)``. A hard lens at high swing speed
overloads it. The cutting also pushes sideways on the swing:
``F_side = k_side E_sp · step · h_layer`` (kN) while swinging, felt by the
swing winches, the spud carriage and the ladder (:mod:`pplc.plant.winches`).
"""

from __future__ import annotations

import math

from numba import njit

from pplc.plant.drives import motor_current_a
from pplc.plant.jitcache import stamp_module
from pplc.plant.layout import P, S, Y

#: Numerical setting (not physics): guard on the cutter speed ratio in the spillage law.
MIN_SPEED_RATIO = 0.1


@njit(cache=True)
def cutting_production_m3_s(swing_speed_m_s, step_m, layer_m):
    """In-situ production Q_cut = v_swing · step · h_layer (m³/s), docs/plant.md "Cutting"."""
    return swing_speed_m_s * step_m * layer_m


@njit(cache=True)
def spillage_fraction(swing_speed_m_min, cutter_speed_ratio, spill_min, spill_max, spill_speed_m_min):
    """Spillage (5-30 %), rising with swing speed relative to cutter rpm (ratio n/n0)."""
    r = swing_speed_m_min / max(cutter_speed_ratio, MIN_SPEED_RATIO) / spill_speed_m_min
    return spill_min + (spill_max - spill_min) * (1.0 - math.exp(-r))


@njit(cache=True)
def solids_feed_m3_s(q_cut_m3_s, spill, porosity):
    """Solids fed to the suction mouth, q_s = (1 − n)(1 − spill) Q_cut (m³/s of grains)."""
    return (1.0 - porosity) * (1.0 - spill) * q_cut_m3_s


@njit(cache=True)
def cutter_power_kw(p0_kw, e_sp_kpa, q_cut_m3_s, eta_c):
    """Cutter power P_c = P_0 + E_sp Q_cut / η_c (kW), docs/plant.md "Cutting"."""
    return p0_kw + e_sp_kpa * q_cut_m3_s / eta_c


@njit(cache=True, inline="always")
def side_force_kn(pv, e_sp_kpa, layer_m, swing_speed_m_s):
    """Side force of the cutting on the swing, k_side E_sp · step · h_layer (kN), zero at stand-still."""
    return pv[P.SIDE_FACTOR] * e_sp_kpa * pv[P.STEP] * layer_m if swing_speed_m_s > 0.0 else 0.0


@njit(cache=True, inline="always")
def cutter_second(st, pv, e_sp_kpa, layer_m, q_cut_m3_s, spill, ripple, y):
    """Cutter drive over one second from the mean cut of its sub-steps; returns (power kW, current A).

    Power ``(P_0 + E_sp Q_cut / η_c)(1 + r ξ)`` (not below zero), speed droop
    with power, torque ``P / (2π n / 60)``, motor current from power.
    """
    p_c = cutter_power_kw(pv[P.C_P0], e_sp_kpa, q_cut_m3_s, pv[P.C_ETA]) * (1.0 + pv[P.C_RIPPLE] * ripple)
    p_c = max(p_c, 0.0)
    st[S.CUTTER_P] = p_c
    st[S.CUTTER_RPM] = pv[P.C_RPM] * (1.0 - pv[P.C_DROOP] * p_c / pv[P.C_PRATED])
    i_c = motor_current_a(p_c, pv[P.C_KV], pv[P.C_PF], pv[P.C_ETAM])
    y[Y.CUTTER_RPM] = st[S.CUTTER_RPM]
    y[Y.CUTTER_TORQUE_KNM] = p_c / (2.0 * math.pi * st[S.CUTTER_RPM] / 60.0)
    y[Y.CUTTER_POWER_KW] = p_c
    y[Y.CUTTER_CURRENT_A] = i_c
    y[Y.QCUT_M3_H] = q_cut_m3_s * 3600.0
    y[Y.LAYER_M] = layer_m
    y[Y.ENERGY_KPA] = e_sp_kpa
    y[Y.SPILL] = spill
    return p_c, i_c


stamp_module(__name__)  # one cache stamp for all plant modules (see pplc.plant.jitcache)
