"""First-order lags, discretised exactly (thermal states, engine speed, densitometer, plug flush).

A state ``x`` that follows a target ``u`` with time constant τ,
``τ dx/dt = u − x``, moves over a step ``dt`` (``u`` held) by

    x ← x + (u − x) (1 − e^(−dt/τ)),

which is exact for any dt/τ and never overshoots (unlike the explicit Euler
step ``dt/τ``).
"""

from __future__ import annotations

import math

from numba import njit

from pplc.plant.jitcache import stamp_module


@njit(cache=True)
def first_order_factor(dt_s, tau_s):
    """Exact discrete factor of a first-order lag, 1 − exp(−dt/τ) (τ floored at 1 ns)."""
    return 1.0 - math.exp(-dt_s / max(tau_s, 1e-9))


@njit(cache=True)
def lagged(x, target, tau_s):
    """State of a first-order lag after one second towards ``target``: x + (u − x)(1 − e^(−1/τ))."""
    return x + (target - x) * first_order_factor(1.0, tau_s)


stamp_module(__name__)  # one cache stamp for all plant modules (see pplc.plant.jitcache)
