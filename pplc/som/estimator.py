"""The self-organising map of the ``som`` stage (source §4.3.1, eq. 11-13).

A self-organising map trained with MiniSom:

- eq. 11, the winner (best-matching unit) of a sample ``x`` is the node whose
  weight ``w_i`` is most similar by cosine, ``c = argmax_i x·w_i / (‖x‖ ‖w_i‖)``
  (MiniSom's ``activation_distance="cosine"``, which minimises ``1 − cos``);
- eq. 12, a Gaussian neighbourhood on the grid,
  ``h_ci(t) = exp(−‖r_c − r_i‖² / (2 σ(t)²))``;
- eq. 13, the update ``w_i(t+1) = w_i(t) + η(t) h_ci(t) (x(t) − w_i(t))``,
  with ``η`` and ``σ`` decaying as ``η(t) = η₀ / (1 + 2t/T)`` (MiniSom's
  ``asymptotic_decay``; ``T`` = iterations).

Weights start on the plane of the first two principal components (MiniSom's
``pca_weights_init``, deterministic); samples are drawn in a seeded random
order, so a seed gives the same map.
"""

from __future__ import annotations

import time

import numpy as np

_CHUNK = 8192


class SOM:
    """A seeded rectangular SOM with cosine winners (eq. 11-13), scikit-learn style.

    ``fit(X)`` takes physical values (n × k); the normalisation is fitted on
    ``X`` and kept (``offset_``, ``scale_``). ``weights_`` (rows × cols × k) are
    in normalised units; ``component_planes(physical=True)`` gives them back in
    physical units.
    """

    def __init__(
        self,
        rows: int = 12,
        cols: int = 12,
        sigma: float = 3.0,
        learning_rate: float = 0.5,
        iterations: int = 20000,
        decay_function: str = "asymptotic_decay",
        normalization: str = "zscore",
        seed: int = 0,
    ):
        if normalization not in ("zscore", "minmax"):
            raise ValueError(f"normalization must be 'zscore' or 'minmax', got {normalization!r}")
        if rows < 2 or cols < 2:
            raise ValueError("the grid needs at least 2 × 2 nodes")
        self.rows, self.cols = int(rows), int(cols)
        self.sigma, self.learning_rate = float(sigma), float(learning_rate)
        self.iterations, self.decay_function = int(iterations), decay_function
        self.normalization, self.seed = normalization, int(seed)

    # -- normalisation ----------------------------------------------------------
    def _fit_scaler(self, X: np.ndarray) -> None:
        if self.normalization == "zscore":
            offset, scale = X.mean(axis=0), X.std(axis=0)
        else:
            offset, scale = X.min(axis=0), X.max(axis=0) - X.min(axis=0)
        self.offset_ = offset
        self.scale_ = np.where(scale > 0, scale, 1.0)

    def normalize(self, X) -> np.ndarray:
        return (np.asarray(X, dtype=float) - self.offset_) / self.scale_

    # -- training ---------------------------------------------------------------
    def fit(self, X, reference=None) -> SOM:
        """Train on physical values ``X`` (n × k), eq. 11-13.

        The normalisation statistics come from ``reference`` (default ``X``),
        e.g. all training rows when ``X`` is a subsample of them.
        """
        from minisom import MiniSom

        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] < 2 or len(X) < 2:
            raise ValueError(f"need at least 2 rows and 2 channels, got shape {X.shape}")
        if not np.isfinite(X).all():
            raise ValueError("X contains NaN or infinite values")
        self._fit_scaler(X if reference is None else np.asarray(reference, dtype=float))
        Z = self.normalize(X)
        t0 = time.perf_counter()
        som = MiniSom(
            self.rows,
            self.cols,
            Z.shape[1],
            sigma=self.sigma,
            learning_rate=self.learning_rate,
            decay_function=self.decay_function,
            sigma_decay_function=self.decay_function,
            neighborhood_function="gaussian",  # eq. 12
            topology="rectangular",
            activation_distance="cosine",  # eq. 11
            random_seed=self.seed,
        )
        som.pca_weights_init(Z)
        som.train(Z, self.iterations, random_order=True)  # eq. 13
        self.weights_ = np.array(som.get_weights(), dtype=float)
        self.fit_seconds_ = time.perf_counter() - t0
        self.n_fit_rows_ = len(Z)
        return self

    # -- eq. 11 over many rows at once -------------------------------------------
    def _best_two(self, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return best_matching_units(self.weights_, Z, k=2)

    def winners(self, X, normalized: bool = False) -> np.ndarray:
        """Flat index (row-major) of the cosine winner of each row (eq. 11)."""
        Z = np.asarray(X, dtype=float) if normalized else self.normalize(X)
        return best_matching_units(self.weights_, Z, k=1)[0]

    def hits(self, X, normalized: bool = False) -> np.ndarray:
        """How many rows each node wins (rows × cols)."""
        w = self.winners(X, normalized)
        return np.bincount(w, minlength=self.rows * self.cols).reshape(self.rows, self.cols)

    def quantization_error(self, X, normalized: bool = False) -> float:
        """Mean Euclidean distance (normalised units) of each row to its cosine winner's weight."""
        Z = np.asarray(X, dtype=float) if normalized else self.normalize(X)
        w = best_matching_units(self.weights_, Z, k=1)[0]
        flat = self.weights_.reshape(-1, self.weights_.shape[2])
        return float(np.linalg.norm(Z - flat[w], axis=1).mean())

    def topographic_error(self, X, normalized: bool = False) -> float:
        """Share of rows whose best and second-best (cosine) nodes are not neighbours (8-connected)."""
        Z = np.asarray(X, dtype=float) if normalized else self.normalize(X)
        first, second = self._best_two(Z)
        r1, c1 = np.divmod(first, self.cols)
        r2, c2 = np.divmod(second, self.cols)
        return float(np.mean(np.maximum(np.abs(r1 - r2), np.abs(c1 - c2)) > 1))

    def component_planes(self, physical: bool = False) -> np.ndarray:
        """Planes (k × rows × cols); physical units when ``physical``."""
        W = self.weights_ * self.scale_ + self.offset_ if physical else self.weights_
        return np.moveaxis(W, 2, 0)

    def u_matrix(self) -> np.ndarray:
        """Mean Euclidean distance of each node's weight to its 4-connected neighbours."""
        W = self.weights_
        total = np.zeros((self.rows, self.cols))
        count = np.zeros((self.rows, self.cols))
        for axis in (0, 1):
            d = np.linalg.norm(np.diff(W, axis=axis), axis=2)
            lo = [slice(None), slice(None)]
            hi = [slice(None), slice(None)]
            lo[axis], hi[axis] = slice(None, -1), slice(1, None)
            total[tuple(lo)] += d
            total[tuple(hi)] += d
            count[tuple(lo)] += 1
            count[tuple(hi)] += 1
        return total / count


def best_matching_units(weights: np.ndarray, Z: np.ndarray, k: int = 1) -> list[np.ndarray]:
    """The ``k`` most cosine-similar nodes (eq. 11) of every row of ``Z``, best first.

    ``weights`` is rows × cols × d, ``Z`` n × d; returns ``k`` arrays of flat
    (row-major) node indices. Ties go to the lower index, as in MiniSom.
    """
    flat = weights.reshape(-1, weights.shape[-1])
    wn = flat / (np.linalg.norm(flat, axis=1, keepdims=True) + 1e-12)
    Z = np.atleast_2d(np.asarray(Z, dtype=float))
    out = [np.empty(len(Z), dtype=np.int64) for _ in range(k)]
    for s in range(0, len(Z), _CHUNK):
        z = Z[s : s + _CHUNK]
        cos = (z @ wn.T) / (np.linalg.norm(z, axis=1, keepdims=True) + 1e-12)
        order = np.argsort(-cos, axis=1, kind="stable")[:, :k]
        for j in range(k):
            out[j][s : s + _CHUNK] = order[:, j]
    return out
