"""Windows of SDAE codes (source Fig. 5) that never leave a run of the clean logs (:mod:`pplc.runs`)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd
import torch

from pplc.line_memory import COLUMN as LINE_MEMORY
from pplc.runs import FACT_COLUMNS, check_facts, window_ends


def window_index(frame: pd.DataFrame, window: int = 7, horizon: int = 1) -> dict[str, np.ndarray]:
    """Rows ``t`` that end a valid window, per split: ``{"train": t, "test": t}``.

    A window is rows ``t-window+1 … t``; it is valid when those rows and the
    ``horizon`` rows after them (the target ``t+1`` for one-step training) lie in
    one run of the clean logs (:func:`pplc.runs.window_ends`).
    """
    return window_ends(frame, window, horizon)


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
    """The state's columns (``code_<i>`` in order, then the line memory where the frame has it) and the
    action column (named, or the one other column)."""
    codes = sorted((c for c in frame.columns if str(c).startswith("code_")), key=lambda c: int(str(c)[5:]))
    if not codes:
        raise ValueError("the codes frame holds no code_<i> columns")
    if LINE_MEMORY in frame.columns:
        codes.append(LINE_MEMORY)
    if action is None:
        others = [c for c in frame.columns if c not in codes and c not in FACT_COLUMNS]
        if len(others) != 1:
            raise ValueError(f"cannot tell the action column among {others}; name it (action=...)")
        action = others[0]
    if action not in frame.columns:
        raise ValueError(f"action column {action!r} not in the codes frame")
    return codes, action


def _std(x: np.ndarray) -> np.ndarray:
    s = np.asarray(x).std(axis=0)
    return np.where(s > 0, s, 1.0)


class WindowData:
    """Codes, actions, valid windows and training-only normalisation of one codes frame.

    ``frame`` has the columns of ``sdae/codes.parquet`` (the data facts
    ``timestamp``, ``segment``, ``split``, ``run``; ``code_0`` …; the action). ``stats`` holds the mean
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
        check_facts(frame, "codes frame")
        self.code_columns, self.action = split_columns(frame, action)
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
        self.train_rows = self.frame["split"].to_numpy() == "train"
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
