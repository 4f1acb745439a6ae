"""Cleaning: the repairs of raw monitoring logs on ingest's 1 Hz grid (source §5.1).

Pure functions on arrays and series, with no files and no stage around them:
:mod:`pplc.ingest` runs them over a whole log, and the controller's guard
(:mod:`pplc.controller.guard`) applies the causal part of them to live rows
with the same constants, so that a row is judged online as it was in cleaning.

- :func:`to_1hz_grid` puts samples on a 1 s grid (averaged within a second);
- :func:`hampel` replaces spikes by the rolling median;
- :func:`mask_stuck` masks a stuck sensor's run of identical values;
- :func:`interpolate_short_gaps` bridges short gaps linearly;
- :func:`run_lengths` finds the runs of True that the others and ingest's
  segments are cut from.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

#: Channels with at most this many distinct values (status flags, modes) are
#: neither spike-filtered nor checked for sticking.
FLAG_MAX_LEVELS = 10
#: A channel is checked for sticking only if it changes on at least this share
#: of consecutive samples (noisy analogue signals do; slow quantised ones don't).
STUCK_MIN_CHANGE_SHARE = 0.5


def to_1hz_grid(seconds: np.ndarray, values: pd.DataFrame) -> tuple[np.ndarray, pd.DataFrame]:
    """Average samples within each whole second; seconds without a sample become NaN rows."""
    sec = np.round(seconds).astype(np.int64)
    if len(sec) > 1 and (np.diff(sec) == 1).all():
        return sec, values.reset_index(drop=True)
    binned = values.groupby(sec, sort=True).mean()
    grid = np.arange(sec[0], sec[-1] + 1, dtype=np.int64)
    return grid, binned.reindex(grid).reset_index(drop=True)


def hampel(x: pd.Series, half_window: int, n_sigma: float, min_share: float = 0.1) -> tuple[pd.Series, int]:
    """Hampel filter: replace samples far from the rolling median by the rolling median.

    A sample is a spike when it lies more than ``n_sigma`` robust sigmas
    (1.4826 × the rolling median absolute deviation, floored at the channel's
    typical one-step change so a window of lucky quiet samples does not
    shrink it to nothing) *and* more than
    ``min_share`` of the channel's robust range (1st to 99th percentile) from
    the rolling median. The second condition keeps quantised, stepped or
    piecewise-constant signals (setpoints, slow quantised sensors), whose local
    MAD is zero, from having every small move "repaired"; a monitoring
    system's spikes are gross errors, not moves of a few quanta.
    """
    values = x.to_numpy(dtype=float)
    padded = np.pad(values, half_window, constant_values=np.nan)
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * half_window + 1)
    enough = (~np.isnan(windows)).sum(axis=1) > half_window
    med = _window_median(windows)
    mad = _window_median(np.abs(windows - med[:, None]))
    med = pd.Series(np.where(enough, med, np.nan), index=x.index)
    valid = values[~np.isnan(values)]
    # Local sigma, floored at the channel's typical one-step change (its noise level).
    step = np.median(np.abs(np.diff(valid))) if len(valid) > 1 else 0.0
    sigma = np.maximum(1.4826 * mad, 1.4826 * step)
    lo, hi = np.percentile(valid, [1, 99]) if len(valid) else (0.0, 0.0)
    floor = max(min_share * (hi - lo), np.finfo(float).tiny)
    deviation = (x - med).abs()
    spikes = (deviation > n_sigma * sigma) & (deviation > floor) & x.notna() & med.notna()
    return x.where(~spikes, med), int(spikes.sum())


def _window_median(windows: np.ndarray) -> np.ndarray:
    """Median of each row, ignoring NaN (np.median where a row has none: much faster)."""
    gaps = np.isnan(windows).any(axis=1)
    out = np.median(windows, axis=1)
    if gaps.any():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows stay NaN
            out[gaps] = np.nanmedian(windows[gaps], axis=1)
    return out


def run_lengths(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Starts and lengths of the runs of True in a boolean array."""
    m = np.concatenate([[False], mask.astype(bool), [False]])
    d = np.diff(m.astype(np.int8))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    return starts, ends - starts


def mask_stuck(x: np.ndarray, min_run: int) -> tuple[np.ndarray, int]:
    """Mask runs of at least ``min_run`` identical values in a normally changing channel."""
    valid = ~np.isnan(x)
    pairs = valid[1:] & valid[:-1]
    if pairs.sum() < 2:
        return x, 0
    same = (x[1:] == x[:-1]) & pairs
    if 1.0 - same.sum() / pairs.sum() < STUCK_MIN_CHANGE_SHARE:
        return x, 0
    starts, lengths = run_lengths(same)
    y = x.copy()
    masked = 0
    for s, n in zip(starts, lengths):
        if n + 1 >= min_run:  # n equal pairs = n + 1 equal samples
            y[s : s + n + 1] = np.nan
            masked += n + 1
    return y, masked


def interpolate_short_gaps(x: np.ndarray, max_gap: int) -> tuple[np.ndarray, int]:
    """Linearly interpolate interior NaN runs of at most ``max_gap`` samples."""
    nan = np.isnan(x)
    if not nan.any() or max_gap <= 0 or nan.all():
        return x, 0
    starts, lengths = run_lengths(nan)
    keep = (starts > 0) & (starts + lengths < len(x)) & (lengths <= max_gap)
    if not keep.any():
        return x, 0
    idx = np.arange(len(x))
    filled = np.interp(idx, idx[~nan], x[~nan])
    fill = np.zeros(len(x), bool)
    for s, n in zip(starts[keep], lengths[keep]):
        fill[s : s + n] = True
    y = x.copy()
    y[fill] = filled[fill]
    return y, int(fill.sum())
