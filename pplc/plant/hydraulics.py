"""Hydraulics of the line: resistance (Darcy-Weisbach + Durand), pressure balance, flow inertia.

Line resistance. Water in the discharge pipe (diameter D) loses the
Darcy-Weisbach gradient ``i_w = λ V² / (2 g D)`` (m water per m, λ about
0.011); the heterogeneous slurry adds Durand's term,

    i_m = i_w (1 + K Cv ψ^−1.5),   ψ = V² √C_x / (g D (s − 1)),

with K about 81, ``s = ρ_s/ρ_w`` and the grain drag coefficient
``C_x = 4/3 g d (s − 1) / w²`` from the settling velocity w of the d50 grain
(Ferguson & Church), packed in :mod:`pplc.plant.layout`. The term is capped
(``durand_term_max``: Durand does not hold far below V_c). Friction over the
line is ``ρ_w g i_m (1 + k_bed β) L`` with the bed's area share β.

Pressure balance at discharge velocity V (:func:`pressures_kpa`): the pumps
(:mod:`pplc.plant.pumps`) deliver ``Δp_lp + Δp_mp``; the system takes the
suction vacuum, the mixture column in the ladder riser above the water
outside ``(ρ_riser − ρ_w) g (z − z_s)``, the friction, the static lift with the
line-mean density ``ρ_line g H_lift``, the exit velocity head
``ρ_out V² / 2`` and, in a blocked line, the plug ``p_plug tanh(V / v_plug)``.

Flow inertia. The line's fluid is one rigid column of length
``L = L_dis + L_suc A_dis / A_suc`` (suction length referred to the discharge
area): ``ρ_line L dV/dt = Δp_pumps − Δp_system``, stepped explicitly in the
sub-steps, so the flow settles over tens of seconds. The mixture raises the
resistance (friction, riser, lift) faster than the pump pressure
(``ρ_m f``), so the flow falls when the concentration rises.
"""

from __future__ import annotations

import math

from numba import njit

from pplc.plant.jitcache import stamp_module
from pplc.plant.layout import P, Y
from pplc.plant.pumps import pump_pressure_kpa, pump_water_head_m, solids_head_factor, suction_vacuum_kpa
from pplc.plant.transport import mixture_density_t_m3

#: Numerical settings (not physics) of the equilibrium-velocity search: scan down from,
#: scan step, bisections.
EQUILIBRIUM_V_MAX_M_S = 12.0
EQUILIBRIUM_SCAN_M_S = 0.05
EQUILIBRIUM_BISECTIONS = 40


@njit(cache=True)
def water_gradient(v_m_s, d_m, lam, g):
    """Darcy-Weisbach hydraulic gradient of water, i_w = λ V² / (2 g D) (m water per m)."""
    return lam * v_m_s * v_m_s / (2.0 * g * d_m)


@njit(cache=True)
def durand_solids_term(cv, v_m_s, d_m, s_rel, cx, k, term_max, g):
    """Durand's heterogeneous term K Cv ψ^−1.5, ψ = V² √Cx / (g D (s−1)); capped at term_max.

    The mixture gradient is i_m = i_w (1 + this term) (docs/plant.md "Line resistance").
    """
    if cv <= 0.0:
        return 0.0
    v = max(v_m_s, 1e-3)
    psi = v * v * math.sqrt(cx) / (g * d_m * (s_rel - 1.0))
    return min(k * cv * psi**-1.5, term_max)


@njit(cache=True)
def plug_pressure_kpa(plug, v_m_s, plug_kpa, plug_v_m_s):
    """Resistance of a blocked line, plug · p_plug · tanh(V / v_plug) (kPa)."""
    return plug * plug_kpa * math.tanh(max(v_m_s, 0.0) / plug_v_m_s)


@njit(cache=True)
def pressures_kpa(
    pv, v, cv_sp, cv_r, cv_d, cv_line, cv_out, depth_m, bed_frac, plug, xi_extra, n_lp, n_mp, cav
):
    """Pressure balance of the line at discharge velocity v (m/s).

    Returns (dp_ladder, dp_main, H_ladder, H_main, vacuum, riser, friction,
    lift, exit, plug) in kPa (heads in m); docs/plant.md "Pumps and affinity
    laws", "Line resistance", "Suction vacuum and cavitation": pumps in series
    on the mixture; system =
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
    """Line inertia, ρ L dV/dt = Δp_pump − Δp_line (docs/plant.md "Flow inertia"), returns dV/dt."""
    rho_line = mixture_density_t_m3(cv_line, pv[P.RHO_W], pv[P.RHO_S])
    return (dp_pumps_kpa - dp_system_kpa) / (rho_line * pv[P.L_INERTIA])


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


@njit(cache=True, inline="always")
def line_pressures(cells, pv, v_m_s, p_mp_discharge_kpa, bed_frac, y):
    """Gauge pressures 500, 1,000 and 2,000 m down the line (at most its length)."""
    y[Y.LINE_P_500_KPA] = line_pressure_at_kpa(
        cells, pv, v_m_s, p_mp_discharge_kpa, min(500.0, pv[P.L_DIS]), bed_frac
    )
    y[Y.LINE_P_1000_KPA] = line_pressure_at_kpa(
        cells, pv, v_m_s, p_mp_discharge_kpa, min(1000.0, pv[P.L_DIS]), bed_frac
    )
    y[Y.LINE_P_2000_KPA] = line_pressure_at_kpa(
        cells, pv, v_m_s, p_mp_discharge_kpa, min(2000.0, pv[P.L_DIS]), bed_frac
    )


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


stamp_module(__name__)  # one cache stamp for all plant modules (see pplc.plant.jitcache)
