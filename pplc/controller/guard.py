"""The guard in front of every controller: ingest's repairs that work online, and the checks on raw rows.

A controller acts on *raw* monitoring rows, one per second, as the dredger's
monitoring system delivers them; the models behind it were trained on rows
that :mod:`pplc.ingest` had cleaned. :class:`RowGuard` applies the part of
that cleaning that can be done causally, with ingest's own parameters (read
from ``clean/report.json``), and tells the controller whether a row can be
acted on:

- **time**: rows live on ingest's 1 s grid (the timestamp rounded to the
  second). An unparseable timestamp, or one not later than the last accepted
  row's, makes the row unusable (:attr:`Verdict.SKIP`). A gap of up to
  ``max_interp_s`` is bridged (the missing seconds count as dropouts); a longer
  one restarts the guard and the controller's history, as ingest cuts the
  series there.
- **plausibility**: a reading outside the training range of the channel
  widened by ``plausible_margin`` of that range on each side is not a
  measurement (a sensor fault, a unit error, a gross spike).
- **spikes**: ingest's Hampel filter (:func:`pplc.cleaning.hampel`): median
  and MAD over ``2 * hampel_half_window + 1`` seconds, the same ``n_sigma``,
  the same sigma floor (the channel's typical one-step change) and the same
  ``min_share`` of its 1-99 % range. Online the window can only trail the
  newest reading: one far from the trailing median is *in doubt* (a spike, or
  the first seconds of a real step), replaced by that median, and the
  controller holds (``"hold: spike <channel>"``). ``hampel_half_window``
  seconds later the window is centred on that reading, as ingest's was, and
  the reading is judged exactly as ingest judged it; where the verdict
  differs, :attr:`Check.fix` carries that row repaired as ingest would have,
  for the controller to re-encode into its history.
- **stuck sensors**: ingest's rule (:func:`pplc.cleaning.mask_stuck`): in a
  channel that changes on most seconds, ``stuck_run_s`` identical values are a
  stuck sensor.
- **dropouts**: a missing, non-numeric, non-finite or implausible value is
  replaced by the channel's last good value while that is at most
  ``max_interp_s`` old (ingest interpolates such gaps, which needs the future;
  holding is its causal part). The row goes into the controller's history,
  but the controller holds its setpoint (:attr:`Verdict.HOLD`). Beyond that
  age, or for a stuck sensor, the row is unusable and the controller slows
  down (:attr:`Verdict.SLOW`).

The per-channel statistics (range, one-step change, level count, change
share) are those of the training rows of ``clean/logs.parquet``, the rows the
SDAE and the dynamics model were trained on. Ingest measured its floors on
the whole raw file; the training rows are what a deployed controller may know.

Everything per row is a handful of NumPy operations on preallocated arrays
(no pandas): tens of microseconds for the 35 channels of the default SDAE.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass
from datetime import datetime
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from pplc.cleaning import FLAG_MAX_LEVELS, STUCK_MIN_CHANGE_SHARE
from pplc.ingest import Params as IngestParams
from pplc.io import UserInputError, read_json

#: The fields of ingest's report (``params``) that apply online.
_CLEANING_KEYS = ("max_interp_s", "hampel_half_window", "hampel_n_sigma", "hampel_min_share", "stuck_run_s")
_INGEST = IngestParams()


class Verdict(IntEnum):
    """What a controller may do with a row, from best to worst."""

    OK = 0  # every channel as measured (spikes repaired): act
    HOLD = 1  # a short dropout bridged by held values: keep the row in the history, hold the setpoint
    SLOW = 2  # a channel unusable beyond the hold: restart the history, slow down
    SKIP = 3  # the row's time is unusable: ignore the row, hold the setpoint


class Check(NamedTuple):
    """The guard's answer for one row."""

    verdict: Verdict
    values: np.ndarray  # the repaired channels (a view of the guard's buffer: copy to keep)
    reason: str  # "" for OK, else why
    gap_s: int  # seconds since the last accepted row (0 for the first row after a restart)
    restarted: bool  # the guard started afresh at this row (first row, or after a long gap)
    fix: np.ndarray | None  # the row hampel_half_window seconds back, repaired as ingest would have


@dataclass(frozen=True)
class CleaningParams:
    """Ingest's cleaning parameters that apply online (``clean/report.json`` → ``params``).

    The defaults are ingest's (:class:`pplc.ingest.Params`); a controller built
    from results always reads the values ingest used from its report.
    """

    max_interp_s: int = _INGEST.max_interp_s
    hampel_half_window: int = _INGEST.hampel_half_window
    hampel_n_sigma: float = _INGEST.hampel_n_sigma
    hampel_min_share: float = _INGEST.hampel_min_share
    stuck_run_s: int = _INGEST.stuck_run_s

    @classmethod
    def from_report(cls, path) -> CleaningParams:
        """Read them from ingest's report; a report without them is from an older ingest (a user error)."""
        report = read_json(path)
        recorded = report.get("params") if isinstance(report, dict) else None
        missing = [k for k in _CLEANING_KEYS if not isinstance(recorded, dict) or k not in recorded]
        if missing:
            raise UserInputError(
                f"ingest's report lacks the cleaning parameters {missing}; rerun ingest", file=path
            )
        return cls(**{k: type(getattr(cls, k))(recorded[k]) for k in _CLEANING_KEYS})

    def as_dict(self) -> dict:
        return asdict(self)


_DEFAULT_CLEANING = CleaningParams()


def to_seconds(value) -> float:
    """A timestamp as seconds since the epoch (NaN if it is none): numbers, ISO text, datetimes.

    Numbers (and numeric text) are seconds since the epoch, as ingest reads
    them; time-zone aware datetimes count in UTC, naive ones as they are.
    Never raises.
    """
    if type(value) is float:
        return value
    try:
        if isinstance(value, (bool, np.bool_)):
            return math.nan
        if isinstance(value, numbers.Real):
            return float(value)
        if isinstance(value, np.datetime64):
            return math.nan if np.isnat(value) else value.astype("datetime64[ns]").astype(np.int64) / 1e9
        if isinstance(value, (str, datetime)):
            if isinstance(value, str):
                try:
                    return float(value)
                except ValueError:
                    pass
            import pandas as pd

            ts = pd.Timestamp(value)
            return math.nan if ts is pd.NaT else ts.value / 1e9
    except (ValueError, TypeError, OverflowError, ArithmeticError):
        pass
    return math.nan


def as_float(value) -> float:
    """A reading as float; anything that is not a number (None, text, a list, a bool) is NaN. Never raises."""
    if type(value) is float:
        return value
    if isinstance(value, (bool, np.bool_)):
        return math.nan
    if isinstance(value, (numbers.Real, str)):
        try:
            return float(value)
        except (ValueError, TypeError, OverflowError):
            return math.nan
    return math.nan


@dataclass(frozen=True)
class ChannelStats:
    """Per-channel statistics of the training rows, in the guard's channel order (float64 arrays)."""

    lower: np.ndarray  # plausibility band
    upper: np.ndarray
    sigma_floor: np.ndarray  # Hampel: 1.4826 x the typical one-step change
    spike_floor: np.ndarray  # Hampel: min_share x the 1-99 % range
    hampel: np.ndarray  # bool: spike-filtered (more than FLAG_MAX_LEVELS levels)
    stuck: np.ndarray  # bool: checked for sticking (changes on most seconds)

    @classmethod
    def fit(cls, X: np.ndarray, pairs: np.ndarray, min_share: float, plausible_margin: float) -> ChannelStats:
        """From training rows ``X`` (rows × channels); ``pairs``: rows ``t`` with ``t → t+1`` one second."""
        X = np.asarray(X, dtype=np.float64)
        lower, upper, sigma, spike, hampel, stuck = (np.zeros(X.shape[1]) for _ in range(6))
        for j in range(X.shape[1]):
            x = X[:, j]
            valid = x[np.isfinite(x)]
            if len(valid) == 0:
                raise ValueError(f"channel {j} has no finite training value")
            lo, hi = float(valid.min()), float(valid.max())
            span = hi - lo if hi > lo else max(abs(lo), 1.0)
            lower[j], upper[j] = lo - plausible_margin * span, hi + plausible_margin * span
            a, b = x[pairs], x[pairs + 1]
            ok = np.isfinite(a) & np.isfinite(b)
            step = float(np.median(np.abs(b[ok] - a[ok]))) if ok.any() else 0.0
            p1, p99 = np.percentile(valid, [1, 99])
            sigma[j] = 1.4826 * step
            spike[j] = max(min_share * (p99 - p1), np.finfo(float).tiny)
            levels = len(np.unique(valid))
            hampel[j] = levels > FLAG_MAX_LEVELS
            change_share = float(np.mean(a[ok] != b[ok])) if ok.sum() >= 2 else 0.0
            stuck[j] = hampel[j] and change_share >= STUCK_MIN_CHANGE_SHARE
        return cls(lower, upper, sigma, spike, hampel.astype(bool), stuck.astype(bool))

    def to_dict(self) -> dict:
        return {k: getattr(self, k).tolist() for k in self.__dataclass_fields__}

    @classmethod
    def from_dict(cls, d: dict) -> ChannelStats:
        return cls(
            **{
                k: np.asarray(d[k], dtype=bool if k in ("hampel", "stuck") else np.float64)
                for k in cls.__dataclass_fields__
            }
        )


class RowGuard:
    """Online cleaning and checking of raw rows for a fixed list of channels (see the module docstring).

    ``check(values, t, missing)`` takes the raw readings in :attr:`channels`
    order (float64, NaN where unreadable), the timestamp in seconds and an
    optional mask of channels absent from the row, and returns a
    :class:`Check`. Build one with :meth:`fit` (training rows) or
    :meth:`from_results`; it holds the state of one stream (:meth:`reset`).
    """

    def __init__(self, channels, stats: ChannelStats, cleaning: CleaningParams = _DEFAULT_CLEANING):
        self.channels = [str(c) for c in channels]
        self.stats, self.cleaning = stats, cleaning
        n = len(self.channels)
        if any(len(getattr(stats, k)) != n for k in stats.__dataclass_fields__):
            raise ValueError("the channel statistics need one entry per channel")
        self._hidx = np.flatnonzero(stats.hampel)
        self._sigma = stats.sigma_floor[self._hidx]
        self._spike = stats.spike_floor[self._hidx]
        self._width = 2 * int(cleaning.hampel_half_window) + 1
        self._stuck_at = int(cleaning.stuck_run_s) - 1  # n equal pairs = n + 1 equal samples
        self.reset()

    # ---- construction ---------------------------------------------------------------
    @classmethod
    def fit(
        cls, frame, channels, cleaning: CleaningParams = _DEFAULT_CLEANING, *, plausible_margin: float = 0.25
    ):
        """Statistics from the training rows of ``frame`` (clean logs: ``split == "train"`` if present).

        One-step changes are taken inside ingest's runs (``run`` column) where
        the frame has them, else between consecutive rows.
        """
        if "split" in frame.columns:
            frame = frame[frame["split"] == "train"]
        missing = [c for c in channels if c not in frame.columns]
        if missing:
            raise ValueError(f"the training rows lack the channels {missing}")
        frame = frame.reset_index(drop=True)
        if "run" in frame.columns:
            run = frame["run"].to_numpy()
            pairs = np.flatnonzero(run[1:] == run[:-1])
        else:
            pairs = np.arange(len(frame) - 1)
        X = frame[list(channels)].to_numpy(dtype=np.float64)
        return cls(
            channels, ChannelStats.fit(X, pairs, cleaning.hampel_min_share, plausible_margin), cleaning
        )

    @classmethod
    def from_results(cls, results, channels, *, plausible_margin: float = 0.25) -> RowGuard:
        """Ingest's parameters (``clean/report.json``), the training rows' statistics (``logs.parquet``)."""
        import pandas as pd

        from pplc.controller.files import results_file

        cleaning = CleaningParams.from_report(results_file(results, "report"))
        logs = results_file(results, "logs")
        frame = pd.read_parquet(logs, columns=["split", "run", *dict.fromkeys(channels)])
        return cls.fit(frame, channels, cleaning, plausible_margin=plausible_margin)

    def to_dict(self) -> dict:
        return {
            "channels": list(self.channels),
            "cleaning": self.cleaning.as_dict(),
            "stats": self.stats.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: dict) -> RowGuard:
        return cls(d["channels"], ChannelStats.from_dict(d["stats"]), CleaningParams(**d["cleaning"]))

    # ---- state ------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the stream: the next row starts afresh."""
        n = len(self.channels)
        self._last_s = math.nan
        self._restart_state()
        self._x = np.zeros(n)
        self._missing_none = np.zeros(n, dtype=bool)

    def _restart_state(self) -> None:
        n, w = len(self.channels), self._width
        h = int(self.cleaning.hampel_half_window)
        self._buf = np.full((len(self._hidx), w), np.nan)  # raw readings of the Hampel window, a ring
        self._n = 0  # seconds since the restart: the newest is column (n - 1) % width of the window
        self._rows = np.full((h + 1, n), np.nan)  # the repaired rows of the last h + 1 seconds, a ring
        self._doubt = np.zeros((h + 1, len(self._hidx)), dtype=bool)  # and which of them were in doubt
        self._good = np.zeros(n)  # last good value per channel
        self._good_s = np.full(n, -np.inf)  # and its second
        self._prev = np.full(n, np.nan)  # last value, for the stuck check
        self._same = np.zeros(n, dtype=np.int64)  # equal consecutive pairs so far

    def _advance(self, raw_hampel: np.ndarray, row: np.ndarray | None, doubt: np.ndarray | None) -> None:
        """One second into the rings (a bridged second: NaN readings, the held row, no doubt)."""
        self._buf[:, self._n % self._width] = raw_hampel
        r = len(self._rows)
        self._rows[self._n % r] = self._rows[(self._n - 1) % r] if row is None else row
        self._doubt[self._n % r] = False if doubt is None else doubt
        self._n += 1

    # ---- the check --------------------------------------------------------------------
    def check(self, values: np.ndarray, t: float, missing: np.ndarray | None = None) -> Check:
        """Clean and judge one row (see the class docstring); never raises on bad values."""
        x = self._x
        if not (isinstance(t, float) and math.isfinite(t)):
            return Check(Verdict.SKIP, x, "hold: bad timestamp", 0, False, None)
        s = math.floor(t + 0.5)  # ingest's 1 s grid
        restarted, gap = False, 0
        if self._last_s != self._last_s:  # NaN: the first row
            restarted = True
        else:
            gap = int(s - self._last_s)
            if gap <= 0:
                return Check(Verdict.SKIP, x, "hold: non-increasing timestamp", 0, False, None)
            if gap > self.cleaning.max_interp_s:
                self._restart_state()
                restarted, gap = True, 0
            elif gap > 1:  # the missing seconds are NaN rows of ingest's grid
                for _ in range(min(gap - 1, self._width)):
                    self._advance(np.nan, None, None)
                self._same[:] = 0
        self._last_s = s
        if missing is None:
            missing = self._missing_none
        st = self.stats
        np.copyto(x, values)
        finite = np.isfinite(x)
        implausible = finite & ((x < st.lower) | (x > st.upper))
        usable = finite & ~implausible
        x[~usable] = np.nan
        doubt, fix = self._hampel(x)
        same = usable & (x == self._prev)
        self._same = np.where(same, self._same + 1, 0)
        self._prev = np.where(usable, x, np.nan)
        stuck = st.stuck & (self._same >= self._stuck_at)
        good = usable & ~stuck
        self._good[good] = x[good]
        self._good_s[good] = s
        verdict, reason = Verdict.OK, ""
        if not good.all():
            bad = ~good
            held = bad & ~stuck & (s - self._good_s <= self.cleaning.max_interp_s)
            x[held] = self._good[held]
            lost = bad & ~held
            kinds = np.where(missing, 0, np.where(~finite, 1, np.where(implausible, 2, 3)))
            if lost.any():
                verdict, reason = Verdict.SLOW, "slow: " + self._describe(lost, kinds)
            else:
                verdict, reason = Verdict.HOLD, "hold: " + self._describe(held, kinds)
        if verdict is Verdict.OK and doubt is not None:
            verdict, reason = (
                Verdict.HOLD,
                f"hold: spike {self.channels[self._hidx[np.flatnonzero(doubt)[0]]]}",
            )
        self._rows[(self._n - 1) % len(self._rows)] = x
        return Check(verdict, x, reason, gap, restarted, fix)

    def _hampel(self, x: np.ndarray):
        """Ingest's Hampel rule, in place on ``x`` (NaN where unusable): ``(doubt, fix)``.

        The window of the last ``2h + 1`` seconds is trailing for the newest
        reading and centred for the one ``h`` seconds back, the window ingest
        used for it. The newest reading far from the window's median is in
        doubt (a spike, or the first seconds of a real step): it is replaced
        by the median and the controller holds. The reading ``h`` seconds back
        is judged as ingest judged it; where that differs from how it went into
        the controller's history, ``fix`` is that row repaired as ingest would
        have (else None), for the controller to re-encode.
        """
        h = self._hidx
        if not len(h):
            self._advance(np.empty(0), x, None)
            return None, None
        raw = x[h].copy()
        self._advance(raw, None, None)
        n = self._width - np.isnan(self._buf).sum(axis=1)
        enough = n > self.cleaning.hampel_half_window
        if not enough.any():
            return None, None
        rows = np.arange(len(h))
        lo, hi = np.maximum(n - 1, 0) // 2, n // 2
        srt = np.sort(self._buf, axis=1)  # NaN sort last
        med = 0.5 * (srt[rows, lo] + srt[rows, hi])
        dev = np.sort(np.abs(self._buf - med[:, None]), axis=1)
        mad = 0.5 * (dev[rows, lo] + dev[rows, hi])
        limit = np.maximum(self.cleaning.hampel_n_sigma * np.maximum(1.4826 * mad, self._sigma), self._spike)
        newest = enough & (np.abs(raw - med) > limit)  # NaN compares False: unusable is never a spike
        x[h[newest]] = med[newest]
        r, newest_n = len(self._rows), self._n - 1
        self._doubt[newest_n % r] = newest
        lag = int(self.cleaning.hampel_half_window)
        if newest_n < lag:
            return (newest if newest.any() else None), None
        fix, old_n = None, newest_n - lag
        then = self._doubt[old_n % r]
        centred = self._buf[:, old_n % self._width]
        spike = enough & (np.abs(centred - med) > limit)
        if then.any() or spike.any():
            row = self._rows[old_n % r].copy()
            row[h[spike]] = med[spike]
            back = then & ~spike
            row[h[back]] = centred[back]
            fix = row
        return (newest if newest.any() else None), fix

    _KINDS = ("missing", "invalid", "out of range", "stuck")

    def _describe(self, mask: np.ndarray, kinds: np.ndarray) -> str:
        idx = np.flatnonzero(mask)
        first = int(idx[0])
        more = f" (+{len(idx) - 1} more)" if len(idx) > 1 else ""
        return f"{self._KINDS[int(kinds[first])]} {self.channels[first]}{more}"
