"""The line's memory: what the discharge line holds, as one element of the learned world's state.

The discharge line holds minutes of mixture, and its mean density sets the
resistance the pumps work against (``docs/plant.md``); a window of 7 codes
sees none of it. With the memory on (``sdae.line_memory``), the state the
learned world moves and the policy observes is ``[code, m]``: the SDAE code
and one more element ``m``, the target concentration ``Cv`` (standardised
as the SDAE standardises it) averaged exponentially over the trailing
``tau_s`` seconds (eq. numbers are this module's):

- (M1) ``m_t = m_{t-1} + (z_t - m_{t-1}) / tau``, ``z_t = (Cv_t - mean) / scale``;
  at a run's first row ``m = z``.

The same recursion runs on the logs (the codes frame's ``line_memory``
column), in the learned world on the decoded ``Cv`` of each step (the
dynamics model predicts the code; ``m`` follows from M1, not from the
network), and in the deployed controller on the rows it reads.

- (M2) ``tau`` is read from the logs as the line's transit time is: among
  ``candidates_s``, the one whose ``m`` best explains the flow velocity,
  the largest R² of ``velocity ~ 1 + Cv + m + s`` (``s`` the setpoint) on
  the training rows. An exponential mean's mean age is ``tau``, a box
  mean's half its width: ``tau`` near half the transit time is expected.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

#: The codes frame's column of the memory (after the ``code_<i>`` columns).
COLUMN = "line_memory"
#: The time constants M2 chooses among (s).
CANDIDATES_S = (30, 60, 120, 180, 240, 360, 480, 720)


def run_starts(run: np.ndarray) -> np.ndarray:
    """True at each row that starts a run (the first row, and where ``run`` changes)."""
    run = np.asarray(run)
    first = np.ones(len(run), dtype=bool)
    first[1:] = run[1:] != run[:-1]
    return first


def exponential_mean(x: np.ndarray, run: np.ndarray, tau_s: float) -> np.ndarray:
    """M1 over rows: ``m_t = m_{t-1} + (x_t - m_{t-1}) / tau``, restarted at ``x`` on each run's first row."""
    from scipy.signal import lfilter

    x = np.asarray(x, dtype=np.float64)
    out = np.empty_like(x)
    a = 1.0 / float(tau_s)
    bounds = [*np.flatnonzero(run_starts(run)), len(x)]
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        # y_n = a x_n + (1 - a) y_{n-1} with y_{-1} = x_lo: lfilter's state (1 - a) x_lo gives y_0 = x_lo
        out[lo:hi] = lfilter([a], [1.0, a - 1.0], x[lo:hi], zi=[(1.0 - a) * x[lo]])[0]
    return out


@dataclass(frozen=True)
class LineMemory:
    """M1 for one concentration channel, in the SDAE's standardised units (see the module docstring)."""

    channel: str  # the target concentration channel
    tau_s: float  # M1's time constant (M2)
    mean: float  # the SDAE's standardisation of ``channel``
    scale: float
    r2: dict | None = None  # M2's R² per candidate (a record; not used)

    def __post_init__(self):
        if not (math.isfinite(self.tau_s) and self.tau_s >= 1):
            raise ValueError(f"the line memory's tau_s must be at least 1 s, got {self.tau_s!r}")
        if not (math.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f"the line memory's scale must be positive, got {self.scale!r}")

    @property
    def history_s(self) -> int:
        """Rows a controller reads before M1 has forgotten its start to 5 % (3 tau)."""
        return int(math.ceil(3 * self.tau_s))

    def standardise(self, cv):
        return (cv - self.mean) / self.scale

    def over_logs(self, cv: np.ndarray, run: np.ndarray) -> np.ndarray:
        """The standardised memory of each row of the logs (M1 per run), float64."""
        return exponential_mean(self.standardise(np.asarray(cv, dtype=np.float64)), run, self.tau_s)

    def step(self, m, cv):
        """M1's next memory from the memory ``m`` (standardised) and the next row's ``cv`` (physical).

        Works on numpy arrays and torch tensors alike; a NaN ``m`` (no memory yet) starts at ``cv``.
        """
        z = self.standardise(cv)
        if isinstance(m, float) and not math.isfinite(m):
            return float(z)
        return m + (z - m) / self.tau_s

    def to_dict(self) -> dict:
        return {k: v for k, v in asdict(self).items() if v is not None}

    @classmethod
    def from_dict(cls, d: dict | None) -> LineMemory | None:
        return None if not d else cls(**d)

    @classmethod
    def fit(
        cls, channel: str, cv, velocity, setpoint, run, mean: float, scale: float, candidates_s=CANDIDATES_S
    ) -> LineMemory:
        """M2: the candidate ``tau`` whose memory best explains the velocity (largest R², training rows)."""
        cv, v, s = (np.asarray(x, dtype=np.float64) for x in (cv, velocity, setpoint))
        z = (cv - mean) / scale
        if not len(candidates_s):
            raise ValueError("the line memory needs at least one candidate time constant")
        scores = {}
        for tau in candidates_s:
            m = exponential_mean(z, run, float(tau))
            X = np.stack([np.ones_like(z), z, m, s], axis=1)
            coef = np.linalg.lstsq(X, v, rcond=None)[0]
            resid = v - X @ coef
            scores[str(int(tau))] = float(1.0 - resid.var() / v.var()) if v.var() > 0 else 0.0
        tau = max(scores, key=lambda t: scores[t])
        return cls(channel=str(channel), tau_s=float(tau), mean=float(mean), scale=float(scale), r2=scores)
