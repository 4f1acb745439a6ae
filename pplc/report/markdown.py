"""Markdown tables without a dependency: pandas' ``to_markdown`` needs ``tabulate``."""

from __future__ import annotations

import math
import numbers

import numpy as np
import pandas as pd


def fmt(value) -> str:
    """One cell: integers as they are, floats to 4 significant digits, missing as an en dash.

    Four digits: enough to compare with the source's two- or three-digit
    figures without pretending to a precision the held-out sets do not have.
    """
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if isinstance(value, bool | np.bool_):
        return str(bool(value)).lower()
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        v = float(value)
        if math.isinf(v):
            return "∞" if v > 0 else "−∞"
        return f"{v:.4g}"
    return str(value).replace("|", "\\|")


def interval(mean, lo, hi) -> str:
    """``mean [lo, hi]``: a value with its 95 % interval in one cell."""
    if lo is None or hi is None or (pd.isna(lo) and pd.isna(hi)):
        return fmt(mean)
    return f"{fmt(mean)} [{fmt(lo)}, {fmt(hi)}]"


def table(df: pd.DataFrame) -> str:
    """``df`` as a GitHub-flavoured Markdown table (its index is not written)."""
    if df.empty:
        return "_(no rows)_\n"
    head = "| " + " | ".join(fmt(c) for c in df.columns) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    rows = ["| " + " | ".join(fmt(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join([head, rule, *rows]) + "\n"
