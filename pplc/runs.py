"""The data facts of the clean logs, decided once by ingest: the split and the contiguous runs.

``clean/logs.parquet`` carries, beside ``timestamp`` and ``segment``:

- ``split``: ``"train"`` for the first ``train_fraction`` of the rows,
  ``"test"`` for the rest (chronological, source §5.1);
- ``run``: the id of a contiguous 1 Hz stretch. A run never crosses an
  ingest cut (a segment boundary), a dropped row or the split boundary, so
  every pair ``t, t+1`` of one run is one real second of one split.

Every later stage reads these columns (directly or carried into its own files,
e.g. ``sdae/codes.parquet``) and none recomputes them. A stage that drops rows
calls :func:`drop_rows`, which ends a run wherever a row went missing.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pplc.io import UserInputError

FACT_COLUMNS = ("timestamp", "segment", "split", "run")
SPLITS = ("train", "test")


def chronological_split(n_rows: int, train_fraction: float) -> np.ndarray:
    """``"train"`` for the first ``int(n_rows * train_fraction)`` rows, ``"test"`` after."""
    n_train = int(n_rows * train_fraction)
    return np.where(np.arange(n_rows) < n_train, "train", "test")


def run_ids(segment: np.ndarray, split: np.ndarray, contiguous: np.ndarray | None = None) -> np.ndarray:
    """Run id per row: a new run where the segment or the split changes, or where ``contiguous`` is False.

    ``contiguous[i]`` says row ``i`` follows row ``i-1`` by one step (default: always).
    """
    n = len(segment)
    new = np.ones(n, dtype=bool)
    if n > 1:
        new[1:] = (segment[1:] != segment[:-1]) | (split[1:] != split[:-1])
        if contiguous is not None:
            new[1:] |= ~np.asarray(contiguous[1:], dtype=bool)
    return (np.cumsum(new) - 1).astype(np.int64)


def check_facts(frame: pd.DataFrame, path) -> None:
    """The clean logs (or a stage file built on them) carry ``split`` and ``run``."""
    missing = [c for c in FACT_COLUMNS if c not in frame.columns]
    if missing:
        raise UserInputError(
            f"missing column(s) {missing}: not written by this version's ingest; rerun ingest", file=path
        )


def read_clean_logs(path) -> pd.DataFrame:
    """``clean/logs.parquet`` with its data facts checked."""
    frame = pd.read_parquet(path)
    check_facts(frame, path)
    return frame


def train_part(frame: pd.DataFrame) -> pd.DataFrame:
    return frame[frame["split"].to_numpy() == "train"]


def n_train(frame: pd.DataFrame) -> int:
    """Rows of the training part (they come first: the split is chronological)."""
    return int((frame["split"].to_numpy() == "train").sum())


def drop_rows(frame: pd.DataFrame, keep: np.ndarray) -> pd.DataFrame:
    """``frame`` without the rows where ``keep`` is False; a run is cut where a row went missing."""
    keep = np.asarray(keep, dtype=bool)
    pos = np.flatnonzero(keep)
    out = frame.iloc[pos].reset_index(drop=True)
    run = frame["run"].to_numpy()[pos]
    contiguous = np.ones(len(pos), dtype=bool)
    contiguous[1:] = (np.diff(pos) == 1) & (run[1:] == run[:-1])
    out["run"] = run_ids(out["segment"].to_numpy(), out["split"].to_numpy(), contiguous)
    return out


def transitions(frame: pd.DataFrame) -> np.ndarray:
    """Rows ``t`` whose successor ``t+1`` lies in the same run (one real second later)."""
    run = frame["run"].to_numpy()
    return np.flatnonzero(run[1:] == run[:-1])


def window_ends(frame: pd.DataFrame, window: int, horizon: int = 1) -> dict[str, np.ndarray]:
    """Rows ``t`` ending a window ``t-window+1 … t`` whose ``horizon`` successors lie in the same run.

    Per split: ``{"train": t, "test": t}``. Runs are contiguous, so equal run
    ids at both ends mean one run throughout.
    """
    run = frame["run"].to_numpy()
    n = len(frame)
    t = np.arange(window - 1, n - horizon)
    t = t[run[t - window + 1] == run[t + horizon]]
    split = frame["split"].to_numpy()
    return {name: t[split[t] == name] for name in SPLITS}


def window_mean(values, run, first, width: int) -> np.ndarray:
    """Mean of ``values[first .. first + width - 1]`` for each entry of ``first``.

    NaN where the window leaves the array or its run, or holds a non-finite
    value. Runs are contiguous: the same id at both ends means one run
    throughout. Prefix sums, so any number of windows costs one pass.
    """
    x = np.asarray(values, dtype=float)
    run, first, w = np.asarray(run), np.asarray(first, dtype=np.int64), int(width)
    out = np.full(first.shape, np.nan)
    if w < 1:
        return out
    finite = np.isfinite(x)
    total = np.concatenate([[0.0], np.cumsum(np.where(finite, x, 0.0))])
    gaps = np.concatenate([[0], np.cumsum(~finite)])
    inside = (first >= 0) & (first + w <= len(x))
    f = first[inside]
    full = (run[f] == run[f + w - 1]) & (gaps[f + w] == gaps[f])
    idx = np.flatnonzero(inside)[full]
    out[idx] = (total[f[full] + w] - total[f[full]]) / w
    return out


def trailing_mean(values, run, window_s: int) -> np.ndarray:
    """Mean over the ``window_s`` rows (1 Hz: seconds) up to and including each row, within its run."""
    return window_mean(values, run, np.arange(len(values)) - int(window_s) + 1, window_s)


def leading_mean(values, run, window_s: int) -> np.ndarray:
    """Mean over the ``window_s`` rows after each row (not including it), within its run."""
    return window_mean(values, run, np.arange(len(values)) + 1, window_s)
