"""Windows of SDAE codes (source Fig. 5) that never cross a segment cut or the split."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd
import torch

META_COLUMNS = ("timestamp", "segment", "split")
DEFAULT_ACTION = "swing_speed_setpoint_m_min"


def runs(frame: pd.DataFrame) -> np.ndarray:
    """Run id per row: a new run where the segment or the split changes, or the time step is unusual.

    The time step counts as usual within 0.5-1.5 times the median step (a gap
    or a step back cuts, in case a segment id was not updated).
    """
    n = len(frame)
    cut = np.zeros(n, dtype=bool)
    if n == 0:
        return cut.astype(np.int64)
    cut[0] = True
    for col in ("segment", "split"):
        if col in frame:
            v = frame[col].to_numpy()
            cut[1:] |= v[1:] != v[:-1]
    if "timestamp" in frame and n > 2:
        ts = frame["timestamp"]
        if np.issubdtype(ts.dtype, np.datetime64):
            dt = ts.diff().dt.total_seconds().to_numpy()[1:]
        else:
            dt = np.diff(ts.to_numpy(dtype=float))
        step = np.median(dt)
        if np.isfinite(step) and step > 0:
            cut[1:] |= ~((dt > 0.5 * step) & (dt < 1.5 * step))
    return np.cumsum(cut) - 1


def window_index(frame: pd.DataFrame, window: int = 7, horizon: int = 1) -> dict[str, np.ndarray]:
    """Rows ``t`` that end a valid window, per split: ``{"train": t, "test": t}``.

    A window is rows ``t-window+1 … t``; it is valid when those rows and the
    ``horizon`` rows after them (the target ``t+1`` for one-step training) lie in
    one run: one segment, one split, regular time steps.
    """
    r = runs(frame)
    n = len(frame)
    t = np.arange(window - 1, n - horizon)
    t = t[r[t - window + 1] == r[t + horizon]]  # runs are contiguous: equal ends → one run
    split = frame["split"].to_numpy() if "split" in frame else np.full(n, "train")
    return {name: t[split[t] == name] for name in ("train", "test")}


def stack_windows(codes: np.ndarray, ends, window: int) -> np.ndarray:
    """(len(ends), window, code_dim) histories ending at rows ``ends``."""
    return codes[np.asarray(ends)[:, None] + np.arange(-window + 1, 1)[None, :]]


def rollout_starts(frame: pd.DataFrame, window: int, horizon: int, n_starts: int, split: str = "test"):
    """Up to ``n_starts`` evenly spaced rows t0 of ``split`` with history and ``horizon`` rows in one run."""
    t = window_index(frame, window, horizon)[split]
    if len(t) > n_starts:
        t = t[np.unique(np.linspace(0, len(t) - 1, n_starts).round().astype(int))]
    return t


def split_columns(frame: pd.DataFrame, action: str | None = None) -> tuple[list[str], str]:
    """The ``code_<i>`` columns in order, and the action column (named, or the one other column)."""
    codes = sorted((c for c in frame.columns if str(c).startswith("code_")), key=lambda c: int(str(c)[5:]))
    if not codes:
        raise KeyError("the codes frame holds no code_<i> columns")
    if action is None:
        others = [c for c in frame.columns if c not in codes and c not in META_COLUMNS]
        if len(others) == 1:
            action = others[0]
        elif DEFAULT_ACTION in others:
            action = DEFAULT_ACTION
        else:
            raise KeyError(f"cannot tell the action column among {others}; name it (action=...)")
    if action not in frame.columns:
        raise KeyError(f"action column {action!r} not in the codes frame")
    return codes, action


def _std(x: np.ndarray) -> np.ndarray:
    s = np.asarray(x).std(axis=0)
    return np.where(s > 0, s, 1.0)


class WindowData:
    """Codes, actions, valid windows and training-only normalisation of one codes frame.

    ``frame`` has the columns of ``sdae/codes.parquet`` (``timestamp``,
    ``segment``, ``split``, ``code_0`` …, the action). ``stats`` holds the mean
    and std of the codes and of the action over the training rows, and of the
    one-step change ``Δ = s_{t+1} − s_t`` over the training windows.
    """

    def __init__(
        self,
        frame: pd.DataFrame,
        window: int = 7,
        action: str | None = None,
        log: Callable[[str], None] | None = None,
    ):
        self.code_columns, self.action = split_columns(frame, action)
        if "timestamp" in frame and not frame["timestamp"].is_monotonic_increasing:
            if log is not None:
                log("dynamics: codes not in time order; sorting by timestamp")
            frame = frame.sort_values("timestamp", kind="stable")
        self.frame = frame.reset_index(drop=True)
        self.window = int(window)
        self.codes = self.frame[self.code_columns].to_numpy(dtype=np.float64)
        self.actions = self.frame[self.action].to_numpy(dtype=np.float64)
        if not (np.all(np.isfinite(self.codes)) and np.all(np.isfinite(self.actions))):
            raise ValueError("NaN or infinite codes or actions in the codes frame")
        idx = window_index(self.frame, self.window)
        self.train, self.test = idx["train"], idx["test"]
        if len(self.train) < 2:
            raise ValueError(f"too few training windows ({len(self.train)}) of {self.window} rows")
        split = self.frame["split"].to_numpy() if "split" in self.frame else np.full(len(self.frame), "train")
        self.train_rows = split == "train"
        delta = self.codes[self.train + 1] - self.codes[self.train]
        self.stats = {
            "code_mean": self.codes[self.train_rows].mean(0),
            "code_std": _std(self.codes[self.train_rows]),
            "action_mean": np.array(self.actions[self.train_rows].mean()),
            "action_std": np.array(_std(self.actions[self.train_rows][:, None])[0]),
            "delta_mean": delta.mean(0),
            "delta_std": _std(delta),
        }

    @property
    def code_dim(self) -> int:
        return len(self.code_columns)

    @property
    def action_range(self) -> tuple[float, float]:
        a = self.actions[self.train_rows]
        return float(a.min()), float(a.max())

    def histories(self, ends) -> np.ndarray:
        return stack_windows(self.codes, ends, self.window)

    def tensors(self, ends) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Normalised float32 window (n, W, D), action (n,), target Δ (n, D); windows end at ``ends``."""
        st = self.stats
        x = (self.histories(ends) - st["code_mean"]) / st["code_std"]
        a = (self.actions[ends] - st["action_mean"]) / st["action_std"]
        y = (self.codes[ends + 1] - self.codes[ends] - st["delta_mean"]) / st["delta_std"]
        return tuple(torch.from_numpy(np.ascontiguousarray(v, dtype=np.float32)) for v in (x, a, y))
