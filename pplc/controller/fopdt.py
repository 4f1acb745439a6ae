"""A first-order-plus-dead-time (FOPDT) model of setpoint → concentration, identified from logs.

The classic model a process engineer tunes a PI loop with::

    tau dy/dt = -y + K u(t - theta) + c

(``u`` the swing-speed setpoint in m/min, ``y`` the concentration, ``K`` its
gain per m/min, ``tau`` the time constant, ``theta`` the dead time: the
transport delay from the cutter to the densitometer, ``c`` the level at
``u = 0``). Sampled with a zero-order hold at ``dt`` and an integer dead time
``d = theta / dt``, it is exactly ``y[t+1] = a y[t] + (1 - a)(K u[t-d] + c)``,
``a = exp(-dt / tau)``.

:func:`identify_fopdt` fits it to logged (closed-loop, operator-driven) data
in two steps:

1. **dead time**: for every candidate delay ``d = 0 .. max_delay_s``, the
   one-step least-squares (ARX) fit of ``y[t+1] = a y[t] + b u[t-d] + c0`` over
   the one-second transitions inside ingest's runs; the delay with the least
   residual wins. ARX is fast and finds the delay well, but measurement noise
   on the regressor ``y[t]`` biases ``a`` (hence ``tau``) low;
2. **gain and time constant**: for the delays around the ARX one, the
   multi-step output error: the model simulated over windows of
   ``horizon_s`` seconds from the measured start of each window, driven only
   by the logged setpoints, fitted by nonlinear least squares in ``K``,
   ``log tau`` and ``c`` (scipy's ``least_squares``). Only the first value of
   each window is a measured regressor, so the noise bias is small. The delay
   with the least output error is the answer.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class FOPDT:
    """``tau dy/dt = -y + K u(t - theta) + offset`` (units: ``y`` per m/min, seconds)."""

    gain: float
    tau_s: float
    theta_s: float
    offset: float = 0.0

    def simulate(self, u, y0: float, dt: float = 1.0) -> np.ndarray:
        """``y`` at every sample of ``u`` from ``y0`` (the input before the start held at ``u[0]``)."""
        u = np.asarray(u, dtype=np.float64)
        d = int(round(self.theta_s / dt))
        a = math.exp(-dt / self.tau_s)
        shifted = np.concatenate([np.full(d, u[0]), u])[: len(u)]
        y = np.empty(len(u))
        y[0] = y0
        for k in range(len(u) - 1):
            y[k + 1] = a * y[k] + (1 - a) * (self.gain * shifted[k] + self.offset)
        return y

    def as_dict(self) -> dict:
        return asdict(self)


def _pairs(run: np.ndarray, d: int) -> np.ndarray:
    """Rows ``t`` with ``t - d`` and ``t + 1`` in the same run."""
    t = np.arange(d, len(run) - 1)
    return t[(run[t + 1] == run[t - d])]


def arx_delay_scan(u, y, run, max_delay: int) -> tuple[int, dict[int, float], dict]:
    """Step 1: the delay with the least one-step residual; per-delay mean squared residuals; its fit."""
    rss, fits = {}, {}
    for d in range(max_delay + 1):
        t = _pairs(run, d)
        if len(t) < 10:
            continue
        A = np.column_stack([y[t], u[t - d], np.ones(len(t))])
        coef, *_ = np.linalg.lstsq(A, y[t + 1], rcond=None)
        rss[d] = float(np.mean((y[t + 1] - A @ coef) ** 2))
        fits[d] = coef
    if not rss:
        raise ValueError("too few one-second transitions inside runs to identify a model")
    best = min(rss, key=rss.get)
    a, b, c0 = fits[best]
    return best, rss, {"a": float(a), "b": float(b), "c": float(c0)}


def _windows(run: np.ndarray, d: int, horizon: int) -> np.ndarray:
    """Starts ``s`` of half-overlapping windows ``s .. s + horizon`` in one run, ``d`` input rows before."""
    starts = []
    edges = np.flatnonzero(np.diff(run) != 0) + 1
    for lo, hi in zip(np.r_[0, edges], np.r_[edges, len(run)]):
        first, last = lo + d, hi - 1 - horizon
        if last >= first:
            starts.extend(range(first, last + 1, max(1, horizon // 2)))
    return np.asarray(starts, dtype=np.int64)


def _output_error(u, y, run, d: int, horizon: int, start: FOPDT):
    """Step 2 for one delay: (model, mean squared multi-step error) or None."""
    from scipy.optimize import least_squares

    s = _windows(run, d, horizon)
    if len(s) < 3:
        return None
    k = np.arange(horizon)
    U = u[s[:, None] + k[None, :] - d]  # the input that reaches y at each step
    Y = y[s[:, None] + np.arange(horizon + 1)[None, :]]

    def residuals(p):
        gain, log_tau, offset = p
        a = math.exp(-1.0 / math.exp(log_tau))
        ys, out = Y[:, 0], np.empty_like(Y[:, 1:])
        for j in range(horizon):
            ys = a * ys + (1 - a) * (gain * U[:, j] + offset)
            out[:, j] = ys
        return (out - Y[:, 1:]).ravel()

    p0 = [start.gain, math.log(max(start.tau_s, 1.0)), start.offset]
    fit = least_squares(residuals, p0, method="trf", x_scale="jac")
    gain, log_tau, offset = fit.x
    return FOPDT(float(gain), float(math.exp(log_tau)), float(d), float(offset)), float(np.mean(fit.fun**2))


def identify_fopdt(u, y, run=None, *, max_delay_s: int = 60, horizon_s: int | None = None, refine: int = 3):
    """Identify a :class:`FOPDT` from 1 Hz samples ``u`` (setpoint), ``y`` (concentration), ``run`` (run ids).

    Returns ``(model, info)``; ``info`` records the method and the numbers
    (the ARX delay scan, the output error per refined delay, the R² of the
    multi-step simulation). ``horizon_s`` defaults to three times the ARX
    estimate of ``tau + theta`` (30 to 300 s); ``refine`` is how many delays
    either side of the ARX one the output-error step tries.
    """
    u, y = np.asarray(u, dtype=np.float64), np.asarray(y, dtype=np.float64)
    run = np.zeros(len(u), dtype=np.int64) if run is None else np.asarray(run)
    ok = np.isfinite(u) & np.isfinite(y)
    if not ok.all():  # a dropped sample cuts the run
        run = np.cumsum(np.r_[0, (np.diff(run) != 0) | ~ok[1:] | ~ok[:-1]])
        u, y = np.where(ok, u, 0.0), np.where(ok, y, 0.0)
    d0, rss, arx = arx_delay_scan(u, y, run, int(max_delay_s))
    a = min(max(arx["a"], 1e-6), 1 - 1e-9)
    tau0 = -1.0 / math.log(a)
    start = FOPDT(arx["b"] / (1 - a), tau0, float(d0), arx["c"] / (1 - a))
    horizon = int(horizon_s or min(max(3 * (tau0 + d0), 30), 300))
    tried = {}
    for d in range(max(0, d0 - refine), min(int(max_delay_s), d0 + refine) + 1):
        result = _output_error(u, y, run, d, horizon, start)
        if result is not None:
            tried[d] = result
    if not tried:
        raise ValueError(f"no window of {horizon} s inside one run to fit the model on")
    best = min(tried, key=lambda d: tried[d][1])
    model, mse = tried[best]
    var = float(np.var(y[ok]))
    if not (math.isfinite(model.gain) and model.gain != 0 and math.isfinite(model.tau_s) and model.tau_s > 0):
        raise ValueError(f"the identified model is degenerate: {model}")
    info = {
        "method": "ARX delay scan (one-step least squares), then multi-step output-error least squares",
        "arx_delay_s": int(d0),
        "arx": {"gain": start.gain, "tau_s": start.tau_s, "offset": start.offset},
        "arx_mse_by_delay": {str(k): v for k, v in rss.items()},
        "horizon_s": horizon,
        "output_error_mse_by_delay": {str(d): r[1] for d, r in tried.items()},
        "output_error_r2": 1.0 - mse / var if var > 0 else float("nan"),
        "samples": int(len(u)),
    }
    return model, info
