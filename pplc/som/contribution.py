"""Contribution degree, source Table 3: how much each channel's component plane resembles the target's.

The component plane ``P_j`` of channel ``j`` is the ``rows × cols`` map of the
j-th weight of the SOM (:mod:`pplc.som.estimator`; normalised units). The
similarity of channel ``j`` with the concentration is the absolute Pearson
correlation of its plane with the target's plane, weighted over the nodes by
their hit counts ``n_i`` (training rows won by node i, eq. 11), so empty nodes
between clusters do not count::

    s_j = | Σ n_i (P_j,i − P̄_j)(P_y,i − P̄_y) | / sqrt(Σ n_i (P_j,i − P̄_j)² · Σ n_i (P_y,i − P̄_y)²)
    contribution_j = s_j / Σ_k s_k        (over all selected channels k except the target)

Contributions are non-negative and sum to 1; ``rank`` 1 is the largest.
``plane_correlation`` keeps the sign (density rises with concentration, flow
velocity falls).
"""

from __future__ import annotations

import numpy as np


def contribution_degrees(planes: np.ndarray, hits: np.ndarray, target_index: int) -> dict[str, np.ndarray]:
    """Contribution degree of every plane to the target's plane (see the module docstring).

    ``planes`` is k × rows × cols, ``hits`` rows × cols. Returns arrays of
    length k: ``plane_correlation`` (signed, hit-weighted), ``similarity``
    (its absolute value) and ``contribution`` (similarity normalised to sum to
    1 over the channels other than the target; the target's own entry is NaN).
    """
    n = hits.reshape(-1).astype(float)
    if n.sum() <= 0:
        n = np.ones_like(n)
    w = n / n.sum()
    P = planes.reshape(planes.shape[0], -1)
    Pc = P - (P @ w)[:, None]
    cov = (Pc * w) @ Pc[target_index]
    var = (Pc**2) @ w
    den = np.sqrt(var * var[target_index])
    corr = np.divide(cov, den, out=np.zeros_like(cov), where=den > 0)
    sim = np.abs(corr)
    others = np.arange(len(P)) != target_index
    total = sim[others].sum()
    contrib = np.full(len(P), np.nan)
    contrib[others] = sim[others] / total if total > 0 else 1.0 / others.sum()
    return {"plane_correlation": corr, "similarity": sim, "contribution": contrib}
