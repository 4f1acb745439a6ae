"""A model of the line, fitted on the logs: where each safety channel goes if a setpoint is held.

The discharge line holds minutes of mixture, and its mean density sets the
resistance the pumps work against (``docs/plant.md``). A swing speed chosen
now fills the line over the next minutes, so the flow velocity answers it
long after the concentration at the suction did. :class:`LineForecast`
predicts, for a candidate setpoint held from now on, each safety channel
``lead`` seconds ahead, from quantities a vessel's own logs hold. Nothing in
it uses the plant.

The model, per safety channel ``y`` (eq. numbers are this module's):

- (F1) ``y = c0 + c1 Cv + c2 Cv_W + c3 s``: ``Cv`` the target concentration,
  ``Cv_W`` its mean over the trailing ``memory_s`` seconds (what is in the
  line), ``s`` the setpoint. Least squares on the training rows.
- ``memory_s`` is read from the logs: the trailing window over which the mean
  concentration best explains the flow velocity (the largest R² of F1 for the
  velocity among ``memory_candidates_s``), the line's transit time as the logs
  show it.
- (F2) the fresh concentration under a held setpoint ``s``: ``κ s``, reached
  with a first-order lag of ``mix_s``; ``κ`` (the concentration per m/min,
  the soil's yield) is the ratio of the trailing ``yield_window_s`` means of
  ``Cv`` and ``s``, the training rows' median when the dredger has not been
  swinging.
- (F3) the line's contents ``lead`` seconds on: ``Cv_W`` with its oldest
  ``lead`` seconds replaced by the fresh concentration of F2.
- (F4) a bias: the mean residual of F1 over the trailing ``bias_window_s``
  seconds carries forward (what F1 misses now, it will likely miss in a
  minute).
- **Margins.** The same predictions, made on the training rows with the
  setpoints the operator held, against what followed: per channel and lead,
  the ``coverage`` quantile of the error on the unsafe side. A prediction
  plus its margin is beyond a threshold at most ``1 - coverage`` of the time
  on the training rows (a split-conformal bound; the held-out rows measure
  it, :meth:`LineForecast.score`).

Everything is a few array operations per candidate; :class:`LineState` keeps
the trailing rows a deployed controller needs.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from pplc.runs import leading_mean, trailing_mean

FORMAT = "pplc.line_forecast"
#: Below this trailing mean setpoint (m/min) the yield κ is not estimated from the stream.
MIN_SWING_M_MIN = 1.0


def _design(cv, cv_w, s) -> np.ndarray:
    return np.stack([np.ones_like(cv), cv, cv_w, s], axis=-1)


class CalibrationTooShort(ValueError):
    """No calibration row has the line's window behind it and the longest lead ahead in one run."""


@dataclass(frozen=True)
class LineForecast:
    """Safety channels ``lead`` seconds ahead under a held setpoint (see the module docstring)."""

    channels: tuple[str, ...]  # the safety channels, in the reward's order
    concerns: tuple[str, ...]
    sides: tuple[str, ...]  # "high" / "low": the side of each channel's threshold
    target: str  # the concentration channel (Cv)
    action: str  # the setpoint channel
    memory_s: int  # F1's window: the line's transit time as the logs show it
    coef: np.ndarray  # (channels, 4): F1's c0..c3
    yield_default: float  # F2's κ when the stream cannot tell it
    yield_range: tuple[float, float]  # κ is clipped to the training rows' 5-95 % range
    leads_s: tuple[int, ...]
    margin: np.ndarray  # (channels, leads): the unsafe-side error quantile
    yield_window_s: int = 120
    mix_s: float = 15.0
    bias_window_s: int = 30
    coverage: float = 0.95
    meta: dict = field(default_factory=dict, compare=False)

    # ---- fitting ---------------------------------------------------------------------
    @classmethod
    def fit(
        cls,
        frame,
        channels,
        concerns,
        sides,
        target: str,
        action: str,
        *,
        memory_candidates_s=(60, 120, 240, 360, 480, 600, 900),
        leads_s=(30, 60, 120, 180, 300),
        yield_window_s: int = 120,
        mix_s: float = 15.0,
        bias_window_s: int = 30,
        coverage: float = 0.95,
        velocity: str = "velocity",
    ) -> LineForecast:
        """Fit F1-F3 on ``frame``'s rows (``run``: contiguous 1 Hz stretches); margins 0 until calibrated."""
        run = frame["run"].to_numpy()
        cv = frame[target].to_numpy(dtype=float)
        s = frame[action].to_numpy(dtype=float)
        Y = frame[list(channels)].to_numpy(dtype=float)
        iv = list(concerns).index(velocity)
        scores = {}
        for w in memory_candidates_s:
            cv_w = trailing_mean(cv, run, int(w))
            scores[int(w)] = _r2(_design(cv, cv_w, s), Y[:, iv])
        memory = max(scores, key=lambda w: scores[w])
        cv_w = trailing_mean(cv, run, memory)
        X = _design(cv, cv_w, s)
        ok = np.isfinite(X).all(axis=1) & np.isfinite(Y).all(axis=1)
        if ok.sum() < 10 * X.shape[1]:
            raise ValueError(f"too few rows with a full {memory}-s window to fit the line model")
        coef = np.linalg.lstsq(X[ok], Y[ok], rcond=None)[0].T  # (channels, 4)
        s_mean = trailing_mean(s, run, yield_window_s)
        swinging = s_mean >= MIN_SWING_M_MIN
        k = trailing_mean(cv, run, yield_window_s)[swinging] / s_mean[swinging]
        k = k[np.isfinite(k)]
        if len(k) == 0:
            raise ValueError("the logs never show the dredger swinging: no yield to fit the line model")
        lo, hi = np.quantile(k, [0.05, 0.95])
        model = cls(
            channels=tuple(channels),
            concerns=tuple(concerns),
            sides=tuple(sides),
            target=target,
            action=action,
            memory_s=int(memory),
            coef=coef,
            yield_default=float(np.median(k)),
            yield_range=(float(lo), float(hi)),
            leads_s=tuple(int(x) for x in leads_s),
            margin=np.zeros((len(channels), len(leads_s))),
            yield_window_s=int(yield_window_s),
            mix_s=float(mix_s),
            bias_window_s=int(bias_window_s),
            coverage=float(coverage),
            meta={"memory_r2": scores, "rows": int(ok.sum())},
        )
        return model

    def calibrate(self, frame, every: int = 1, min_r2: float = 0.5) -> LineForecast:
        """The margins and the checked (channel, lead) pairs, from rows the model was not fitted on.

        A split-conformal margin: the ``coverage`` quantile of the unsafe-side
        error on ``frame``. A pair is *checked* (``meta["checked"]``) where the
        forecast explains at least ``min_r2`` of the channel's variance there:
        beyond that lead the line model knows no more than the margin says.
        """
        bt = self.backtest(frame, every=every)
        if len(bt["rows"]) == 0:
            # A row needs the line's window behind it and the longest lead ahead, in one run.
            lead = max(self.leads_s)
            longest = (
                int(np.unique(frame["run"].to_numpy(), return_counts=True)[1].max()) if len(frame) else 0
            )
            raise CalibrationTooShort(
                "no calibration rows with a full window and every lead inside one run: the longest run "
                f"of the {len(frame)} calibration rows is {longest} s, the line's memory ({self.memory_s} s) "
                f"and the longest lead ({lead} s) need {self.memory_s + lead + 1} s"
            )
        margin = np.array([[_quantile(e, self.coverage) for e in per] for per in bt["unsafe_error"]])
        r2 = np.array(
            [[_r2_values(bt["actual"][:, k, j], bt["predicted"][:, k, j]) for j in range(len(self.leads_s))]
             for k in range(len(self.channels))]
        )  # fmt: skip
        checked = (np.nan_to_num(r2, nan=-np.inf) >= min_r2).tolist()
        meta = {**self.meta, "calibration_rows": int(len(bt["rows"])), "calibration_r2": r2.tolist(),
                "checked": checked, "min_r2": float(min_r2)}  # fmt: skip
        return LineForecast(**{**self._fields(), "margin": np.maximum(margin, 0.0), "meta": meta})

    @property
    def checked(self) -> np.ndarray:
        """``(channels, leads)`` bool: the pairs a guard checks (all, before :meth:`calibrate`)."""
        c = self.meta.get("checked")
        return np.ones(self.margin.shape, dtype=bool) if c is None else np.asarray(c, dtype=bool)

    @property
    def history_s(self) -> int:
        """Seconds of trailing rows a prediction reads (:class:`LineState`'s size)."""
        return self.memory_s + max(self.yield_window_s, self.bias_window_s) + 1

    def _fields(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    # ---- prediction ------------------------------------------------------------------
    def predict(self, now: dict, setpoints) -> np.ndarray:
        """``(channels, leads, candidates)``: each channel ``lead`` s ahead for each held setpoint.

        ``now`` holds, at the current second: ``cv`` (Cv), ``oldest`` (the
        mean Cv of the oldest ``lead`` seconds of the line's window, per
        lead), ``cv_w`` (the window's mean), ``kappa`` (F2's yield) and
        ``bias`` (F4, per channel). Arrays broadcast: a leading axis of rows
        (the backtest) goes before the channel axis.
        """
        s = np.asarray(setpoints, dtype=float)
        leads = np.asarray(self.leads_s, dtype=float)
        cv, cv_w = (
            np.asarray(now["cv"], float)[..., None, None],
            np.asarray(now["cv_w"], float)[..., None, None],
        )
        kappa = np.asarray(now["kappa"], float)[..., None, None]
        oldest = np.asarray(now["oldest"], float)[..., :, None]  # (..., leads, 1)
        tau = leads[:, None]
        fresh_target = kappa * s  # F2: (..., 1|leads, candidates)
        decay = np.exp(-tau / self.mix_s)
        fresh_now = fresh_target + (cv - fresh_target) * decay
        # mean of the fresh concentration over the lead (F2 integrated)
        fresh_mean = fresh_target + (cv - fresh_target) * self.mix_s * (1.0 - decay) / tau
        share = np.minimum(tau / self.memory_s, 1.0)
        filled = np.where(tau >= self.memory_s, fresh_mean, cv_w + share * (fresh_mean - oldest))  # F3
        X = _design(*np.broadcast_arrays(fresh_now, filled, np.broadcast_to(s, fresh_now.shape)))
        y = np.einsum("...lcj,kj->...klc", X, self.coef)  # F1: (..., channels, leads, candidates)
        return y + np.asarray(now["bias"], float)[..., :, None, None]  # F4

    def unsafe_error(self, actual, predicted) -> np.ndarray:
        """Error on each channel's unsafe side: positive where the prediction was too optimistic."""
        high = np.array([s == "high" for s in self.sides])[:, None]
        return np.where(high, actual - predicted, predicted - actual)

    def backtest(self, frame, every: int = 1, rows=None) -> dict:
        """F1-F4 on logged rows with the setpoints that followed, against the channels that followed.

        Returns ``unsafe_error`` (channels × leads lists of arrays), ``predicted`` and
        ``actual`` (rows × channels × leads), and the rows used.
        """
        run = frame["run"].to_numpy()
        cv = frame[self.target].to_numpy(dtype=float)
        s = frame[self.action].to_numpy(dtype=float)
        Y = frame[list(self.channels)].to_numpy(dtype=float)
        W = self.memory_s
        cv_w = trailing_mean(cv, run, W)
        static = _design(cv, cv_w, s) @ self.coef.T  # F1 with the measured inputs
        bias = np.column_stack(
            [
                trailing_mean(Y[:, k] - static[:, k], run, self.bias_window_s)
                for k in range(len(self.channels))
            ]
        )
        ym, sm = trailing_mean(cv, run, self.yield_window_s), trailing_mean(s, run, self.yield_window_s)
        kappa = self._kappa(ym, sm)
        n, lmax = len(frame), max(self.leads_s)
        t = np.arange(W, n - lmax) if rows is None else np.asarray(rows)
        t = t[::every]
        leads = np.array(self.leads_s)
        same = (run[t] == run[np.minimum(t + lmax, n - 1)]) & (run[t] == run[t - W])
        t = t[same & np.isfinite(bias[t]).all(axis=1) & np.isfinite(cv_w[t])]
        c = np.concatenate([[0.0], np.cumsum(cv)])
        start = t - W + 1  # the window's first row
        oldest = (c[start[:, None] + leads] - c[start[:, None]]) / leads  # (rows, leads)
        held = np.stack([leading_mean(s, run, int(L))[t] for L in leads], axis=1)  # the operator's
        now = {"cv": cv[t], "cv_w": cv_w[t], "kappa": kappa[t], "oldest": oldest, "bias": bias[t]}
        # one candidate per (row, lead): predict with every lead's held setpoint, keep the diagonal
        pred_all = self.predict(now, held[:, None, :])  # (rows, channels, leads, leads)
        li = np.arange(len(leads))
        predicted = pred_all[:, :, li, li]
        actual = np.stack([Y[t + L] for L in leads], axis=2)  # (rows, channels, leads)
        ok = np.isfinite(actual).all(axis=(1, 2)) & np.isfinite(predicted).all(axis=(1, 2))
        err = self.unsafe_error(actual[ok], predicted[ok])
        return {
            "unsafe_error": [[err[:, k, j] for j in range(len(leads))] for k in range(len(self.channels))],
            "predicted": predicted[ok],
            "actual": actual[ok],
            "rows": t[ok],
        }

    def _kappa(self, cv_mean, s_mean):
        cv_mean, s_mean = np.asarray(cv_mean, float), np.asarray(s_mean, float)
        with np.errstate(divide="ignore", invalid="ignore"):
            k = np.where(s_mean >= MIN_SWING_M_MIN, cv_mean / s_mean, self.yield_default)
        k = np.where(np.isfinite(k), k, self.yield_default)
        return np.clip(k, *self.yield_range)

    def score(self, frame, every: int = 5) -> dict:
        """Held-out figures: R² and the share of predictions plus margin that held, per channel and lead."""
        bt = self.backtest(frame, every=every)
        out = {"rows": int(len(bt["rows"]))}
        for k, concern in enumerate(self.concerns):
            for j, lead in enumerate(self.leads_s):
                a, p = bt["actual"][:, k, j], bt["predicted"][:, k, j]
                e = bt["unsafe_error"][k][j]
                out[f"r2_{concern}_{lead}s"] = _r2_values(a, p)
                out[f"covered_{concern}_{lead}s"] = (
                    float(np.mean(e <= self.margin[k, j])) if len(e) else math.nan
                )
        return out

    # ---- files -----------------------------------------------------------------------
    def to_dict(self) -> dict:
        d = asdict(self)
        d["coef"], d["margin"] = self.coef.tolist(), self.margin.tolist()
        d["meta"] = {**self.meta, "memory_r2": {str(k): v for k, v in self.meta.get("memory_r2", {}).items()}}
        return {"format": FORMAT, **d}

    @classmethod
    def from_dict(cls, d: dict) -> LineForecast:
        if d.get("format") != FORMAT:
            raise ValueError(f"not a line forecast (format {d.get('format')!r})")
        kw = {k: d[k] for k in cls.__dataclass_fields__ if k in d}
        for k in ("channels", "concerns", "sides", "leads_s", "yield_range"):
            kw[k] = tuple(kw[k])
        kw["coef"], kw["margin"] = np.asarray(d["coef"], float), np.asarray(d["margin"], float)
        return cls(**kw)


def _r2(X: np.ndarray, y: np.ndarray) -> float:
    ok = np.isfinite(X).all(axis=1) & np.isfinite(y)
    if ok.sum() <= X.shape[1]:
        return -math.inf
    w = np.linalg.lstsq(X[ok], y[ok], rcond=None)[0]
    return _r2_values(y[ok], X[ok] @ w)


def _r2_values(actual, predicted) -> float:
    a, p = np.asarray(actual, float), np.asarray(predicted, float)
    var = float(np.var(a))
    return float(1.0 - np.mean((a - p) ** 2) / var) if var > 0 and len(a) else math.nan


def _quantile(x, q: float) -> float:
    x = np.asarray(x, float)
    return float(np.quantile(x, q)) if len(x) else 0.0


class LineState:
    """The trailing rows a deployed forecast needs, one per second, and ``now()`` to predict from.

    Readings that are not finite repeat the channel's last finite one (none
    yet: the row is not counted). ``ready`` once ``min_rows`` rows are in;
    until ``memory_s`` rows are, the line's window is the rows there are.
    """

    def __init__(self, model: LineForecast, min_rows: int = 60):
        self.model = model
        self.size = model.history_s
        self.min_rows = int(min_rows)
        k = len(model.channels)
        self._cv = np.zeros(self.size)
        self._s = np.zeros(self.size)
        self._y = np.zeros((self.size, k))
        self._last = np.full(k + 2, np.nan)
        self.n = 0

    def reset(self) -> None:
        self._last[:] = np.nan
        self.n = 0

    @property
    def ready(self) -> bool:
        return self.n >= self.min_rows

    def push(self, cv: float, setpoint: float, y) -> None:
        """Take in one second: the concentration, the setpoint in force, the safety channels."""
        row = np.concatenate([[cv, setpoint], np.asarray(y, dtype=float)])
        bad = ~np.isfinite(row)
        row[bad] = self._last[bad]
        if not np.isfinite(row).all():
            return
        self._last[:] = row
        i = self.n % self.size
        self._cv[i], self._s[i], self._y[i] = row[0], row[1], row[2:]
        self.n += 1

    def _recent(self, a: np.ndarray, m: int) -> np.ndarray:
        """The last ``m`` pushed values of ``a``, oldest first."""
        m = min(m, self.n, self.size)
        idx = (self.n - m + np.arange(m)) % self.size
        return a[idx]

    def now(self) -> dict:
        """F2-F4's inputs at the latest second (see :meth:`LineForecast.predict`)."""
        f = self.model
        W = min(f.memory_s, self.n)
        window = self._recent(self._cv, W)
        c = np.concatenate([[0.0], np.cumsum(window)])
        leads = np.minimum(np.array(f.leads_s), W)
        oldest = c[leads] / np.maximum(leads, 1)
        cv_w = c[-1] / W
        kappa = f._kappa(
            self._recent(self._cv, f.yield_window_s).mean(), self._recent(self._s, f.yield_window_s).mean()
        )
        # F4: the mean residual of F1 over the trailing seconds, each with its own trailing window
        b = min(f.bias_window_s, self.n)
        cv_all = self._recent(self._cv, W + b)
        call = np.concatenate([[0.0], np.cumsum(cv_all)])
        ends = np.arange(len(cv_all) - b, len(cv_all)) + 1
        width = np.minimum(ends, W)
        cvw_b = (call[ends] - call[ends - width]) / width
        static = _design(self._recent(self._cv, b), cvw_b, self._recent(self._s, b)) @ f.coef.T
        bias = (self._recent(self._y, b) - static).mean(axis=0)
        return {"cv": window[-1], "cv_w": cv_w, "kappa": kappa, "oldest": oldest, "bias": bias}
