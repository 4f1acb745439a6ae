"""The ``som`` stage: the channels behind the slurry concentration (source §4.3.1, eq. 11-13, Table 3).

The SOM (:class:`~pplc.som.estimator.SOM`) is trained on the selected state
channels (the target, slurry concentration, included; the swing-speed action
never), normalised with statistics of the training rows only (ingest's
``split``). For speed, at most ``max_rows`` training rows (default 20,000,
drawn without replacement with the seed) are used. The channels are ranked by
their contribution degree (:mod:`pplc.som.contribution`); ``data_pearson`` is
the plain Pearson correlation of the channel with the target on the training
rows, for comparison.

The stage (:func:`run`) writes ``som/contributions.csv`` and
``som/planes.png`` (component planes of the target and the top channels, and
the U-matrix). Roles and units come from the clean channel table.
"""

from __future__ import annotations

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
from pplc.som.contribution import contribution_degrees
from pplc.som.estimator import SOM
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
