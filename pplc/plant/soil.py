"""The soil at the cutter: seeded smooth random fields over (swing angle, advance).

The cutter meets a layer of thickness ``h_layer`` (0.8-2.0 m) and specific
cutting energy ``E_sp`` (200-1,200 kPa = kJ/m³), both smooth random fields
over the swing angle θ and the advance x, plus hard clay lenses that raise
``E_sp`` towards about 1,800 kPa. The ladder follows a bank profile over the
advance. A field is a sum of M random Fourier modes,

    f(θ, x) = sqrt(2/M) Σ_j cos(k_θ,j θ + k_x,j x + φ_j),

of unit variance, with wavenumbers drawn from the correlation lengths and
phases drawn from the seed (:func:`pplc.plant.disturbances.soil_fields`);
a field value is ``mean + std · f`` clipped to its range. A lens ``j`` weighs
``exp(−(Δx/r_x)² − (Δθ/r_θ)²)`` around its centre (lenses repeat every
``field_length_m`` of advance); where lenses overlap, the strongest counts,
and ``E_sp`` rises by ``w · max(E_lens − E_sp, 0)``.
"""

from __future__ import annotations

import math

from numba import njit

from pplc.plant.jitcache import stamp_module
from pplc.plant.layout import P

#: Fields of the soil arrays: layer thickness, cutting energy, bank profile.
FIELD_LAYER, FIELD_ENERGY, FIELD_PROFILE = 0, 1, 2

#: Numerical setting (not physics): a lens is ignored beyond this many radii along the advance.
LENS_CUTOFF_RADII = 4.0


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


stamp_module(__name__)  # one cache stamp for all plant modules (see pplc.plant.jitcache)
