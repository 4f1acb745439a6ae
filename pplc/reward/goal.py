"""The holdable goal: eq. 16's goal at the concentration the discharge line can hold, from the logs.

The source takes eq. 16's goal from the safe training rows in the top decile
of the concentration (``goal: top_quantile``). A long discharge line holds
minutes of mixture, and the line-mean density, not the density at the gauge,
sets the line's resistance and so the flow velocity. A concentration reached
for a few seconds may be one the dredger cannot *hold*: kept up, it fills the
line and pulls the velocity under its threshold. ``goal: holdable`` derives
the goal from the logs alone (no simulator):

1. **The line's memory.** For each candidate window ``W`` the trailing mean
   of the target concentration over the ``W`` seconds up to each row (within
   one run; rows without a full window left out). ``W*`` is the window whose
   trailing mean best explains the velocity: the largest ``R²`` of a straight
   line ``velocity ~ trailing mean``.
2. **The holdable concentration.** The straight line ``v = a + b · cv_W*``
   (least squares on the training rows, unsafe ones included: they carry the
   limit). A straight line because over the concentrations a dredger runs at
   the line's hydraulic gradient rises nearly in proportion to the
   concentration, and because two constants are what the logs can pin down
   and a reader can check. The margin is minus the ``goal_margin_quantile`` of
   the fit's residuals: at the holdable concentration that share of the seconds
   would lie below the threshold. The holdable concentration is the highest
   whose predicted steady velocity stays at or above threshold + margin:
   ``(threshold + margin − a) / b``.
3. **The goal rows.** The safe training rows whose trailing ``W*``-mean lies
   within ``± goal_band_pct`` of the holdable concentration, the band widened
   by as much at a time until ``min_goal_rows`` are found; eq. 16's goal is
   their per-channel median, as in the source.

Where the logs show no such relation (no window has rows to fit, the fit's
slope is not negative, or it explains less than ``goal_min_r2`` of the velocity's
variance), the goal is the source's, with a warning; where the source's goal
is itself holdable by the fit, it stays the source's too.
"""

from __future__ import annotations

import math

import numpy as np

from pplc.runs import trailing_mean

# the goal's rows: the source's (eq. 16 as written), or near the concentration the line can hold
GOALS = ("top_quantile", "holdable")
# fewer rows than this give no correlation worth ranking a window by
MIN_FIT_ROWS = 3


def _line(x: np.ndarray, y: np.ndarray) -> dict | None:
    """Least-squares ``y = intercept + slope x`` with its Pearson ``r`` (None: too few or flat)."""
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if len(x) < MIN_FIT_ROWS or np.ptp(x) == 0 or np.ptp(y) == 0:
        return None
    slope, intercept = np.polyfit(x, y, 1)
    r = float(np.corrcoef(x, y)[0, 1])
    return {"slope": float(slope), "intercept": float(intercept), "r": r, "r2": r * r, "n_rows": len(x)}


def window_scores(cv_pct, velocity_m_s, run, windows_s) -> list[dict]:
    """Each window's straight-line fit of the velocity on the trailing-mean concentration."""
    v = np.asarray(velocity_m_s, dtype=float)
    scores = []
    for w in windows_s:
        fit = _line(trailing_mean(cv_pct, run, w), v)
        none = {"slope": None, "intercept": None, "r": None, "r2": None, "n_rows": 0}
        scores.append({"window_s": int(w), **(fit or none)})
    return scores


def line_memory(scores: list[dict]) -> dict | None:
    """The window whose trailing mean explains the velocity best (largest ``R²``; None: no window fits)."""
    fitted = [s for s in scores if s["r2"] is not None]
    return max(fitted, key=lambda s: s["r2"]) if fitted else None


def velocity_fit(trailing_cv_pct, velocity_m_s, margin_quantile: float) -> dict:
    """The straight line ``v = a + b cv`` and its margin: minus the ``margin_quantile`` of its residuals."""
    x, v = np.asarray(trailing_cv_pct, dtype=float), np.asarray(velocity_m_s, dtype=float)
    fit = _line(x, v)
    ok = np.isfinite(x) & np.isfinite(v)
    residual = v[ok] - (fit["intercept"] + fit["slope"] * x[ok])
    low = float(np.quantile(residual, margin_quantile))
    margin = max(0.0, -low)  # a fit whose residuals at the quantile lie above it needs none
    return {
        **fit,
        "residual_quantile": float(margin_quantile),
        "residual_at_quantile": low,
        "margin_m_s": margin,
    }


def holdable_cv(fit: dict, threshold_m_s: float) -> float:
    """The highest concentration whose predicted steady velocity is at least threshold + margin."""
    return (threshold_m_s + fit["margin_m_s"] - fit["intercept"]) / fit["slope"]


def band_around(trailing_cv_pct, safe, centre: float, half_width: float, min_rows: int) -> tuple:
    """Rows whose trailing mean lies in ``centre ± k half_width``, ``k = 1, 2, ...`` until ``min_rows`` safe.

    Returns ``(rows, low, high, all_rows)``: the band's bounds, and whether too
    few safe rows had a trailing mean at all, so that the rows are all rows of
    the band, safe or not (as the source does with too few safe top rows).
    """
    x = np.asarray(trailing_cv_pct, dtype=float)
    has = np.isfinite(x)
    pool = has & safe
    all_rows = pool.sum() < min_rows
    if all_rows:
        pool = has
    need = min(int(min_rows), int(pool.sum()))
    distance = np.sort(np.abs(x[pool] - centre))
    k = max(1, math.ceil(distance[need - 1] / half_width)) if need else 1
    while True:  # the bounds are what selects, so that the rows can be found again from them
        low, high = centre - k * half_width, centre + k * half_width
        rows = pool & (x >= low) & (x <= high)
        if rows.sum() >= need:
            return rows, float(low), float(high), bool(all_rows)
        k += 1


def band_rows(trailing_cv_pct, safe, method: dict) -> np.ndarray:
    """The goal rows of a holdable ``goal_method`` again, from the same trailing means."""
    x = np.asarray(trailing_cv_pct, dtype=float)
    low, high = method["band_pct"]
    rows = np.isfinite(x) & (x >= low) & (x <= high)
    return rows if str(method.get("basis", "")).startswith("too few") else rows & safe


def holdable_goal(
    cv_pct, velocity_m_s, run, safe, threshold_m_s: float, source_cv_pct: float, params, log=print
) -> dict:
    """The holdable goal's rows and provenance (module docstring).

    ``rows`` is None where the goal stays the source's (``rows_from``
    ``"top_quantile"``, ``why`` says why); ``source_cv_pct`` is the median
    target of the source's goal rows. ``params`` is the reward stage's
    :class:`~pplc.reward.stage.Params` (``goal_windows_s``,
    ``goal_margin_quantile``, ``goal_min_r2``, ``goal_band_pct``, ``min_goal_rows``).
    """
    scores = window_scores(cv_pct, velocity_m_s, run, params.goal_windows_s)
    best = line_memory(scores)
    out = {
        "rows_from": "top_quantile",
        "why": None,
        "window_s": None,
        "window_criterion": "largest R^2 of a straight line velocity ~ trailing mean of the target",
        "window_scores": scores,
        "fit": None,
        "velocity_threshold_m_s": float(threshold_m_s),
        "holdable_cv_pct": None,
        "source_cv_pct": float(source_cv_pct),
        "band_step_pct": float(params.goal_band_pct),
        "band_pct": None,
        "rows": None,
        "all_rows": False,
    }
    if best is None:
        out["why"] = "no window of the logs has rows to fit: the source's goal"
        log(f"reward: warning: holdable goal: {out['why']}")
        return out
    w = best["window_s"]
    trailing = trailing_mean(cv_pct, run, w)
    fit = velocity_fit(trailing, velocity_m_s, params.goal_margin_quantile)
    out.update(window_s=w, fit={"kind": "straight line, least squares", **fit})
    if not fit["slope"] < 0:
        out["why"] = (
            f"the velocity does not fall with the trailing {w}-s mean of the target "
            f"(slope {fit['slope']:.4g}): no holdable limit in the logs, the source's goal"
        )
    elif fit["r2"] < params.goal_min_r2:
        out["why"] = (
            f"the trailing {w}-s mean of the target explains R^2 {fit['r2']:.3g} of the velocity, "
            f"less than {params.goal_min_r2:g}: no relation in the logs, the source's goal"
        )
    if out["why"]:
        log(f"reward: warning: holdable goal: {out['why']}")
        return out
    out["holdable_cv_pct"] = cv = float(holdable_cv(fit, threshold_m_s))
    if cv >= source_cv_pct:
        out["why"] = f"the source's goal ({source_cv_pct:.4g}) is holdable by the fit (up to {cv:.4g}): kept"
        log(f"reward: note: holdable goal: {out['why']}")
        return out
    rows, low, high, all_rows = band_around(trailing, safe, cv, params.goal_band_pct, params.min_goal_rows)
    out.update(rows_from="holdable", band_pct=[low, high], rows=rows, all_rows=all_rows)
    return out
