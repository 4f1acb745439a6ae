"""Ingest: turn a dredger's raw monitoring logs into clean 1 Hz segments (source §5.1).

Reads a CSV or Parquet file with a timestamp column and numeric channels, given
the roles of the channels (target = slurry concentration, action = swing speed,
and the five safety concerns of :mod:`pplc.channels`). It copes with what real
monitoring logs contain (the repairs themselves, steps 1-3 and 5, are
:mod:`pplc.cleaning`):

1. sampling other than 1 Hz, or irregular: samples are put on a 1 s grid
   (rounded to the nearest second, averaged within a second); seconds with no
   sample are gaps;
2. spikes: a Hampel filter (rolling median ± ``n_sigma`` robust sigmas) on
   channels with more than a handful of distinct values replaces outliers by
   the rolling median;
3. stuck sensors: a run of identical values of at least ``stuck_run_s`` in a
   channel that otherwise changes most seconds is masked as a gap;
4. constant or empty channels are dropped;
5. short gaps (up to ``max_interp_s``) are interpolated linearly;
6. a non-role channel still missing more than ``max_nan_fraction`` of the
   seconds after repair is dropped rather than allowed to cut that much of the
   series (a stuck attitude sensor should not cost hours of dredging data);
7. rows still incomplete are removed and the series is split into segments at
   every cut; segments shorter than ``min_segment_s`` are dropped;
8. the data facts every later stage reads are decided here, once
   (:mod:`pplc.runs`): ``split`` (the first ``train_fraction`` of the clean
   rows train, the rest is held out) and ``run`` (a contiguous 1 Hz stretch
   within one segment and one split). Later stages never learn across a run.

Everything is validated before anything is written; a user mistake raises
:class:`pplc.io.UserInputError` naming the file, column and row (1-based data
row, header excluded), and the output folder is left untouched.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from pplc.channels import CHANNEL_TABLE_COLUMNS, SAFETY_CONCERNS, Roles, read_channel_table
from pplc.cleaning import (
    FLAG_MAX_LEVELS,
    hampel,
    interpolate_short_gaps,
    mask_stuck,
    run_lengths,
    to_1hz_grid,
)
from pplc.config import shared
from pplc.io import UserInputError, read_table, write_csv, write_json, write_parquet
from pplc.params import param
from pplc.runs import chronological_split, run_ids
from pplc.stage import Input, Stage, StageResult


def _role(concern: str | None, what: str):
    path = f"data.safety.{concern}" if concern else f"data.{what}"
    return param(None, f"{what} column (default: from the channel table's roles)", config=path)


@dataclass(frozen=True)
class Params:
    """Cleaning of the raw monitoring logs (source §5.1)."""

    timestamp: str = param("timestamp", "timestamp column", config="data.timestamp")
    target: str | None = _role(None, "target")
    action: str | None = _role(None, "action")
    density: str | None = _role("density", "density (safety)")
    cutter_current: str | None = _role("cutter_current", "cutter motor current (safety)")
    pump_current: str | None = _role("pump_current", "underwater-pump motor current (safety)")
    vacuum: str | None = _role("vacuum", "suction vacuum (safety)")
    velocity: str | None = _role("velocity", "flow velocity (safety)")
    max_interp_s: int = param(
        30,
        "NaN gaps up to this many seconds are interpolated; longer ones cut the series.",
        minimum=0,
        maximum=3600,
    )
    min_segment_s: int = param(120, "Segments shorter than this after cutting are dropped.", minimum=1)
    hampel_half_window: int = param(
        5, "Half window (samples) of the Hampel spike filter.", minimum=1, maximum=600
    )
    hampel_n_sigma: float = param(
        5.0,
        "A sample further than this many robust sigmas from the rolling median is a spike.",
        exclusive_minimum=0,
    )
    hampel_min_share: float = param(
        0.1,
        "...and further than this share of the channel's 1-99 % range: small moves of quantised or "
        "stepped signals are not spikes.",
        minimum=0,
        maximum=1,
    )
    stuck_run_s: int = param(
        120,
        "A run of identical values this long in a channel that otherwise changes most seconds is a stuck "
        "sensor; it is masked and repaired like a gap.",
        minimum=2,
    )
    max_nan_fraction: float = param(
        0.01,
        "A non-role channel still missing more than this share of seconds after repair is dropped instead "
        "of cutting that many rows out of every channel.",
        minimum=0,
        maximum=1,
    )
    window: int = shared("window")
    train_fraction: float = shared("train_fraction")

    def roles(self) -> Roles | None:
        """The roles named in the parameters, or None when target and action are not both given."""
        if not (self.target and self.action):
            return None
        safety = {c: getattr(self, c) for c in SAFETY_CONCERNS if getattr(self, c)}
        return Roles(timestamp=self.timestamp, target=self.target, action=self.action, safety=safety)

    def cleaning(self) -> dict:
        """The cleaning parameters (what report.json records)."""
        names = ("max_interp_s", "min_segment_s", "hampel_half_window", "hampel_n_sigma")
        names += ("hampel_min_share", "stuck_run_s", "max_nan_fraction", "window", "train_fraction")
        return {n: getattr(self, n) for n in names}


#: Fewest rows a log may have, whatever the window and split.
MIN_ROWS = 40


def min_rows_for(window: int, train_fraction: float) -> int:
    """Rows needed so that both the training and the held-out part hold a window and its successor."""
    return int(math.ceil(round((window + 1) / min(train_fraction, 1.0 - train_fraction), 9)))


# ---------------------------------------------------------------------------
# Reading and validation
# ---------------------------------------------------------------------------


def _require_column(df: pd.DataFrame, name: str, role: str, path) -> None:
    if name not in df.columns:
        close = difflib.get_close_matches(name, [str(c) for c in df.columns], n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise UserInputError(f"{role} column not found{hint}", file=path, column=name)


def parse_timestamps(raw: pd.Series, path, column: str) -> pd.Series:
    """Parse timestamps (ISO strings, datetimes, or numbers = seconds since epoch); check order."""
    if raw.isna().any():
        row = int(np.flatnonzero(raw.isna().to_numpy())[0]) + 1
        raise UserInputError("empty timestamp", file=path, column=column, row=row)
    if pd.api.types.is_datetime64_any_dtype(raw):
        ts = raw
    elif pd.api.types.is_numeric_dtype(raw) and not pd.api.types.is_bool_dtype(raw):
        ts = pd.to_datetime(raw.astype(float), unit="s", errors="coerce")
    else:
        text = raw.astype(str)
        ts = pd.to_datetime(text, errors="coerce", format="ISO8601")
        if ts.isna().any():
            ts = pd.to_datetime(text, errors="coerce", format="mixed")
    bad = ts.isna().to_numpy()
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise UserInputError(
            f"unparseable timestamp '{raw.iloc[row]}'", file=path, column=column, row=row + 1
        )
    if getattr(ts.dt, "tz", None) is not None:
        ts = ts.dt.tz_convert("UTC").dt.tz_localize(None)
    ns = ts.to_numpy(dtype="datetime64[ns]").astype(np.int64)
    d = np.diff(ns)
    if (d < 0).any():
        row = int(np.flatnonzero(d < 0)[0]) + 2
        raise UserInputError(
            f"timestamps go backwards ('{raw.iloc[row - 1]}' after '{raw.iloc[row - 2]}')",
            file=path,
            column=column,
            row=row,
        )
    if (d == 0).any():
        row = int(np.flatnonzero(d == 0)[0]) + 2
        raise UserInputError(f"duplicated timestamp '{raw.iloc[row - 1]}'", file=path, column=column, row=row)
    return ts.reset_index(drop=True)


def to_numeric_frame(df: pd.DataFrame, roles: Roles, path) -> tuple[pd.DataFrame, dict[str, str]]:
    """Convert every channel to float; text inside a numeric column is an error.

    A column without a single numeric value (free text such as an operator's
    name) is dropped and reported, unless it has a role.
    """
    out, dropped = {}, {}
    for col in df.columns:
        if col == roles.timestamp:
            continue
        s = df[col]
        if pd.api.types.is_bool_dtype(s) or pd.api.types.is_numeric_dtype(s):
            out[col] = s.astype(float).to_numpy()
            continue
        text = s.astype("string").str.strip()
        num = pd.to_numeric(text.where(text != ""), errors="coerce")
        bad = (text.notna() & (text != "") & num.isna()).to_numpy()
        if bad.any():
            if num.notna().any() or col in roles.columns():
                row = int(np.flatnonzero(bad)[0])
                raise UserInputError(
                    f"text '{s.iloc[row]}' in a numeric column", file=path, column=col, row=row + 1
                )
            dropped[str(col)] = "not numeric"
            continue
        out[col] = num.astype(float).to_numpy()
    return pd.DataFrame(out), dropped


# ---------------------------------------------------------------------------
# The stage
# ---------------------------------------------------------------------------


def _channel_table(table_path, kept: list[str], roles: Roles) -> pd.DataFrame:
    """The channel table of the kept channels, roles and concerns set from ``roles``."""
    if table_path is not None:
        table = read_channel_table(table_path).frame.reindex(kept).rename_axis("name").reset_index()
    else:
        table = pd.DataFrame({"name": kept})
    for col in CHANNEL_TABLE_COLUMNS:
        if col not in table.columns:
            table[col] = np.nan if col.startswith("alarm") else ""
    concern_of = {v: k for k, v in roles.safety.items()}
    table["role"] = [
        "target"
        if n == roles.target
        else "action"
        if n == roles.action
        else "safety"
        if n in concern_of
        else ""
        for n in table["name"]
    ]
    table["concern"] = [concern_of.get(n, "") for n in table["name"]]
    for col in ("unit", "subsystem", "description"):
        table[col] = table[col].fillna("").astype(str)
    return table[list(CHANNEL_TABLE_COLUMNS)]


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``ingest``: clean ``inputs["logs"]`` into ``logs.parquet``, ``channels.csv``, ``report.json``.

    The roles come from ``params`` (target and action named) or else from the
    ``role``/``concern`` columns of ``inputs["channels"]``. ``logs.parquet``
    holds ``timestamp``, ``segment``, ``split``, ``run`` (:mod:`pplc.runs`) and
    the kept channels.
    """
    roles = params.roles()
    channels_path = inputs.get("channels")
    if roles is None:
        if channels_path is None:
            raise UserInputError("give --target and --action, or a channel table with --channels")
        roles = read_channel_table(channels_path).roles(timestamp=params.timestamp)
    return ingest(inputs["logs"], outdir, roles, params, channels_path=channels_path, log=log)


def ingest(logs_path, outdir, roles: Roles, p: Params, channels_path=None, log=print) -> StageResult:
    """Clean ``logs_path`` given the ``roles`` of its columns (see :func:`run`)."""
    min_rows = max(MIN_ROWS, min_rows_for(p.window, p.train_fraction))
    path = Path(logs_path)
    df = read_table(path)
    if len(df) == 0:
        raise UserInputError("file has a header but no data rows", file=path)
    _require_column(df, roles.timestamp, "timestamp", path)
    for concern in roles.safety:
        if concern not in SAFETY_CONCERNS:
            raise UserInputError(
                f"unknown safety concern '{concern}' (expected one of {list(SAFETY_CONCERNS)})"
            )
    for name, role in [(roles.target, "target"), (roles.action, "action")] + [
        (c, f"safety ({k})") for k, c in roles.safety.items()
    ]:
        _require_column(df, name, role, path)
    if len(df) < min_rows:
        raise UserInputError(
            f"{len(df)} rows, but the configured window and split need at least {min_rows}", file=path
        )
    ts = parse_timestamps(df[roles.timestamp], path, roles.timestamp)
    values, dropped = to_numeric_frame(df, roles, path)
    if values[roles.target].isna().all():
        raise UserInputError("target channel is entirely empty (NaN)", file=path, column=roles.target)
    for col in roles.columns():
        if values[col].isna().all():
            raise UserInputError("role channel is entirely empty (NaN)", file=path, column=col)

    rows_in = len(values)
    t0 = ts.iloc[0]
    seconds = (ts - t0).dt.total_seconds().to_numpy()
    median_dt = float(np.median(np.diff(seconds))) if rows_in > 1 else 1.0
    grid, values = to_1hz_grid(seconds, values)
    log(f"ingest: {rows_in} rows, median interval {median_dt:.3g} s -> {len(grid)} s on the 1 Hz grid")

    repairs: dict[str, dict[str, int]] = {}
    repaired: dict[str, np.ndarray] = {}
    for col in values.columns:
        x = values[col]
        levels = x.nunique(dropna=True)
        if levels <= 1:
            if col in roles.columns():
                raise UserInputError("role channel is constant", file=path, column=col)
            dropped[str(col)] = "constant" if levels == 1 else "empty"
            continue
        rep = {"missing": int(x.isna().sum()), "spikes": 0, "stuck": 0, "interpolated": 0}
        if levels > FLAG_MAX_LEVELS:
            x, rep["spikes"] = hampel(x, p.hampel_half_window, p.hampel_n_sigma, p.hampel_min_share)
            arr, rep["stuck"] = mask_stuck(x.to_numpy(dtype=float), p.stuck_run_s)
        else:
            arr = x.to_numpy(dtype=float)
        arr, rep["interpolated"] = interpolate_short_gaps(arr, p.max_interp_s)
        repairs[str(col)] = rep
        nan_share = float(np.isnan(arr).mean())
        if nan_share > p.max_nan_fraction and col not in roles.columns():
            dropped[str(col)] = f"missing {nan_share:.1%} after repair"
            continue
        repaired[col] = arr
    values = pd.DataFrame(repaired)

    # Rows still incomplete cut the series; contiguous complete runs are segments.
    complete = ~values.isna().any(axis=1).to_numpy()
    starts, lengths = run_lengths(complete)
    keep_runs = lengths >= p.min_segment_s
    segment = np.full(len(grid), -1, dtype=np.int64)
    segments = []
    for k, (s, n) in enumerate(zip(starts[keep_runs], lengths[keep_runs])):
        segment[s : s + n] = k
        segments.append({"segment": k, "start": str(t0 + pd.Timedelta(seconds=int(grid[s]))), "rows": int(n)})
    keep = segment >= 0
    rows_out = int(keep.sum())
    if rows_out < min_rows:
        raise UserInputError(
            f"after cleaning only {rows_out} usable rows remain in segments of at least "
            f"{p.min_segment_s} s; at least {min_rows} are needed",
            file=path,
        )
    incomplete_by_channel = {
        str(c): int(values[c].isna().sum()) for c in values.columns if values[c].isna().any()
    }

    # The data facts, decided here once (pplc.runs): chronological split and contiguous runs.
    split = chronological_split(rows_out, p.train_fraction)
    meta = pd.DataFrame(
        {
            "timestamp": (t0 + pd.to_timedelta(grid[keep], unit="s")).astype("datetime64[ns]"),
            "segment": segment[keep],
            "split": split,
            "run": run_ids(segment[keep], split),
        }
    )
    clean = pd.concat([meta, values.loc[keep].reset_index(drop=True)], axis=1)
    kept = [c for c in clean.columns if c not in meta.columns]
    table = _channel_table(channels_path, kept, roles)

    report = {
        "source": str(path),
        "rows_in": rows_in,
        "rows_out": rows_out,
        "grid_seconds": int(len(grid)),
        "median_interval_s": median_dt,
        "resampled": bool(abs(median_dt - 1.0) > 1e-9 or len(grid) != rows_in),
        "channels_in": int(len(df.columns) - 1),
        "channels_out": len(kept),
        "roles": roles.as_dict(),
        "segments": segments,
        "split": {
            "train_fraction": p.train_fraction,
            "train_rows": int((split == "train").sum()),
            "test_rows": int((split == "test").sum()),
        },
        "runs": int(meta["run"].iloc[-1]) + 1,
        "rows_removed_incomplete": int((~complete).sum()),
        "rows_removed_short_segments": int(complete.sum() - rows_out),
        "incomplete_seconds_by_channel": incomplete_by_channel,
        "dropped": dropped,
        "repairs": repairs,
        "params": p.cleaning(),
    }
    outdir = Path(outdir)
    write_parquet(outdir / "logs.parquet", clean)
    write_csv(outdir / "channels.csv", table)
    write_json(outdir / "report.json", report)
    log(
        f"ingest: {rows_out} clean rows in {len(segments)} segments, {len(kept)} channels "
        f"({len(dropped)} dropped)"
    )
    totals = {k: sum(r[k] for r in repairs.values()) for k in ("spikes", "stuck", "interpolated")}
    return StageResult(
        metrics={
            "rows_in": rows_in,
            "rows_out": rows_out,
            "segments": len(segments),
            "runs": report["runs"],
            "train_rows": report["split"]["train_rows"],
            "test_rows": report["split"]["test_rows"],
            "channels_out": len(kept),
            "channels_dropped": len(dropped),
            **{f"repaired_{k}": v for k, v in totals.items()},
        },
        params={"roles": roles.as_dict()},
        artifacts=[outdir / "report.json", outdir / "channels.csv"],
    )


STAGE = Stage(
    name="ingest",
    help="clean raw logs (CSV/Parquet) into 1 Hz runs with a chronological split (source §5.1)",
    inputs={
        "logs": Input("raw logs, CSV or Parquet"),
        "channels": Input("channel table CSV (roles, units, alarms)", optional=True),
    },
    params=Params,
    run=run,
)
