"""``python -m pplc advise LOGS --results DIR``: a controller's recommendation for every row of a log.

::

    python -m pplc advise LOGS --results DIR [--algo td3|ddpg --seed 0 | --algo pi [--pi FILE]] [--guard]
                         [--out FILE]

``LOGS`` is a CSV or Parquet file with the channels of ingest's roles and the
timestamp column (read by :func:`pplc.io.read_table`), or ``-``: CSV rows on
stdin, header first, answered one output line per input row, flushed at
once (a live feed: send a row, read its answer, send the next). Writes CSV
``timestamp,swing_speed_m_min,reason`` to stdout or, atomically, to
``--out FILE``.

``--algo td3|ddpg`` loads ``agents/{algo}/seed{seed}/policy.pt``
(:class:`~pplc.controller.policy.Controller`); ``--algo pi`` the PI baseline
(:class:`~pplc.controller.pi.PIController`) from ``--pi FILE``, else from
``DIR/pi/controller.json``, else fitted on the spot from ``DIR``'s training
logs.

``--guard`` wraps the controller in the predictive guard
(:class:`~pplc.controller.predictive.PredictiveGuard`, ``DIR/forecast/model.json``
and the thresholds of ``DIR/reward/spec.json``): it caps the setpoint where
the line model foresees a threshold crossed, never raises it, and says so in
the reason column (``guard: velocity in 120 s``). It reads the concentration
and the five safety channels as well.

Bad *values* (text in a numeric cell, NaN, a backwards timestamp) are the
controller's business: it holds or slows down and says why. The user's
mistakes end with one line and exit status 2: a missing file, a missing
column (the timestamp or a channel the controller reads), an unreadable row
(a wrong number of fields, bytes that are not UTF-8), naming file, column and
row (1-based data row, header excluded).
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

OUTPUT_COLUMNS = ("timestamp", "swing_speed_m_min", "reason")


def add_parser(sub) -> None:
    """The ``advise`` subcommand (argument parsing only: nothing heavy is imported here)."""
    p = sub.add_parser(
        "advise",
        help="recommend a swing-speed setpoint for every row of a log (learned policy or PI)",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument("logs", help="CSV or Parquet log file, or - for CSV rows on stdin (header first)")
    p.add_argument("--results", required=True, type=Path, help="results root of a finished run")
    p.add_argument("--algo", default="td3", choices=["td3", "ddpg", "pi"], help="controller (default td3)")
    p.add_argument("--seed", type=int, default=0, help="learner seed of the policy (default 0)")
    p.add_argument(
        "--pi", type=Path, metavar="FILE", help="PI controller JSON (default DIR/pi/controller.json)"
    )
    p.add_argument(
        "--guard",
        action="store_true",
        help="cap the setpoint where the line model (DIR/forecast/model.json) foresees a threshold crossed",
    )
    p.add_argument(
        "--out", type=Path, metavar="FILE", help="write the CSV here (atomically) instead of stdout"
    )
    p.set_defaults(stage=None, handler=run)


def load_controller(args, channel_names=None):
    """The controller ``args`` name (a :class:`~pplc.io.UserInputError` if its files are missing)."""
    controller = _load_bare(args, channel_names)
    if not getattr(args, "guard", False):
        return controller
    from pplc.controller.files import results_file
    from pplc.controller.predictive import PredictiveGuard

    return PredictiveGuard.from_files(
        controller, results_file(args.results, "forecast"), results_file(args.results, "reward")
    )


def _load_bare(args, channel_names=None):
    if args.algo == "pi":
        from pplc.controller.files import FILES
        from pplc.controller.pi import PIController

        path = args.pi or Path(args.results) / FILES["pi"][0]
        if args.pi is not None or path.is_file():
            return PIController.load(path, channel_names=channel_names)
        print(f"advise: {path} not found; fitting the PI controller on {args.results}", file=sys.stderr)
        return PIController.fit_results(args.results, channel_names=channel_names)
    from pplc.controller.policy import Controller

    return Controller.load(args.results, args.algo, args.seed, channel_names=channel_names)


def _check_columns(columns, controller, source) -> None:
    from pplc.io import UserInputError

    present = set(map(str, columns))
    for name in (controller.timestamp, *controller.channels):
        if name not in present:
            raise UserInputError("column not found (the controller reads it)", file=source, column=name)


def seconds(column):
    """A timestamp column as float seconds (NaN where unparseable): numbers, datetimes or text."""
    import numpy as np
    import pandas as pd

    if pd.api.types.is_datetime64_any_dtype(column):
        ts = column.dt.tz_convert("UTC").dt.tz_localize(None) if column.dt.tz is not None else column
    elif pd.api.types.is_numeric_dtype(column) and not pd.api.types.is_bool_dtype(column):
        return column.to_numpy(dtype=np.float64)
    else:
        numeric = pd.to_numeric(column, errors="coerce")
        if numeric.notna().all():
            return numeric.to_numpy(dtype=np.float64)
        ts = pd.to_datetime(column.astype(str), errors="coerce", format="ISO8601", utc=True).dt.tz_localize(
            None
        )
        if ts.isna().any():
            alt = pd.to_datetime(
                column.astype(str), errors="coerce", format="mixed", utc=True
            ).dt.tz_localize(None)
            ts = ts.fillna(alt)
    ns = ts.to_numpy(dtype="datetime64[ns]")
    out = ns.astype(np.int64) / 1e9
    out[np.isnat(ns)] = np.nan
    return out


def _advise_file(args, write) -> None:
    import numpy as np
    import pandas as pd

    from pplc.io import read_table

    frame = read_table(args.logs)
    controller = load_controller(args)
    _check_columns(frame.columns, controller, args.logs)
    names = [
        *controller.channels,
        *([controller.action_channel] if controller.action_channel in frame else []),
    ]
    controller.set_channel_names(names)
    values = np.column_stack([pd.to_numeric(frame[c], errors="coerce").to_numpy(np.float64) for c in names])
    stamps = frame[controller.timestamp]
    t = seconds(stamps)
    shown = stamps.astype(str).to_numpy()
    for i in range(len(frame)):
        speed, reason = controller.act_array(values[i], t[i])
        write(shown[i], speed, reason)


def _advise_stdin(args, write) -> None:
    from pplc.io import UserInputError

    controller = load_controller(args)
    source = "stdin"
    stream = sys.stdin.buffer

    def fields(raw: bytes, row: int) -> list[str]:
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise UserInputError("not UTF-8 text", file=source, row=row) from None
        try:
            return next(csv.reader([text.rstrip("\r\n")]))
        except (csv.Error, StopIteration):
            raise UserInputError("not a readable CSV row", file=source, row=row) from None

    first = stream.readline()
    if not first.strip():
        raise UserInputError("no header row", file=source)
    header = fields(first, 0)
    _check_columns(header, controller, source)
    row = 0
    for raw in iter(stream.readline, b""):
        if not raw.strip():
            continue
        row += 1
        cells = fields(raw, row)
        if len(cells) != len(header):
            raise UserInputError(f"{len(cells)} fields, the header has {len(header)}", file=source, row=row)
        record = dict(zip(header, cells))
        speed, reason = controller.act(record)
        write(record[controller.timestamp], speed, reason)


def run(args) -> int:
    """The ``advise`` command; its exit status (a user error raises :class:`~pplc.io.UserInputError`)."""
    from pplc.io import UserInputError, atomic_path

    streaming = args.logs == "-"
    if not streaming and not Path(args.logs).is_file():
        raise UserInputError("file not found", file=args.logs)

    def advise(out) -> None:
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(OUTPUT_COLUMNS)
        out.flush()

        def write(stamp, speed, reason):
            writer.writerow((stamp, f"{speed:.6g}", reason))
            if streaming:
                out.flush()

        (_advise_stdin if streaming else _advise_file)(args, write)
        out.flush()

    if args.out is None:
        advise(sys.stdout)
    else:
        with atomic_path(args.out) as tmp, open(tmp, "w", newline="") as fh:
            advise(fh)
    return 0
