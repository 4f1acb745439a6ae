"""The winches: the swing follows the setpoint; arc ends, steps and the spud carriage; the ladder.

Swing (per sub-step dt). The action is the swing-speed setpoint u at the
cutter (0-25 m/min). The winch reference follows it with a first-order lag
of ``winch_lag_s`` (3 s), ``r ← r + (u − r) min(dt/T_w, 1)``. The speed follows
the reference within the acceleration limit a and brakes in time for the
arc end: with d the distance left along the arc,

    v ← max(v + clip(min(max(r, 0), √(2 a d)) − v, −a dt, a dt), 0),
    θ ← θ + dir · v dt / R.

It arrives at the arc end when ``dir · θ`` reaches the half-arc (or is within
1 mm with a positive reference).

At the arc end (±35° at radius R = 60 m) the cutter stands for
``reversal_dwell_s`` (6 s) whatever the setpoint, the dredger steps forward
(advance and spud carriage + step, 1.5 m), the swing direction reverses, and
when the carriage has run its stroke (4.5 m, every 3 steps) it resets to one
step. The dwell and the braking are the stops forced here; the longer stops
of the procedure (the spud change after a carriage reset, anchor moves) are
imposed on the setpoint by :mod:`pplc.plant.procedure`, outside the compiled
step.

Swing winch loads (per second). The hauling winch carries the pretension,
the side force of the cutting (:func:`pplc.plant.cutting.side_force_kn`) and
the hull drag, ``T = T_0 + F_side + c_drag v``; the slack one holds
``T_0``. Wire speed ``k_w v``, power ``T k_w v / η``, current idle plus
``P / (√3 U cosφ)``. The spud-carriage cylinder pressure rises with
``F_side``. Position: the spud advances along the dredging heading; the GPS
antenna sits ``antenna_from_spud_m`` from it at heading ``heading0 + θ``.

Ladder. The ladder winch holds the cutter at the bank profile plus the tide,
rate-limited (``winch_speed_m_min``) with a dead band and hysteresis: it starts
when the depth error exceeds ``depth_deadband_m`` and stops below
``deadband_release_ratio`` of it. Ladder angle
``α = asin((z − z_hinge) / L)``; hoist tension ``W cos α · share − k_r F_side``
(the cutting reaction lifts the ladder); winch power from tension and wire
speed, current idle plus ``P / (√3 U cosφ)``.
"""

from __future__ import annotations

import math

from numba import njit

from pplc.plant.drives import motor_current_a
from pplc.plant.jitcache import stamp_module
from pplc.plant.layout import P, S, Y

#: Numerical tolerance: the winch reference snaps to the setpoint within this (m/s).
SPEED_TOL_M_S = 1e-4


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


@njit(cache=True, inline="always")
def swing_second(st, pv, setpoint_m_min, theta0_deg, side_kn, carriage_moving, y):
    """Swing-winch loads, spud carriage and position at the end of a second; returns the winch power (kW).

    ``theta0_deg`` is the swing angle at the start of the second (the GPS and
    heading are taken then); ``carriage_moving`` is 1 when the cutter stood at
    an arc end (stepping) during the second.
    """
    v_sw_m_min = st[S.SPEED] * 60.0
    haul_kn = pv[P.PRETENSION] + side_kn + pv[P.DRAG] * v_sw_m_min
    wire_m_s = st[S.SPEED] * pv[P.WIRE_RATIO]
    p_winch = haul_kn * wire_m_s / pv[P.WINCH_ETA]
    i_haul = pv[P.WINCH_I0] + motor_current_a(p_winch, pv[P.WINCH_KV], pv[P.WINCH_PF], 1.0)
    i_slack = pv[P.WINCH_I0]
    starboard = st[S.DIR] > 0.0

    heading = pv[P.HEADING0] + theta0_deg
    spud_e = pv[P.SPUD_E0] + st[S.ADVANCE] * math.sin(math.radians(pv[P.HEADING0]))
    spud_n = pv[P.SPUD_N0] + st[S.ADVANCE] * math.cos(math.radians(pv[P.HEADING0]))
    y[Y.GPS_EASTING_M] = spud_e + pv[P.ANTENNA] * math.sin(math.radians(heading))
    y[Y.GPS_NORTHING_M] = spud_n + pv[P.ANTENNA] * math.cos(math.radians(heading))
    y[Y.HEADING_DEG] = heading % 360.0
    y[Y.SWING_ANGLE_DEG] = math.degrees(st[S.ANGLE])
    y[Y.CARRIAGE_M] = st[S.CARRIAGE]
    y[Y.ADVANCE_M] = st[S.ADVANCE]
    y[Y.SWING_SPEED_M_MIN] = v_sw_m_min
    y[Y.SETPOINT_M_MIN] = setpoint_m_min
    y[Y.SB_TENSION_KN] = haul_kn if starboard else pv[P.PRETENSION]
    y[Y.PS_TENSION_KN] = pv[P.PRETENSION] if starboard else haul_kn
    y[Y.SB_WIRE_M_MIN] = (wire_m_s if starboard else -wire_m_s) * 60.0
    y[Y.PS_WIRE_M_MIN] = (-wire_m_s if starboard else wire_m_s) * 60.0
    y[Y.SB_CURRENT_A] = i_haul if starboard else i_slack
    y[Y.PS_CURRENT_A] = i_slack if starboard else i_haul
    y[Y.SPUD_CYLINDER_BAR] = pv[P.SPUD_BAR0] + pv[P.SPUD_BAR_KN] * side_kn
    y[Y.SWING_DIR_FLAG] = 1.0 if starboard else 0.0
    y[Y.CARRIAGE_MOVING_FLAG] = carriage_moving
    y[Y.REVERSALS] = st[S.REVERSALS]
    y[Y.CARRIAGE_RESETS] = st[S.CARRIAGE_RESETS]
    return p_winch


# ------------------------------------------------------------------- ladder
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


@njit(cache=True, inline="always")
def ladder_second(st, pv, depth_set_m, side_kn, y):
    """Ladder angle, hoist tension, winch power and current at the end of a second; returns the power (kW)."""
    angle_rad = math.asin(min(max((st[S.DEPTH] - pv[P.HINGE_DEPTH]) / pv[P.LADDER_LEN], 0.0), 1.0))
    t_ladder = pv[P.LADDER_WEIGHT] * math.cos(angle_rad) * pv[P.HOIST_SHARE] - pv[P.REACTION] * side_kn
    lw_wire = st[S.DEPTH_RATE] * pv[P.LW_WIRE]
    p_lw = abs(t_ladder * lw_wire) / pv[P.LW_ETA]
    i_lw = pv[P.LW_I0] + motor_current_a(p_lw, pv[P.LW_KV], pv[P.LW_PF], 1.0)
    y[Y.LADDER_DEPTH_M] = st[S.DEPTH]
    y[Y.LADDER_ANGLE_DEG] = math.degrees(angle_rad)
    y[Y.LADDER_TENSION_KN] = t_ladder
    y[Y.LADDER_WIRE_M_MIN] = lw_wire * 60.0
    y[Y.LADDER_CURRENT_A] = i_lw
    y[Y.DEPTH_SETPOINT_M] = depth_set_m
    return p_lw


stamp_module(__name__)  # one cache stamp for all plant modules (see pplc.plant.jitcache)
