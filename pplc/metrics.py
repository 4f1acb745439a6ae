"""Regression metrics of the source study, eq. 25-28.

For targets ``y`` and predictions ``ŷ`` over ``n`` samples (per output column):

- eq. 25  MAE  = (1/n) Σ |y − ŷ|
- eq. 26  RMSE = sqrt((1/n) Σ (y − ŷ)²)
- eq. 27  R²   = 1 − Σ (y − ŷ)² / Σ (y − ȳ)²
- eq. 28  EVS  = 1 − Var(y − ŷ) / Var(y)

Multi-column inputs give one value per column; the summary values are the
unweighted mean over columns (scikit-learn's ``uniform_average``). A column
with zero variance gets R² and EVS of 1 when predicted exactly and 0 otherwise,
as scikit-learn does.
"""

from __future__ import annotations

import numpy as np

METRIC_NAMES = ("mae", "rmse", "r2", "evs")


def _as_2d(a) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise ValueError(f"expected a 1-D or 2-D array, got shape {a.shape}")
    return a


def _ratio_score(numerator: np.ndarray, denominator: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """1 − num/den, with scikit-learn's convention where den is zero.

    ``den`` counts as zero when it is below ``1e-24 · scale`` (``scale``: the
    same sum or mean over the squared values themselves): a column that is
    constant in the data but shifted and scaled in floating point (a status
    flag that never changes in the held-out part, standardised) has a
    variance of rounding error, not zero, and would otherwise score −1e29.
    """
    out = np.ones_like(numerator)
    nonzero = denominator > 1e-24 * scale
    out[nonzero] = 1.0 - numerator[nonzero] / denominator[nonzero]
    out[~nonzero & (numerator > 0)] = 0.0
    return out


def per_column(y_true, y_pred) -> dict[str, np.ndarray]:
    """Eq. 25-28 for each column of ``y_true`` / ``y_pred`` (shape n × k)."""
    y, p = _as_2d(y_true), _as_2d(y_pred)
    if y.shape != p.shape:
        raise ValueError(f"shapes differ: {y.shape} vs {p.shape}")
    if y.shape[0] == 0:
        raise ValueError("no samples")
    err = y - p
    mae = np.mean(np.abs(err), axis=0)  # eq. 25
    rmse = np.sqrt(np.mean(err**2, axis=0))  # eq. 26
    ss_res = np.sum(err**2, axis=0)
    ss_tot = np.sum((y - y.mean(axis=0)) ** 2, axis=0)
    r2 = _ratio_score(ss_res, ss_tot, np.sum(y**2, axis=0))  # eq. 27
    evs = _ratio_score(np.var(err, axis=0), np.var(y, axis=0), np.mean(y**2, axis=0))  # eq. 28
    return {"mae": mae, "rmse": rmse, "r2": r2, "evs": evs}


def regression_metrics(y_true, y_pred) -> dict[str, float]:
    """Eq. 25-28 averaged uniformly over columns, as plain floats."""
    return {k: float(np.mean(v)) for k, v in per_column(y_true, y_pred).items()}


def pearson(X, y) -> np.ndarray:
    """Pearson's r (source eq. 2), ``r = cov(x, y) / (σ_x σ_y)``, of every column of ``X`` with ``y``.

    A constant column (or a constant ``y``) gets 0.
    """
    X = _as_2d(X)
    y = np.asarray(y, dtype=float)
    Xc = X - X.mean(axis=0)
    yc = y - y.mean()
    num = Xc.T @ yc
    den = np.sqrt((Xc**2).sum(axis=0) * (yc**2).sum())
    return np.divide(num, den, out=np.zeros(X.shape[1]), where=den > 0)
