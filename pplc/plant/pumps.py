"""The two pumps in series: head curves, affinity laws, solids derating, cavitation, power.

The underwater (ladder) pump, driven by a 3.3 kV motor, and the diesel-driven
main pump on board work in series on the mixture. Water head of each (m),
with the affinity laws for the speed ratio ``n/n0``:

    H(Q, n) = (n/n0)² H0 − k Q²,

pressure rise on the mixture ``Δp = ρ_m g H f`` (kPa) with the solids factor
``f = max(1 − a Cv, f_min)`` (0.85-1.0), shaft power ``P = ρ_m g Q H / η``
(kW). The ladder-pump motor slips slightly with load,
``n = n0 (1 − s P / P_rated)``; the main pump turns at engine speed / gear
ratio (:mod:`pplc.plant.drives`).

Suction vacuum at the ladder-pump inlet (kPa): the mixture column above the
water-filled outside, plus the velocity head with the inlet and friction
losses of the suction pipe,

    p_vac = (ρ_m − ρ_w) g z_s + (1 + ξ_in + λ L_s / D_s) ρ_m V_s² / 2,

normally 30-60 kPa; ``ξ_in`` includes the extra loss of debris clogging the
mouth (from the tape). Above ``cavitation_vacuum_kpa`` (80) the pump
cavitates: its head falls by ``cavitation_head_loss_per_kpa`` per kPa beyond,
to ``cavitation_min_head_share`` at worst (applied from the vacuum of the
previous second).
"""

from __future__ import annotations

from numba import njit

from pplc.plant.drives import motor_current_a
from pplc.plant.jitcache import stamp_module
from pplc.plant.layout import P, S, Y
from pplc.plant.transport import mixture_density_t_m3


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
def suction_vacuum_kpa(rho_m, rho_w, z_s_m, xi_in, lam, l_s_m, d_s_m, v_s_m_s, g):
    """Vacuum at the pump inlet, (ρ_m − ρ_w) g z_s + (1 + ξ_in + λ L_s/D_s) ρ_m V_s²/2 (kPa)."""
    return (rho_m - rho_w) * g * z_s_m + (1.0 + xi_in + lam * l_s_m / d_s_m) * rho_m * v_s_m_s * v_s_m_s / 2.0


@njit(cache=True)
def cavitation_factor(vacuum_kpa, cavitation_kpa, loss_per_kpa, min_share):
    """Fraction of the pump head left when the vacuum exceeds the cavitation limit (~80 kPa)."""
    return max(1.0 - loss_per_kpa * max(vacuum_kpa - cavitation_kpa, 0.0), min_share)


@njit(cache=True, inline="always")
def pump_speed_ratios(st, pv):
    """Speed ratios n/n0 of the ladder pump and the main pump (engine speed through the gear)."""
    return st[S.LP_RPM] / pv[P.LP_RPM], st[S.ENGINE_RPM] / pv[P.GEAR] / pv[P.MP_RPM]


@njit(cache=True, inline="always")
def pumps_second(st, pv, cv_suction, cv_dens, q_m3_s, head_lp_m, head_mp_m, dp_lp, dp_mp, vacuum, riser, y):
    """Pump powers, ladder-pump speed and current, and the pump pressures at the end of a second.

    The ladder pump works on the mixture of the suction pipe, the main pump on
    that at the densitometer. Gauge pressures: ladder-pump discharge
    ``ρ_w g (z − z_s) − p_vac + Δp_lp``, main-pump suction
    ``Δp_lp − p_vac − p_riser`` (``p_riser`` the mixture column in the ladder
    riser), main-pump discharge that plus ``Δp_mp``. Returns (ladder-pump
    power kW, main-pump power kW, ladder-pump current A, main-pump discharge kPa).
    """
    g = pv[P.G]
    rw = pv[P.RHO_W]
    rho_sp = mixture_density_t_m3(cv_suction, rw, pv[P.RHO_S])
    rho_d = mixture_density_t_m3(cv_dens, rw, pv[P.RHO_S])
    p_lp = shaft_power_kw(rho_sp, q_m3_s, head_lp_m, pv[P.LP_ETA], g)
    p_mp = shaft_power_kw(rho_d, q_m3_s, head_mp_m, pv[P.MP_ETA], g)
    st[S.LP_P] = p_lp
    st[S.MP_P] = p_mp
    st[S.LP_RPM] = pv[P.LP_RPM] * (1.0 - pv[P.LP_SLIP] * p_lp / pv[P.LP_PRATED])
    i_lp = motor_current_a(p_lp, pv[P.LP_KV], pv[P.LP_PF], pv[P.LP_ETAM])
    pump_depth = max(st[S.DEPTH] - pv[P.Z_S], 0.0)
    p_lp_dis = rw * g * pump_depth - vacuum + dp_lp
    p_mp_in = dp_lp - vacuum - riser
    p_mp_dis = p_mp_in + dp_mp
    y[Y.LP_RPM] = st[S.LP_RPM]
    y[Y.LP_POWER_KW] = p_lp
    y[Y.LP_CURRENT_A] = i_lp
    y[Y.VACUUM_KPA] = vacuum
    y[Y.LP_DISCHARGE_KPA] = p_lp_dis
    y[Y.MP_SUCTION_KPA] = p_mp_in
    y[Y.MP_DISCHARGE_KPA] = p_mp_dis
    y[Y.MP_POWER_KW] = p_mp
    y[Y.CAVITATION_FLAG] = 1.0 if vacuum > pv[P.CAV_KPA] else 0.0
    return p_lp, p_mp, i_lp, p_mp_dis


stamp_module(__name__)  # one cache stamp for all plant modules (see pplc.plant.jitcache)
