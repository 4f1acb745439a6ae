#!/usr/bin/env python
"""Compare two PPLC results roots file by file and report what differs.

Usage::

    python scripts/compare_results.py RESULTS_A RESULTS_B [--atol 1e-9] [--rtol 0] [--json diff.json]

Two runs of the workflow with the same config should write the same results. This script walks both
trees, lists the files found on one side only, and compares every common file by its content type:

* ``.parquet``, ``.csv`` and ``.tsv`` tables: column names, row counts and values column by column
  (numeric columns by max |Δ| and the count of differing cells, other columns by the count of
  differing cells);
* ``.json``: recursively by key, numbers within the tolerance; the dotted key paths that differ;
* ``.pt`` model files: loaded with ``torch.load(path, map_location="cpu", weights_only=True)`` (nothing
  else is ever unpickled), nested dicts and lists compared recursively, tensors by shape, dtype and
  max |Δ|, other values by equality;
* ``.png`` and other binary files: by bytes only (a re-rendered figure can differ in bytes and look
  the same, so such a difference is reported with that note);
* other text files: line by line.

Byte-identical files are equal without being parsed. Two numbers are equal when
``|a - b| <= atol + rtol * max(|a|, |b|)`` (default: exact); NaN equals NaN.

What is ignored, and why: what differs between any two runs even when the results do not.

* paths: ``mlflow.db``, ``mlartifacts/`` and ``.mlflow/`` (MLflow run ids and timestamps),
  ``benchmarks/`` (Snakemake benchmark TSVs: timings), ``logs/`` (job logs), ``.snakemake*``
  (Snakemake bookkeeping), any ``cache/`` folder and ``*.tmp`` (scratch); more with ``--ignore GLOB``
  (matched against the relative path and against the file or folder name);
* keys of JSON and ``.pt`` dicts and table columns whose whole name is a timing (see ``TIMING_KEY``:
  ``seconds``, ``fit_seconds``, ``wall_s``, ``elapsed``, ``duration``, ``steps_per_second``,
  ``ms_per_gradient_step``, ...;
  not a fact counted in seconds such as ``blocked_seconds``);
  more with ``--ignore-key NAME`` (a name or a glob).

Exit status: 0 equal (within tolerance), 1 different, 2 bad usage (e.g. a folder that does not exist).
"""

from __future__ import annotations

import argparse
import filecmp
import fnmatch
import json
import math
import os
import re
import sys
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

IGNORED_DIRS = ("mlartifacts", ".mlflow", "benchmarks", "logs", "cache", ".snakemake*")
IGNORED_FILES = ("mlflow.db", "*.tmp", ".snakemake*")
# Whole names only: a fact measured in seconds (blocked_seconds, alarm_seconds_vacuum,
# forced_stop_seconds_total) is a result, not a timing, and must be compared.
TIMING_KEY = re.compile(
    r"^(secs?|time_s|wall(_s)?|elapsed(_s)?|(wall|fit|train|eval)_seconds"
    r"|(seed_)?(updates|steps)_per_s(econd)?|ms_per_[a-z_]+)$"
    r"|^seconds_"  # a timing named first: seconds_simulate, seconds_total
)
TIMING_NAMES = frozenset({"seconds", "duration"})
TABLE_SEPARATORS = {".parquet": None, ".csv": ",", ".tsv": "\t"}
FIGURE_SUFFIXES = frozenset({".png", ".jpg", ".jpeg", ".gif", ".pdf", ".webp"})
BYTES_ONLY_KINDS = ("figure", "binary")
MAX_DETAILS = 20
MAX_TEXT_DETAILS = 5
MAX_NAMES = 12


# --------------------------------------------------------------------------- rules


@dataclass(frozen=True)
class Rules:
    """What counts as equal and what is left out of the comparison."""

    atol: float = 0.0
    rtol: float = 0.0
    ignore_globs: tuple[str, ...] = ()
    ignore_keys: tuple[str, ...] = ()

    def close_array(self, x, y):
        """Element-wise equality of two float arrays within the tolerance; NaN equals NaN."""
        import numpy as np

        with np.errstate(invalid="ignore", over="ignore"):
            same = (x == y) | (np.isnan(x) & np.isnan(y))
            finite = np.isfinite(x) & np.isfinite(y)
            tol = self.atol + self.rtol * np.maximum(np.abs(x), np.abs(y))
            return same | (finite & (np.abs(x - y) <= tol))

    def close(self, a: float, b: float) -> bool:
        """Two numbers equal within the tolerance (ints exactly when they are equal)."""
        import numpy as np

        if a == b:
            return True
        return bool(self.close_array(np.array([a], dtype=float), np.array([b], dtype=float))[0])

    def ignored_key(self, name: Any) -> bool:
        """A JSON key, ``.pt`` dict key or table column that is a timing or named by ``--ignore-key``."""
        name = str(name)
        if name in TIMING_NAMES or TIMING_KEY.search(name):
            return True
        return any(fnmatch.fnmatchcase(name, pattern) for pattern in self.ignore_keys)

    def ignored_path(self, rel: str, is_dir: bool) -> bool:
        """A file or folder (path relative to the root) that is left out of the walk."""
        name = rel.rsplit("/", 1)[-1]
        builtin = IGNORED_DIRS if is_dir else IGNORED_FILES
        if any(fnmatch.fnmatchcase(name, pattern) for pattern in builtin):
            return True
        return any(fnmatch.fnmatchcase(rel, g) or fnmatch.fnmatchcase(name, g) for g in self.ignore_globs)

    def describe(self) -> str:
        if not (self.atol or self.rtol):
            return "exact"
        return f"atol={self.atol:g} rtol={self.rtol:g}"


@dataclass
class FileResult:
    """The comparison of one file present in both roots."""

    path: str
    kind: str
    equal: bool
    identical: bool = False
    summary: str = ""
    details: list[str] = field(default_factory=list)
    data: dict[str, Any] = field(default_factory=dict)


@dataclass
class Comparison:
    """The comparison of two results roots."""

    a: str
    b: str
    rules: Rules
    files: list[FileResult]
    only_in_a: list[str]
    only_in_b: list[str]
    ignored_in_a: int
    ignored_in_b: int

    @property
    def differing(self) -> list[FileResult]:
        return [r for r in self.files if not r.equal]

    @property
    def equal(self) -> bool:
        return not (self.differing or self.only_in_a or self.only_in_b)

    def counts(self) -> dict[str, int]:
        return {
            "files compared": len(self.files),
            "equal": sum(r.equal for r in self.files),
            "differing": len(self.differing),
            "only in A": len(self.only_in_a),
            "only in B": len(self.only_in_b),
        }


# --------------------------------------------------------------------------- formatting helpers


def fmt(value: Any) -> str:
    """A number or value, short."""
    if isinstance(value, float):
        return f"{value:.6g}"
    text = repr(value) if isinstance(value, str) else str(value)
    return text if len(text) <= 60 else text[:57] + "..."


def brief(value: Any) -> Any:
    """A value as it goes into the JSON report: plain scalars as they are, anything else as short text."""
    if value is None or isinstance(value, bool | int | float):
        return value
    text = value if isinstance(value, str) else repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def name_list(names: list[str]) -> str:
    shown = ", ".join(str(n) for n in names[:MAX_NAMES])
    return shown if len(names) <= MAX_NAMES else f"{shown} and {len(names) - MAX_NAMES} more"


def plural(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def max_abs_diff(x, y, differ) -> float | None:
    """The largest |x - y| over the differing elements, NaN pairs left out; None when there is none."""
    import numpy as np

    with np.errstate(invalid="ignore", over="ignore"):
        d = np.abs(x[differ] - y[differ])
    d = d[~np.isnan(d)]
    return float(d.max()) if d.size else None


# --------------------------------------------------------------------------- walking the trees


def list_files(root: Path, rules: Rules) -> tuple[set[str], int]:
    """Relative paths of the files under ``root`` that are not ignored, and how many paths were ignored."""
    files: set[str] = set()
    ignored = 0
    for dirpath, dirnames, filenames in os.walk(root):
        rel_dir = Path(dirpath).relative_to(root)
        kept = []
        for name in sorted(dirnames):
            if rules.ignored_path((rel_dir / name).as_posix(), is_dir=True):
                ignored += 1
            else:
                kept.append(name)
        dirnames[:] = kept
        for name in filenames:
            rel = (rel_dir / name).as_posix()
            if rules.ignored_path(rel, is_dir=False):
                ignored += 1
            else:
                files.add(rel)
    return files, ignored


def file_kind(rel: str) -> str:
    suffix = Path(rel).suffix.lower()
    if suffix in TABLE_SEPARATORS:
        return "table"
    if suffix == ".json":
        return "json"
    if suffix in (".pt", ".pth"):
        return "torch"
    if suffix in FIGURE_SUFFIXES:
        return "figure"
    return "text"


def compare_roots(a: Path, b: Path, rules: Rules) -> Comparison:
    files_a, ignored_a = list_files(a, rules)
    files_b, ignored_b = list_files(b, rules)
    results = [compare_file(rel, a, b, rules) for rel in sorted(files_a & files_b)]
    return Comparison(
        a=str(a),
        b=str(b),
        rules=rules,
        files=results,
        only_in_a=sorted(files_a - files_b),
        only_in_b=sorted(files_b - files_a),
        ignored_in_a=ignored_a,
        ignored_in_b=ignored_b,
    )


def compare_file(rel: str, a_root: Path, b_root: Path, rules: Rules) -> FileResult:
    """Byte-identical files are equal; anything else goes to the comparer of its kind."""
    pa, pb = a_root / rel, b_root / rel
    kind = file_kind(rel)
    if filecmp.cmp(pa, pb, shallow=False):
        return FileResult(rel, kind, equal=True, identical=True)
    comparer = COMPARERS[kind]
    try:
        return comparer(rel, pa, pb, rules)
    except Exception as exc:  # an unreadable file is a difference to report, not a crash
        return FileResult(rel, kind, equal=False, summary=f"could not compare: {type(exc).__name__}: {exc}")


# --------------------------------------------------------------------------- tables


def read_table(path: Path):
    import pandas as pd

    suffix = path.suffix.lower()
    if suffix == ".parquet":
        df = pd.read_parquet(path)
    else:
        df = pd.read_csv(path, sep=TABLE_SEPARATORS[suffix])
    if not isinstance(df.index, pd.RangeIndex):
        df = df.reset_index()
    return df


def is_number_column(s) -> bool:
    from pandas.api import types

    return types.is_numeric_dtype(s) and not types.is_bool_dtype(s) and not types.is_complex_dtype(s)


def equal_cells(sa, sb):
    """Cell-wise equality of two non-numeric columns (missing equals missing), as a bool array."""
    a, b = sa.reset_index(drop=True), sb.reset_index(drop=True)
    try:
        same = (a == b) | (a.isna() & b.isna())
        if same.dtype == bool:
            return same.to_numpy()
    except (TypeError, ValueError):
        pass
    return (a.astype(str) == b.astype(str)).to_numpy()


def compare_column(sa, sb, rules: Rules) -> dict[str, Any] | None:
    """How two columns of the same length differ, or None when they are equal."""
    import numpy as np

    dtype = None if sa.dtype == sb.dtype else f"{sa.dtype} vs {sb.dtype}"
    worst = None
    if is_number_column(sa) and is_number_column(sb):
        x = sa.to_numpy(dtype="float64", na_value=np.nan)
        y = sb.to_numpy(dtype="float64", na_value=np.nan)
        differ = ~rules.close_array(x, y)
        worst = max_abs_diff(x, y, differ)
    else:
        differ = ~equal_cells(sa, sb)
    cells = int(differ.sum())
    if cells == 0 and dtype is None:
        return None
    return {"cells": cells, "max_abs_diff": worst, "dtype": dtype}


def describe_column(diff: dict[str, Any], rows: int) -> str:
    text = f"{diff['column']}: {diff['cells']} of {rows} cells differ"
    if diff["max_abs_diff"] is not None:
        text += f", max |Δ| {fmt(diff['max_abs_diff'])}"
    if diff["dtype"]:
        text += f" (dtype {diff['dtype']})"
    return text


def compare_tables(rel: str, pa: Path, pb: Path, rules: Rules) -> FileResult:
    a, b = read_table(pa), read_table(pb)
    ignored = sorted({str(c) for c in [*a.columns, *b.columns] if rules.ignored_key(c)})
    a = a[[c for c in a.columns if not rules.ignored_key(c)]]
    b = b[[c for c in b.columns if not rules.ignored_key(c)]]
    only_a = [str(c) for c in a.columns if c not in b.columns]
    only_b = [str(c) for c in b.columns if c not in a.columns]
    common = [c for c in a.columns if c in b.columns]
    rows = min(len(a), len(b))
    columns = []
    for c in common:
        diff = compare_column(a[c].iloc[:rows], b[c].iloc[:rows], rules)
        if diff is not None:
            columns.append({"column": str(c), **diff})

    parts = []
    if only_a:
        parts.append(f"columns only in A: {name_list(only_a)}")
    if only_b:
        parts.append(f"columns only in B: {name_list(only_b)}")
    if len(a) != len(b):
        parts.append(f"rows A {len(a)} vs B {len(b)} (values compared on the first {rows})")
    if columns:
        text = f"{len(columns)} of {plural(len(common), 'common column')} differ"
        worst = max((c for c in columns if c["max_abs_diff"] is not None), default=None, key=_abs_diff)
        if worst is not None:
            text += f"; max |Δ| {fmt(worst['max_abs_diff'])} at {worst['column']}"
        parts.append(text)
    elif parts:
        parts.append(f"values equal on the {plural(len(common), 'common column')}")

    details = [describe_column(c, rows) for c in columns[:MAX_DETAILS]]
    if len(columns) > MAX_DETAILS:
        details.append(f"... and {len(columns) - MAX_DETAILS} more columns")
    data = {
        "rows_a": len(a),
        "rows_b": len(b),
        "columns_only_in_a": only_a,
        "columns_only_in_b": only_b,
        "ignored_columns": ignored,
        "columns": columns,
    }
    return FileResult(rel, "table", equal=not parts, summary="; ".join(parts), details=details, data=data)


def _abs_diff(diff: dict[str, Any]) -> float:
    return diff.get("abs_diff", diff.get("max_abs_diff")) or 0.0


# --------------------------------------------------------------------------- nested values (JSON, .pt)


def is_tensor(value: Any) -> bool:
    return hasattr(value, "detach") and hasattr(value, "shape")


def is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def join(path: str, key: Any) -> str:
    return f"{path}.{key}" if path else str(key)


def walk_diff(a: Any, b: Any, rules: Rules, path: str = "") -> Iterator[dict[str, Any]]:
    """The differences between two nested values, one record per differing leaf or key."""
    if isinstance(a, dict) and isinstance(b, dict):
        yield from diff_dicts(a, b, rules, path)
    elif isinstance(a, list | tuple) and isinstance(b, list | tuple):
        yield from diff_sequences(a, b, rules, path)
    elif is_tensor(a) and is_tensor(b):
        yield from diff_tensors(a, b, rules, path)
    elif is_number(a) and is_number(b):
        if not rules.close(a, b):
            yield {"path": path, "kind": "value", "a": a, "b": b, "abs_diff": abs(a - b)}
    elif type(a) is not type(b) or not _equal(a, b):
        yield {"path": path, "kind": "value", "a": brief(a), "b": brief(b), "abs_diff": None}


def _equal(a: Any, b: Any) -> bool:
    try:
        return bool(a == b)
    except (TypeError, ValueError, RuntimeError):
        return repr(a) == repr(b)


def diff_dicts(a: dict, b: dict, rules: Rules, path: str) -> Iterator[dict[str, Any]]:
    for key in [*a, *(k for k in b if k not in a)]:
        if rules.ignored_key(key):
            continue
        sub = join(path, key)
        if key not in b:
            yield {"path": sub, "kind": "only_a", "a": brief(a[key])}
        elif key not in a:
            yield {"path": sub, "kind": "only_b", "b": brief(b[key])}
        else:
            yield from walk_diff(a[key], b[key], rules, sub)


def diff_sequences(a, b, rules: Rules, path: str) -> Iterator[dict[str, Any]]:
    for i, (x, y) in enumerate(zip(a, b)):
        yield from walk_diff(x, y, rules, f"{path}[{i}]")
    if len(a) != len(b):
        yield {"path": path, "kind": "length", "a": len(a), "b": len(b)}


def diff_tensors(a, b, rules: Rules, path: str) -> Iterator[dict[str, Any]]:
    if tuple(a.shape) != tuple(b.shape):
        yield {"path": path, "kind": "shape", "a": list(a.shape), "b": list(b.shape)}
        return
    if a.dtype != b.dtype:
        yield {"path": path, "kind": "dtype", "a": str(a.dtype), "b": str(b.dtype)}
    x = a.detach().cpu().double().numpy().ravel()
    y = b.detach().cpu().double().numpy().ravel()
    differ = ~rules.close_array(x, y)
    n = int(differ.sum())
    if n:
        yield {
            "path": path,
            "kind": "tensor",
            "elements": n,
            "of": int(x.size),
            "abs_diff": max_abs_diff(x, y, differ),
        }


def describe_diff(d: dict[str, Any]) -> str:
    path = d["path"] or "(top level)"
    kind = d["kind"]
    if kind == "tensor":
        return f"{path}: {d['elements']} of {d['of']} elements differ, max |Δ| {fmt(d['abs_diff'])}"
    if kind in ("length", "shape", "dtype"):
        return f"{path}: {kind} {fmt(d['a'])} vs {fmt(d['b'])}"
    text = f"{path}: {fmt(d['a'])} vs {fmt(d['b'])}"
    return text + (f" (|Δ| {fmt(d['abs_diff'])})" if d["abs_diff"] is not None else "")


def tree_result(rel: str, kind: str, diffs: list[dict[str, Any]]) -> FileResult:
    """Summary and detail lines for the differences of a JSON or ``.pt`` file."""
    only_a = [d["path"] for d in diffs if d["kind"] == "only_a"]
    only_b = [d["path"] for d in diffs if d["kind"] == "only_b"]
    changed = [d for d in diffs if d["kind"] not in ("only_a", "only_b")]
    parts = []
    if changed:
        text = f"{plural(len(changed), 'key')} differ" + ("s" if len(changed) == 1 else "")
        worst = max((d for d in changed if d.get("abs_diff") is not None), default=None, key=_abs_diff)
        if worst is not None:
            text += f"; max |Δ| {fmt(worst['abs_diff'])} at {worst['path'] or '(top level)'}"
        parts.append(text)
    if only_a:
        parts.append(f"keys only in A: {name_list(only_a)}")
    if only_b:
        parts.append(f"keys only in B: {name_list(only_b)}")
    details = [describe_diff(d) for d in changed[:MAX_DETAILS]]
    if len(changed) > MAX_DETAILS:
        details.append(f"... and {len(changed) - MAX_DETAILS} more keys")
    return FileResult(
        rel, kind, equal=not parts, summary="; ".join(parts), details=details, data={"differences": diffs}
    )


def compare_json(rel: str, pa: Path, pb: Path, rules: Rules) -> FileResult:
    a = json.loads(pa.read_text(encoding="utf-8"))
    b = json.loads(pb.read_text(encoding="utf-8"))
    return tree_result(rel, "json", list(walk_diff(a, b, rules)))


def compare_torch(rel: str, pa: Path, pb: Path, rules: Rules) -> FileResult:
    import torch

    try:
        a = torch.load(pa, map_location="cpu", weights_only=True)
        b = torch.load(pb, map_location="cpu", weights_only=True)
    except Exception as exc:  # not a weights-only file: never unpickle it, fall back to bytes
        result = compare_bytes(rel, pa, pb, rules, kind="binary")
        result.summary += f" (not loadable with weights_only=True: {type(exc).__name__})"
        return result
    return tree_result(rel, "torch", list(walk_diff(a, b, rules)))


# --------------------------------------------------------------------------- text and bytes


def compare_text(rel: str, pa: Path, pb: Path, rules: Rules) -> FileResult:
    try:
        lines_a = pa.read_text(encoding="utf-8").splitlines()
        lines_b = pb.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError:
        return compare_bytes(rel, pa, pb, rules, kind="binary")
    differing = [i for i, (x, y) in enumerate(zip(lines_a, lines_b)) if x != y]
    parts = []
    if differing:
        parts.append(f"{len(differing)} of {plural(min(len(lines_a), len(lines_b)), 'line')} differ")
    if len(lines_a) != len(lines_b):
        parts.append(f"lines A {len(lines_a)} vs B {len(lines_b)}")
    details = [f"line {i + 1}: {fmt(lines_a[i])} vs {fmt(lines_b[i])}" for i in differing[:MAX_TEXT_DETAILS]]
    data = {"lines_a": len(lines_a), "lines_b": len(lines_b), "differing_lines": [i + 1 for i in differing]}
    return FileResult(rel, "text", equal=not parts, summary="; ".join(parts), details=details, data=data)


def compare_bytes(rel: str, pa: Path, pb: Path, rules: Rules, kind: str = "figure") -> FileResult:
    """Only called when the bytes differ (byte-identical files never get here)."""
    size_a, size_b = pa.stat().st_size, pb.stat().st_size
    noun = "figures" if kind == "figure" else "binary files"
    sizes = f"A {plural(size_a, 'byte')}, B {plural(size_b, 'byte')}"
    summary = f"bytes differ ({sizes}); {noun} are compared by bytes only"
    return FileResult(rel, kind, equal=False, summary=summary, data={"bytes_a": size_a, "bytes_b": size_b})


COMPARERS = {
    "table": compare_tables,
    "json": compare_json,
    "torch": compare_torch,
    "figure": compare_bytes,
    "text": compare_text,
}


# --------------------------------------------------------------------------- report


def print_report(c: Comparison, out=sys.stdout) -> None:
    def say(line: str = "") -> None:
        print(line, file=out)

    say("Comparing results roots")
    say(f"  A: {c.a}")
    say(f"  B: {c.b}")
    say(f"  tolerance: {c.rules.describe()}")
    say(f"  ignored paths (timings, logs, MLflow, caches): {c.ignored_in_a} in A, {c.ignored_in_b} in B")
    if c.differing:
        say()
        say(f"Differing files ({len(c.differing)}):")
        for r in c.differing:
            say(f"  {r.path}: {r.summary}")
            for line in r.details:
                say(f"      {line}")
    for label, paths in (("A", c.only_in_a), ("B", c.only_in_b)):
        if paths:
            say()
            say(f"Only in {label} ({len(paths)}):")
            for path in paths:
                say(f"  {path}")
    say()
    say("Summary")
    not_identical = sum(r.equal and not r.identical for r in c.files)
    for name, n in c.counts().items():
        extra = f" ({not_identical} not byte-identical)" if name == "equal" and not_identical else ""
        say(f"  {name:<16}{n:>6}{extra}")
    bytes_only = sum(r.kind in BYTES_ONLY_KINDS for r in c.files)
    if bytes_only:
        say(f"note: {plural(bytes_only, 'figure/binary file')} compared by bytes only")
    say(f"Result: {'EQUAL' if c.equal else 'DIFFERENT'}")


def jsonable(value: Any) -> Any:
    """Non-finite floats as text, so the report is strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    return value


def report_dict(c: Comparison) -> dict[str, Any]:
    return jsonable(
        {
            "a": c.a,
            "b": c.b,
            "atol": c.rules.atol,
            "rtol": c.rules.rtol,
            "ignore": list(c.rules.ignore_globs),
            "ignore_keys": list(c.rules.ignore_keys),
            "equal": c.equal,
            "counts": c.counts(),
            "only_in_a": c.only_in_a,
            "only_in_b": c.only_in_b,
            "ignored_in_a": c.ignored_in_a,
            "ignored_in_b": c.ignored_in_b,
            "files": [asdict(r) for r in c.files],
        }
    )


# --------------------------------------------------------------------------- command line


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n", 1)[0],
        epilog="Exit status: 0 equal (within tolerance), 1 different, 2 bad usage.",
    )
    parser.add_argument("a", type=Path, help="first results root (A)")
    parser.add_argument("b", type=Path, help="second results root (B)")
    parser.add_argument("--atol", type=float, default=0.0, help="absolute tolerance for numbers (default 0)")
    parser.add_argument("--rtol", type=float, default=0.0, help="relative tolerance for numbers (default 0)")
    parser.add_argument(
        "--ignore", action="append", default=[], metavar="GLOB", help="also skip these paths (repeatable)"
    )
    parser.add_argument(
        "--ignore-key",
        action="append",
        default=[],
        metavar="NAME",
        help="also skip these JSON keys / table columns (repeatable)",
    )
    parser.add_argument("--json", type=Path, metavar="OUT", dest="json_out", help="write the full comparison")
    return parser.parse_args(argv)


def usage_error(args: argparse.Namespace) -> str | None:
    for label, root in (("A", args.a), ("B", args.b)):
        if not root.exists():
            return f"results root {label} does not exist: {root}"
        if not root.is_dir():
            return f"results root {label} is not a folder: {root}"
    if args.atol < 0 or args.rtol < 0:
        return "--atol and --rtol must not be negative"
    return None


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    error = usage_error(args)
    if error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    rules = Rules(
        atol=args.atol,
        rtol=args.rtol,
        ignore_globs=tuple(g.rstrip("/") for g in args.ignore),
        ignore_keys=tuple(args.ignore_key),
    )
    comparison = compare_roots(args.a, args.b, rules)
    print_report(comparison)
    if args.json_out:
        try:
            args.json_out.write_text(
                json.dumps(report_dict(comparison), indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
            )
        except OSError as exc:
            print(f"error: cannot write {args.json_out}: {exc}", file=sys.stderr)
            return 2
    return 0 if comparison.equal else 1


if __name__ == "__main__":
    sys.exit(main())
