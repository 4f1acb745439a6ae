"""Exact Maximal Information Coefficient (MIC), value for value as minepy, but faster.

This package is the readable part: the public functions, input checks, the grid
parameters and the per-target precomputation. The compiled kernels (numba) are in
:mod:`pplc.mic._kernels`, with the notes on what was changed for speed.

What MIC is
-----------
For two channels ``x`` and ``y`` of ``n`` samples, place an ``nx × ny`` grid on the
scatter plot and read the mutual information of the cell frequencies,

    I_G(X;Y) = Σ_ij p_ij log(p_ij / (p_i· p_·j))                  (source study, eq. 3)

The characteristic matrix holds, for every grid shape with ``nx·ny < B(n) = n^alpha``,
the best ``I`` over all placements of the grid lines normalised by ``log min(nx, ny)``;
MIC is its largest entry                                             (source study, eq. 4)

    MIC(X;Y) = max_{nx·ny < B(n)}  max_G I_G(X;Y) / log min(nx, ny).

The value lies in [0, 1]; natural logarithms are used throughout (the base cancels).
The source study is Wei et al., "PPLC: Data-driven offline learning approach for
excavating control of cutter suction dredgers" (eq. 3-4); the definition is Reshef et
al. (2011).

Parameters
----------
``alpha`` sets the grid budget: ``alpha`` in (0, 1] gives ``B = max(n**alpha, 4)``,
``alpha >= 4`` gives ``B = min(alpha, n)``. The characteristic matrix has a row for each
``ny = 2 .. floor(B/2)`` and, in row ``ny``, columns ``nx = 2 .. floor(B/ny)`` (see
:func:`_grid_params`, minepy's ``init_score``). ``c`` is the clumps factor: with at most
``nx_max`` columns, the optimised axis is first coarsened to at most ``k = c·nx_max``
superclumps (step 2 below).

Algorithm
---------
The maximisation over all grids is intractable; like minepy (Albanese et al. 2013) we
use Reshef et al.'s (2011) ApproxMaxMI heuristic, in minepy's ``est="mic_approx"``
flavour and with minepy's exact arithmetic:

1. for each number of rows ``ny = 2, 3, ...`` one axis (first ``y``) is equipartitioned
   into ``ny`` rows (``EquipartitionYAxis``: tied values never split, rows are closed
   greedily at the count closest to the running target size);
2. the other axis is cut into *clumps* (maximal runs of consecutive points in the same row;
   a run of tied values spread over several rows is one clump of its own) and, when there
   are more than ``k = c·nx_max`` clumps, merged into ``k`` *superclumps* by the same
   equipartition (``GetClumpsPartition`` / ``GetSuperclumpsPartition``);
3. ``OptimizeXAxis``: a dynamic programme over superclump boundaries finds, for every
   number of columns ``l = 2..nx_max``, the column placement of largest mutual information:
   ``I[t][l] = H(Q) + max_s (c_s/c_t)(I[s][l-1] - H(Q)) - ((c_t-c_s)/c_t) H(<c_s,c_t>, Q)``;
4. the same is done with the roles of ``x`` and ``y`` swapped, the two characteristic
   matrices are merged entry by entry (larger wins, as minepy's ``MAX``) and MIC is the
   largest entry.

The numbers are minepy 1.2.6's (``libmine/mine.c``): the same partitions, the same
entropy formulas evaluated with the same floating-point operations in the same order
(per entry), the same normalisation ``log min(l, q)`` with ``q`` the number of rows actually
obtained, the same ``NaN`` behaviour on constant inputs.  Results agree with minepy to the
last bit in the tests; the tolerance promised is 1e-9.

Speed
-----
What depends on the target alone (sort order, tie runs, its equipartitions) is computed
once per target (:class:`_Target`) and shared by the channels of :func:`mic_many`, which
also spreads channels over threads (the compiled kernels release the GIL; each channel
is computed by the same serial code, so the values do not depend on ``n_jobs``).
At n = 43,200 (alpha 0.6, c 15) a pair takes 1-3 s of one core where minepy takes 15-95 s
(about 29× the throughput per core on the benchmark's 8 channels, identical values); time
grows about as n^1.5-1.9 (the DP is O(B³) = O(n^(3·alpha))). See ``benchmarks/bench_mic.py``
and, for how, :mod:`pplc.mic._kernels`.

``mic_approx`` only (not ``mic_e``), and only MIC (not MAS/MEV/MCN/TIC), are provided.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, as_completed

import numpy as np

from ._kernels import _equipartitions, _pair, _tie_runs
from ._kernels import _qdiv as _qdiv  # re-exported: tests check it against IEEE division

__all__ = ["mic", "mic_many", "characteristic_matrix"]


# ---------------------------------------------------------------------------
# log table: log(k) for integer counts k, evaluated by the C library's log()
# (CPython's math.log calls it), so that every logarithm equals minepy's.
# ---------------------------------------------------------------------------
_log_lock = threading.Lock()
_log_table = np.zeros(1, dtype=np.float64)


def _logs_upto(n: int) -> np.ndarray:
    """``t[k] = log(k)`` for ``k = 1..n`` and ``t[0] = 0`` (minepy's convention for empty cells)."""
    global _log_table
    with _log_lock:
        if _log_table.shape[0] <= n:
            m = max(n + 1, 2 * _log_table.shape[0])
            t = np.empty(m, dtype=np.float64)
            t[0] = 0.0
            t[1:] = [math.log(float(k)) for k in range(1, m)]
            _log_table = t
        return _log_table


# ---------------------------------------------------------------------------
# parameters, as init_score() in mine.c
# ---------------------------------------------------------------------------
def _grid_params(n: int, alpha: float, c: float) -> tuple[int, np.ndarray, np.ndarray]:
    """(number of rows of the characteristic matrix, m[i], k[i]) as minepy's init_score."""
    if 0.0 < alpha <= 1.0:
        B = max(math.pow(float(n), alpha), 4.0)
    elif alpha >= 4.0:
        B = min(alpha, float(n))
    else:
        raise ValueError("alpha must be in (0.0, 1.0] or >= 4.0")
    if not c > 0.0:
        raise ValueError("c must be > 0.0")
    nrows = max(int(math.floor(B / 2.0)), 2) - 1
    m = np.array([int(math.floor(B / float(i + 2))) - 1 for i in range(nrows)], dtype=np.int64)
    k = np.array([max(int(c * float(mi + 1)), 1) for mi in m], dtype=np.int64)
    return nrows, m, k


# ---------------------------------------------------------------------------
# input checks and the per-target precomputation
# ---------------------------------------------------------------------------
def _as_vector(a, name: str) -> np.ndarray:
    v = np.ascontiguousarray(a, dtype=np.float64)
    if v.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {v.shape}")
    return v


class _Target:
    """What depends on the target ``y`` (and n, alpha, c) alone; shared by all channels.

    Holds the grid parameters (``m[i] + 1``: the largest column count for ``i+2`` rows,
    ``k[i]``: the superclump bound), the log table, ``y``'s stable sort order and ranks, its runs of
    tied values and its equipartitions into 2, 3, ... rows. :meth:`score` runs one channel
    against it.
    """

    def __init__(self, y: np.ndarray, alpha: float, c: float):
        n = y.shape[0]
        if n < 4:
            raise ValueError(f"MIC needs at least 4 samples, got {n}")
        if np.isnan(y).any():
            raise ValueError("y contains NaN; drop those rows first")
        self.n = n
        _, self.m, self.k = _grid_params(n, float(alpha), float(c))
        self.logt = _logs_upto(n)
        self.order = np.argsort(y, kind="mergesort").astype(np.int64)
        self.rank = np.empty(n, dtype=np.int64)
        self.rank[self.order] = np.arange(n, dtype=np.int64)
        self.lens, self.run_of = _tie_runs(y[self.order])
        self.starts, self.offs, self.qs = _equipartitions(self.lens, n, self.m.shape[0])

    def score(self, x: np.ndarray) -> tuple[np.ndarray, float]:
        """(characteristic matrix, MIC) of channel ``x`` (1-D float64, length n) against ``y``."""
        if x.shape[0] != self.n:
            raise ValueError(f"length mismatch: x has {x.shape[0]} samples, y has {self.n}")
        if np.isnan(x).any():
            raise ValueError("x contains NaN; drop those rows first")
        M, best = _pair(
            x,
            self.order,
            self.rank,
            self.lens,
            self.run_of,
            self.starts,
            self.offs,
            self.qs,
            self.m,
            self.k,
            self.logt,
        )
        return M, float(best)


# ---------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------
def characteristic_matrix(x, y, alpha: float = 0.6, c: float = 15) -> np.ndarray:
    """minepy's characteristic matrix, as its ``get_score()`` (padded with NaN to a 2-D array).

    ``M[i, j]`` is the best normalised MI of grids with ``y`` cut into ``i+2`` rows and ``x``
    into ``j+2`` columns (over both orientations), for ``(i+2)(j+2) ≤ B``; entries outside
    that limit are NaN (and so are minepy's entries for a constant ``y``).
    """
    xv, yv = _as_vector(x, "x"), _as_vector(y, "y")
    if xv.shape[0] != yv.shape[0]:
        raise ValueError(f"length mismatch: x has {xv.shape[0]} samples, y has {yv.shape[0]}")
    return _Target(yv, alpha, c).score(xv)[0]


def mic(x, y, alpha: float = 0.6, c: float = 15) -> float:
    """MIC of ``x`` and ``y``, equal to minepy's ``MINE(alpha, c, est="mic_approx")``.

    ``alpha`` in (0, 1] gives ``B = max(n**alpha, 4)``, ``alpha >= 4`` gives
    ``B = min(alpha, n)``; ``c`` bounds the superclumps to ``c·(columns)``. Raises
    ``ValueError`` on NaN, on unequal lengths and on fewer than 4 samples.
    """
    xv, yv = _as_vector(x, "x"), _as_vector(y, "y")
    if xv.shape[0] != yv.shape[0]:
        raise ValueError(f"length mismatch: x has {xv.shape[0]} samples, y has {yv.shape[0]}")
    return _Target(yv, alpha, c).score(xv)[1]


def mic_many(
    X,
    y,
    alpha: float = 0.6,
    c: float = 15,
    n_jobs: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> np.ndarray:
    """MIC of every column of ``X`` (n × k) against ``y`` (n); returns k values.

    The target's sort order, tie runs and equipartitions are computed once. ``n_jobs``
    threads score channels concurrently (``-1``: all cores); each value is computed by the
    same serial code, so results do not depend on ``n_jobs``. ``progress(done, total)``
    is called (from the calling thread) after each channel.
    """
    Xa = np.asarray(X, dtype=np.float64)
    if Xa.ndim == 1:
        Xa = Xa[:, None]
    if Xa.ndim != 2:
        raise ValueError(f"X must be 2-D (n × k), got shape {Xa.shape}")
    yv = _as_vector(y, "y")
    if Xa.shape[0] != yv.shape[0]:
        raise ValueError(f"length mismatch: X has {Xa.shape[0]} rows, y has {yv.shape[0]}")
    k = Xa.shape[1]
    target = _Target(yv, alpha, c)
    cols = [np.ascontiguousarray(Xa[:, j]) for j in range(k)]
    for j, col in enumerate(cols):
        if np.isnan(col).any():
            raise ValueError(f"X column {j} contains NaN; drop those rows first")
    out = np.empty(k, dtype=np.float64)
    if n_jobs is None or n_jobs == 0:
        n_jobs = 1
    if n_jobs < 0:
        import os

        n_jobs = max(1, (os.cpu_count() or 1) + 1 + n_jobs)
    n_jobs = min(int(n_jobs), max(k, 1))
    if n_jobs <= 1:
        for j, col in enumerate(cols):
            out[j] = target.score(col)[1]
            if progress is not None:
                progress(j + 1, k)
        return out
    with ThreadPoolExecutor(max_workers=n_jobs) as pool:
        futures = {pool.submit(target.score, col): j for j, col in enumerate(cols)}
        done = 0
        for fut in as_completed(futures):
            out[futures[fut]] = fut.result()[1]
            done += 1
            if progress is not None:
                progress(done, k)
    return out
