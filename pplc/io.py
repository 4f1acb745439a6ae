"""File helpers shared by every stage: user-facing errors, reading users' tables, atomic writes.

Outputs are written to a temporary file beside the destination and renamed
into place, so an interrupted or failed job never leaves a half-written file.
"""

from __future__ import annotations

import json
import os
import secrets
from contextlib import contextmanager
from pathlib import Path


class UserInputError(ValueError):
    """A mistake in what the user handed in (file, column, value, config).

    The CLI prints it as one line and exits with status 2, without a
    traceback. Anything else raised inside a stage is a bug and keeps its
    traceback.
    """

    def __init__(self, message: str, *, file=None, column=None, row=None):
        parts = []
        if file is not None:
            parts.append(str(file))
        if column is not None:
            parts.append(f"column '{column}'")
        if row is not None:
            parts.append(f"row {row}")
        prefix = ", ".join(parts)
        super().__init__(f"{prefix}: {message}" if prefix else message)
        self.file, self.column, self.row = file, column, row


def read_table(path):
    """Read a user's CSV or Parquet file; anything else is a :class:`UserInputError`."""
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise UserInputError("file not found", file=path)
    with open(path, "rb") as fh:
        head = fh.read(4096)
    if not head:
        raise UserInputError("file is empty", file=path)
    if head[:4] == b"PAR1" or path.suffix.lower() in (".parquet", ".pq"):
        try:
            return pd.read_parquet(path)
        except Exception as exc:  # pyarrow raises many types for a damaged file
            raise UserInputError(
                f"not a readable Parquet file ({exc.__class__.__name__})", file=path
            ) from None
    if path.suffix.lower() not in (".csv", ".txt", ".tsv", ""):
        raise UserInputError(f"not a CSV or Parquet file (suffix '{path.suffix}')", file=path)
    try:
        sample = head.decode("utf-8")
    except UnicodeDecodeError as exc:
        if exc.start < len(head) - 4:  # not just a multi-byte character cut at the end of the sample
            raise UserInputError("not a CSV or Parquet file (binary content)", file=path) from None
        sample = head[: exc.start].decode("utf-8")
    sep = "\t" if path.suffix.lower() == ".tsv" or sample.count("\t") > sample.count(",") else ","
    try:
        return pd.read_csv(path, sep=sep, low_memory=False)
    except pd.errors.EmptyDataError:
        raise UserInputError("file is empty", file=path) from None
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise UserInputError(f"not a readable CSV file: {str(exc).splitlines()[0]}", file=path) from None


@contextmanager
def atomic_path(path):
    """Yield a fresh temporary path beside ``path``; rename it onto ``path`` on success.

    The temporary file is created with mode 0666 filtered by the process
    umask (by the OS, so the umask is never changed, which would race with
    other threads), i.e. the usual mode of a new file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    while True:
        tmp = path.parent / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
        try:
            os.close(os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
            break
        except FileExistsError:  # pragma: no cover - 32 random bits collided
            continue
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_json(path, obj) -> None:
    write_text(path, json.dumps(obj, indent=2, sort_keys=False, default=_json_default) + "\n")


def read_json(path):
    return json.loads(Path(path).read_text())


def write_parquet(path, df) -> None:
    with atomic_path(path) as tmp:
        df.to_parquet(tmp, index=False)


def write_csv(path, df, **kwargs) -> None:
    with atomic_path(path) as tmp:
        df.to_csv(tmp, index=False, **kwargs)


def save_figure(path, fig, dpi: int = 120) -> None:
    """Save a matplotlib figure (made with :func:`pplc.plots.subplots`) atomically."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format=Path(path).suffix.lstrip(".") or "png")


def _json_default(o):
    import numpy as np

    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
