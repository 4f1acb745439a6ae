"""Slurry transport: the mixture, the slug cells of the line, deposition and blockage.

Mixture. The cutter feeds solids ``q_s = (1 − n)(1 − spill) Q_cut`` (m³/s of
grains) into a mixing zone of volume ``V_mix`` at the suction mouth, which the
pumps drain at ``Q``: ``V_mix dc/dt = q_s − Q Cv_mouth``, so the concentration
entering the pipe lags the feed by ``V_mix / Q`` (5-15 s). What leaves the zone
is capped smoothly near ``cv_choke`` (0.35, choking: the suction cannot take
more); the zone holds at most ``cv_mix_max``, the rest spills. Mixture density
``ρ_m = ρ_w + Cv (ρ_s − ρ_w)``, weight concentration ``Cw = Cv ρ_s / ρ_m``.

Transport delay (slug tracking). The line is a chain of well-mixed cells
advected upwind at the flow ``Q``: cells ``0 .. N1−1`` run from the suction
mouth (suction pipe, then discharge pipe) to the densitometer about 60 m
downstream (delay ``L / V``, 10-25 s), cells ``N1 .. N1+N2−1`` through the rest
of the discharge line, which holds minutes of mixture. A cell update
``c_i ← c_i + r (c_{i−1} − c_i)``, ``r = Q dt / V_cell`` (split so that r ≤ 0.8),
conserves solids exactly: ``Σ V_i Δc_i = Q dt (c_in − c_out)``.

Deposition and blockage. The critical (deposition-limit) velocity is
``V_c = F_L sqrt(2 g D (s − 1))`` (about 3.8 m/s here). A bed of area share β
in the discharge line makes the flow above it run at ``V_bed = V / (1 − β)``.
Below ``V_c`` solids settle out of the transported mixture at the rate
``k_dep (1 − V_bed/V_c) Cv``; above the erosion velocity ``V_e`` (a fraction of
``V_c``) the flow picks the bed up again at ``k_ero (V_bed/V_e − 1) · bed``.
The bed raises the line resistance (:mod:`pplc.plant.hydraulics`), which
lowers the velocity further: a positive feedback. Fed below
``0.7 V_c`` for a minute, the line blocks: a plug of resistance forms, and it
only flushes out (time constant ``plug_flush_time_s``) while no solids are
cut; the blockage ends when the plug has flushed below ``plug_clear_level``.

Densitometer. A gamma densitometer at the end of cell ``N1 − 1`` measures the
true mixture density there through a first-order lag of a few seconds.
"""

from __future__ import annotations

import math

from numba import njit

from pplc.plant.jitcache import stamp_module
from pplc.plant.lags import first_order_factor, lagged
from pplc.plant.layout import P, S, Y

#: Concentrations below this count as clear water (m³/m³).
TINY_CV = 1e-15

#: Numerical settings (not physics): largest Courant number of a cell update, smallest
#: free area of a line with a bed.
MAX_CELL_COURANT = 0.8
MIN_FREE_AREA = 0.05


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
def choked_cv(cv, cv_choke, knee_ratio):
    """Cv leaving the mixing zone, capped smoothly near ``cv_choke`` (0.35, choking) above its knee."""
    knee = knee_ratio * cv_choke
    if cv <= knee:
        return cv
    return knee + (cv_choke - knee) * math.tanh((cv - knee) / (cv_choke - knee))


@njit(cache=True)
def mixing_zone_cv(c_mix, solids_feed_m3_s, q_m3_s, cv_mouth, dt, v_mix_m3, cv_mix_max):
    """Concentration of the mixing zone after one sub-step (explicit step), within [0, cv_mix_max].

    ``V_mix dc/dt = q_s − Q Cv_mouth``, with ``Cv_mouth`` the choked
    concentration leaving the zone (:func:`choked_cv`).
    """
    c = c_mix + dt * (solids_feed_m3_s - q_m3_s * cv_mouth) / v_mix_m3
    c = min(max(c, 0.0), cv_mix_max)
    if c < TINY_CV:
        c = 0.0
    return c


# -------------------------------------------------------------- slug cells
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
def line_inventory_m3(cells, pv, bed_m3):
    """Solids volume held in the line (cells + bed), m³."""
    n1 = int(pv[P.N1])
    s = 0.0
    for i in range(cells.shape[0]):
        s += cells[i] * (pv[P.VOL1] if i < n1 else pv[P.VOL2])
    return s + bed_m3


# ------------------------------------------------------ deposition, blockage
@njit(cache=True)
def critical_velocity_m_s(f_l, d_m, s_rel, g):
    """V_c = F_L sqrt(2 g D (s − 1)), m/s (about 3.8 m/s for the default line)."""
    return f_l * math.sqrt(2.0 * g * d_m * (s_rel - 1.0))


@njit(cache=True)
def bed_fraction(pv, bed_m3, n_cells):
    """Share of the line's cross-section taken by the bed (solids + pores)."""
    vol = (n_cells - pv[P.N1]) * pv[P.VOL2]
    return bed_m3 / ((1.0 - pv[P.POROSITY]) * vol)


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


@njit(cache=True, inline="always")
def blockage_update(st, pv, v_m_s, q_cut_m3_s, cv_mouth):
    """Blockage state machine, once per second (velocity, cut volume and mouth Cv of this second).

    Not blocked: a timer counts the seconds the line is fed solids
    (``Cv_mouth > flush_cv``) below ``blockage_velocity_ratio · V_c``; after
    ``blockage_time_s`` the line blocks (plug = 1, one more blockage). Blocked:
    while nothing is cut the plug flushes out, ``plug ← plug · e^(−1/τ_flush)``;
    below ``plug_clear_level`` the blockage is over.
    """
    vc = pv[P.V_CRIT]
    if st[S.BLOCKED] > 0.0:
        if q_cut_m3_s <= 0.0:  # not cutting: pumping water, the plug is flushed out
            st[S.PLUG] *= 1.0 - first_order_factor(1.0, pv[P.PLUG_TAU])
        if st[S.PLUG] < pv[P.PLUG_CLEAR]:
            st[S.PLUG] = 0.0
            st[S.BLOCKED] = 0.0
            st[S.LOW_V_TIMER] = 0.0
    else:
        if v_m_s < pv[P.BLOCK_RATIO] * vc and cv_mouth > pv[P.FLUSH_CV]:  # fed solids settle into a plug
            st[S.LOW_V_TIMER] += 1.0
        else:
            st[S.LOW_V_TIMER] = 0.0
        if st[S.LOW_V_TIMER] >= pv[P.BLOCK_TIME]:
            st[S.BLOCKED] = 1.0
            st[S.PLUG] = 1.0
            st[S.BLOCKAGES] += 1.0


# ------------------------------------------------------ densitometer, outputs
@njit(cache=True, inline="always")
def line_second(st, cells, pv, v_m_s, q_m3_s, cv_dens, cv_line, bed_frac, cv_mouth, y):
    """Densitometer, production and the line's outputs at the end of a second.

    The densitometer follows the true density at its cell through a first-order
    lag (``densitometer_lag_s``). Production is the solids flow through the
    densitometer, ``W = Cv · A · V`` (source eq. 1), logged as a rate (m³/h)
    and integrated into the running total (m³; the integral over T of eq. 1).
    """
    rho_true = mixture_density_t_m3(cv_dens, pv[P.RHO_W], pv[P.RHO_S])
    st[S.RHO_MEAS] = lagged(st[S.RHO_MEAS], rho_true, pv[P.DENS_TAU])
    prod_m3_s = cv_dens * q_m3_s
    st[S.PROD_TOTAL] += prod_m3_s
    y[Y.FLOW_M3_H] = q_m3_s * 3600.0
    y[Y.VELOCITY_M_S] = v_m_s
    y[Y.DENSITY_T_M3] = st[S.RHO_MEAS]
    y[Y.CV_MOUTH] = cv_mouth
    y[Y.CV_DENS] = cv_dens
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
    y[Y.CRITICAL_VELOCITY_M_S] = pv[P.V_CRIT]


stamp_module(__name__)  # one cache stamp for all plant modules (see pplc.plant.jitcache)
