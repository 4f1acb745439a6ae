"""SOM indicator extraction: the channels behind the slurry concentration (§4.3.1, eq. 11-13, Table 3).

A self-organising map is trained on the selected state channels (the target,
slurry concentration, included; the swing-speed action never), normalised with
statistics of the training rows only (first ``train_fraction`` of rows,
chronologically). Training uses MiniSom with:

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
order, so a seed gives the same map. For speed, at most ``max_rows`` training
rows (default 20,000, drawn without replacement with the seed) are used.

**Contribution degree** (Table 3). The component plane ``P_j`` of channel
``j`` is the ``rows × cols`` map of the j-th weight (normalised units). The
similarity of channel ``j`` with the concentration is the absolute Pearson
correlation of its plane with the target's plane, weighted over the nodes by
their hit counts ``n_i`` (training rows won by node i, eq. 11), so empty nodes
between clusters do not count::

    s_j = | Σ n_i (P_j,i − P̄_j)(P_y,i − P̄_y) | / sqrt(Σ n_i (P_j,i − P̄_j)² · Σ n_i (P_y,i − P̄_y)²)
    contribution_j = s_j / Σ_k s_k        (over all selected channels k except the target)

Contributions are non-negative and sum to 1; ``rank`` 1 is the largest.
``plane_correlation`` keeps the sign (density rises with concentration, flow
velocity falls), and ``data_pearson`` is the plain Pearson correlation of the
channel with the target on the training rows, for comparison.

The stage (:func:`run`) writes ``som/contributions.csv`` and
``som/planes.png`` (component planes of the target and the top channels, and
the U-matrix). Roles and units come from the clean channel table, the training
rows from ingest's ``split``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd

from pplc.channels import read_channel_table
from pplc.io import UserInputError, read_json, save_figure, write_csv
from pplc.metrics import pearson
from pplc.params import param
from pplc.plots import subplots
from pplc.runs import read_clean_logs
from pplc.stage import CHANNEL_TABLE, CLEAN_LOGS, SELECTED, Stage, StageResult


@dataclass(frozen=True)
class Params:
    """Self-organising map over the selected channels (source §4.3.1, eq. 11-13, Table 3)."""

    rows: int = param(12, "Grid height (nodes).", minimum=2)
    cols: int = param(12, "Grid width (nodes).", minimum=2)
    sigma: float = param(3.0, "Initial Gaussian neighbourhood radius in nodes (eq. 12).", exclusive_minimum=0)
    learning_rate: float = param(0.5, "Initial learning rate (eq. 13).", exclusive_minimum=0)
    iterations: int = param(20000, "Single-sample updates.", minimum=1)
    decay_function: Literal["asymptotic_decay", "inverse_decay_to_zero", "linear_decay_to_zero"] = param(
        "asymptotic_decay", "MiniSom's decay of learning rate and radius."
    )
    normalization: Literal["zscore", "minmax"] = param("zscore", "Per-channel scaling from training rows.")
    max_rows: int = param(20000, "Training rows used at most (seeded subsample).", minimum=10)
    top_k: int = param(7, "Channels shown in planes.png and logged as metrics.", minimum=1)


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


def contribution_degrees(planes: np.ndarray, hits: np.ndarray, target_index: int) -> dict[str, np.ndarray]:
    """Contribution degree of every plane to the target's plane (see the module docstring).

    ``planes`` is k × rows × cols, ``hits`` rows × cols. Returns arrays of
    length k: ``plane_correlation`` (signed, hit-weighted), ``similarity``
    (its absolute value) and ``contribution`` (similarity normalised to sum to
    1 over the channels other than the target; the target's own entry is NaN).
    """
    n = hits.reshape(-1).astype(float)
    if n.sum() <= 0:
        n = np.ones_like(n)
    w = n / n.sum()
    P = planes.reshape(planes.shape[0], -1)
    Pc = P - (P @ w)[:, None]
    cov = (Pc * w) @ Pc[target_index]
    var = (Pc**2) @ w
    den = np.sqrt(var * var[target_index])
    corr = np.divide(cov, den, out=np.zeros_like(cov), where=den > 0)
    sim = np.abs(corr)
    others = np.arange(len(P)) != target_index
    total = sim[others].sum()
    contrib = np.full(len(P), np.nan)
    contrib[others] = sim[others] / total if total > 0 else 1.0 / others.sum()
    return {"plane_correlation": corr, "similarity": sim, "contribution": contrib}


# --------------------------------------------------------------------------- #
# figure
# --------------------------------------------------------------------------- #
def plot_planes(som: SOM, names: list[str], table: pd.DataFrame, target: str, units: dict, top_k: int):
    """Component planes of the target and the ``top_k`` channels, plus the U-matrix and hits."""
    planes = som.component_planes(physical=True)
    top = list(table["channel"].head(top_k))
    shown = [target, *top]
    n_panels = len(shown) + 1
    ncols = min(4, n_panels)
    nrows = int(np.ceil(n_panels / ncols))
    fig, axes = subplots(nrows, ncols, figsize=(3.4 * ncols, 3.2 * nrows), squeeze=False)
    by_name = table.set_index("channel")
    for ax, name in zip(axes.flat, shown):
        j = names.index(name)
        im = ax.imshow(planes[j], cmap="viridis", origin="lower")
        cb = fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
        cb.set_label(units.get(name, ""), fontsize=7)
        cb.ax.tick_params(labelsize=7)
        if name == target:
            title = f"{name}\n(target)"
        else:
            row = by_name.loc[name]
            title = (
                f"#{int(row['rank'])} {name}\n"
                f"c = {row['contribution']:.3f}, r = {row['plane_correlation']:+.2f}"
            )
        ax.set_title(title, fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    ax = axes.flat[len(shown)]
    im = ax.imshow(som.u_matrix(), cmap="bone_r", origin="lower")
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04).ax.tick_params(labelsize=7)
    ax.set_title("U-matrix (normalised distance)", fontsize=8)
    ax.set_xticks([])
    ax.set_yticks([])
    for ax in list(axes.flat)[n_panels:]:
        ax.axis("off")
    fig.suptitle(
        f"SOM {som.rows}×{som.cols} component planes: the target and the top {len(top)} channels "
        f"by contribution degree",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------- #
# stage
# --------------------------------------------------------------------------- #
def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``som``: train the SOM on the training rows, rank the channels (Table 3).

    Writes ``outdir/contributions.csv`` (channel, contribution, rank,
    plane_correlation, similarity, data_pearson, role, concern; sorted by
    contribution, descending; the target is not listed) and
    ``outdir/planes.png``.
    """
    p, outdir = params, Path(outdir)
    selected = read_json(inputs["selected"])
    table = read_channel_table(inputs["channels"])
    target, action = table.target, table.action
    names = [c for c in selected["channels"] if c != action]
    if target not in names:
        names = [target, *names]
    if len(names) < 2:
        raise UserInputError(
            "the SOM needs the target and at least one more channel", file=inputs["selected"]
        )
    logs = read_clean_logs(inputs["logs"])
    missing = [c for c in names if c not in logs.columns]
    if missing:
        raise UserInputError(f"selected channels missing from the clean logs: {missing}", file=inputs["logs"])
    X = logs[names].to_numpy(dtype=float)
    train = logs["split"].to_numpy() == "train"
    n_train = int(train.sum())
    if n_train < 2 or len(X) - n_train < 1:
        raise UserInputError(f"too few rows ({n_train} train, {len(X) - n_train} held out) for the SOM")
    X_train, X_test = X[train], X[~train]
    rng = np.random.default_rng(seed)
    max_rows = p.max_rows
    if n_train > max_rows:
        idx = np.sort(rng.choice(n_train, size=max_rows, replace=False))
        X_fit = X_train[idx]
        log(f"som: subsampled {max_rows} of {n_train} training rows (seed {seed})")
    else:
        X_fit = X_train
    log(
        f"som: {p.rows}×{p.cols} map, {len(names)} channels, {len(X_fit)} rows, "
        f"{p.iterations} iterations, {p.normalization} normalisation"
    )

    som = SOM(
        rows=p.rows,
        cols=p.cols,
        sigma=p.sigma,
        learning_rate=p.learning_rate,
        iterations=p.iterations,
        decay_function=p.decay_function,
        normalization=p.normalization,
        seed=seed,
    )
    som.fit(X_fit, reference=X_train)  # normalised by all training rows, trained on the (sub)sample
    log(f"som: trained in {som.fit_seconds_:.1f} s")

    ti = names.index(target)
    hits = som.hits(X_fit)
    deg = contribution_degrees(som.component_planes(), hits, ti)
    data_r = pearson(X_train, X_train[:, ti])
    others = [j for j in range(len(names)) if j != ti]
    ranks = pd.DataFrame(
        {
            "channel": [names[j] for j in others],
            "contribution": deg["contribution"][others],
            "plane_correlation": deg["plane_correlation"][others],
            "similarity": deg["similarity"][others],
            "data_pearson": data_r[others],
            "role": [table.role_of(names[j]) for j in others],
            "concern": [table.concern_of(names[j]) for j in others],
        }
    )
    ranks = ranks.sort_values(["contribution", "channel"], ascending=[False, True], kind="stable")
    ranks.insert(2, "rank", np.arange(1, len(ranks) + 1))
    ranks = ranks.reset_index(drop=True)

    qe_train = som.quantization_error(X_fit)
    te_train = som.topographic_error(X_fit)
    qe_test = som.quantization_error(X_test)
    te_test = som.topographic_error(X_test)
    write_csv(outdir / "contributions.csv", ranks)
    save_figure(outdir / "planes.png", plot_planes(som, names, ranks, target, table.units(names), p.top_k))
    top = ranks.head(p.top_k)
    log("som: contribution degrees (top):")
    for _, r in top.iterrows():
        log(
            f"  #{r['rank']:>2} {r['channel']:<36} {r['contribution']:.4f}  "
            f"(plane r {r['plane_correlation']:+.2f})"
        )

    metrics = {
        "quantization_error": qe_test,
        "topographic_error": te_test,
        "quantization_error_train": qe_train,
        "topographic_error_train": te_train,
        "n_channels": len(names),
        "n_rows_fit": len(X_fit),
        "n_train": n_train,
        "fit_seconds": som.fit_seconds_,
        "nodes_hit_fraction": float((hits > 0).mean()),
        **{f"contribution_{r['channel']}": float(r["contribution"]) for _, r in top.iterrows()},
    }
    return StageResult(
        metrics=metrics,
        params={"target": target},
        artifacts=[outdir / "contributions.csv", outdir / "planes.png"],
    )


STAGE = Stage(
    name="som",
    help="SOM indicator extraction, contribution degrees (source §4.3.1, Table 3)",
    inputs={
        "logs": CLEAN_LOGS,
        "selected": SELECTED,
        "channels": CHANNEL_TABLE,
    },
    params=Params,
    run=run,
)
