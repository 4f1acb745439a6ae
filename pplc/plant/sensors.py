"""The monitoring system: from physics outputs to the raw channel vector.

One compiled kernel, :func:`measure`, called once per second by the plant
(logs and environment alike). Per channel, in this order (docs/plant.md "The logs",
imperfections):

1. clean value ``Σ gain · source + offset`` (physics output or exogenous column);
2. white noise ``σ (√(1−w²) e + w v)``: a per-channel part ``e`` and the shared
   hull vibration ``v`` (weight ``w = vibration_share``);
3. the densitometer system derives Cv, Cw and production from its (noisy,
   lagged) density and the flow meter, and integrates the production total;
4. faults, if enabled: spikes (single samples, ± a share of the channel span),
   then quantisation to the channel resolution, a stuck sensor (holds its last
   value), dropouts (NaN).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pplc.plant.instruments import KIND_ANALOG, SRC_X, SRC_Y
from pplc.plant.jitcache import stamp_module
from pplc.plant.physics import X

#: Slots of the instrument state vector.
INST_TOTAL = 0  # production total (m³), integrated from the measured rate
INST_SPIKES = 1  # spikes applied so far (samples)
INST_STUCK = 2  # stuck samples so far
INST_SIZE = 3


@njit(cache=True)
def _source(kind, idx, y, exo):
    if kind == SRC_Y:
        return y[idx]
    if kind == SRC_X:
        return exo[idx]
    return 0.0


@njit(cache=True)
def measure(
    y, exo, noise, spike, drop, stuck, faults, kind1, idx1, gain1, kind2, idx2, gain2, offset,
    sigma, res, span, kind, derived, vib_share, rho_w, rho_s, porosity, inst, held, raw,
):  # fmt: skip
    """Fill ``raw`` (one log row) from physics outputs ``y`` and this second's tape rows."""
    n = raw.shape[0]
    w = vib_share
    wn = math.sqrt(max(1.0 - w * w, 0.0))
    vib = exo[X.VIBRATION]
    for k in range(n):
        v = gain1[k] * _source(kind1[k], idx1[k], y, exo) + offset[k]
        if kind2[k] >= 0:
            v += gain2[k] * _source(kind2[k], idx2[k], y, exo)
        if sigma[k] > 0.0:
            v += sigma[k] * (wn * noise[k] + w * vib)
        raw[k] = v
    # densitometer system: Cv, Cw, production from measured density and flow
    i_rho, i_q = derived[0], derived[1]
    rho = raw[i_rho]
    q_m3_h = raw[i_q]
    cv = (rho - rho_w) / (rho_s - rho_w)
    raw[derived[2]] = 100.0 * cv
    raw[derived[3]] = 100.0 * cv * rho_s / rho
    prod = max(cv, 0.0) * q_m3_h
    raw[derived[4]] = prod
    raw[derived[5]] = prod / (1.0 - porosity)
    inst[INST_TOTAL] += prod / 3600.0
    raw[derived[6]] = inst[INST_TOTAL]
    for k in range(n):
        v = raw[k]
        if faults and kind[k] == KIND_ANALOG and spike[k] != 0.0:
            v += spike[k] * span[k]
            inst[INST_SPIKES] += 1.0
        if res[k] > 0.0:
            v = round(v / res[k]) * res[k]
        if faults and kind[k] == KIND_ANALOG:
            if stuck[k]:
                v = held[k]
                inst[INST_STUCK] += 1.0
            else:
                held[k] = v
        if faults and drop[k]:
            v = np.nan
        raw[k] = v


stamp_module(__name__)  # one cache stamp for all plant modules (see pplc.plant.jitcache)
