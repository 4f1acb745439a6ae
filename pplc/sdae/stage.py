"""The ``sdae`` stage: fit the stacked denoising autoencoder on the training rows, score the held-out ones.

Inputs: the clean logs (with ingest's ``split`` and ``run``), ``screen``'s
``selected.json`` (which channels), the clean channel table (roles, units)
and, optionally, the reward spec (``reward/spec.json``): the *focus* channels
are the target and the five safety channels the reward reads. With the spec,
eq. 8 can weigh the focus channels (``focus_weight``) and the training rows
near a safety limit (``tail_weight``, ``tail_band``) more, and the stage
measures whether the decoded held-out rows still show the logged violations
(:mod:`pplc.reward.fidelity`: recall and precision per concern).
Writes ``model.pt`` (:class:`~pplc.sdae.estimator.SDAE`), ``codes.parquet``
(the data facts ``timestamp, segment, split, run``, the codes and the action),
``metrics.json`` (Table 1: eq. 25-28 standardised and per physical channel,
beside a PCA floor; ``limits``: the focus channels' R² and the violation
recall and precision after decoding), ``curve.csv`` and ``reconstruction.png``.

Rows with NaN/inf in an input channel or the action are dropped (and logged)
with :func:`pplc.runs.drop_rows`, which cuts a run where a row went missing.
The held-out rows are passed to ``SDAE.fit`` only as the monitored
``val_loss`` of ``curve.csv``; no choice is made on them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from pplc.channels import ChannelTable, read_channel_table
from pplc.io import UserInputError, read_json, save_figure, write_csv, write_json, write_parquet
from pplc.line_memory import COLUMN as LINE_MEMORY
from pplc.metrics import pearson
from pplc.params import as_dict, param
from pplc.plots import subplots
from pplc.reward.fidelity import fidelity_line, near_limits
from pplc.reward.spec import RewardSpec
from pplc.runs import FACT_COLUMNS, drop_rows, read_clean_logs
from pplc.runs import n_train as n_train_rows
from pplc.sdae.scoring import Reconstruction, Table1, flat_limits, focus_limits
from pplc.stage import CHANNEL_TABLE, CLEAN_LOGS, SELECTED, Input, Stage, StageResult

#: The ``Params`` fields that are the estimator's hyper-parameters (the rest are the stage's).
SDAE_PARAMS = (
    "hidden",
    "code_dim",
    "noise_std",
    "mask_fraction",
    "pretrain_epochs",
    "finetune_epochs",
    "batch_size",
    "lr",
    "weight_decay",
)


@dataclass(frozen=True)
class Params:
    """Stacked denoising autoencoder (source §3.1.2, Table 1)."""

    hidden: tuple[int, ...] = param(
        (64, 32),
        "Widths of the hidden layers of the encoder (mirrored in the decoder).",
        minimum=1,
        min_items=1,
    )
    code_dim: int = param(
        14,
        "Elements of one code (the feature vector; 7 in the source): on the default logs 13 meets the "
        "held-out R² criteria only just and 14 with a margin (docs/fidelity.md).",
        minimum=1,
    )
    noise_std: float = param(
        0.1, "Gaussian corruption (standardised units) of the denoising training.", minimum=0
    )
    mask_fraction: float = param(
        0.05, "Share of inputs zeroed (masking corruption) in the denoising training.", minimum=0, maximum=1
    )
    pretrain_epochs: int = param(10, "Epochs of greedy layer-wise pre-training per layer.", minimum=0)
    finetune_epochs: int = param(100, "Epochs of end-to-end fine-tuning.", minimum=1)
    batch_size: int = param(256, "Mini-batch size.", minimum=1)
    lr: float = param(0.003, "Adam learning rate.", exclusive_minimum=0)
    weight_decay: float = param(1.0e-6, "Adam's L2 penalty.", minimum=0)
    focus_weight: float = param(
        5.0,
        "Weight in eq. 8 of the target and the reward's five safety channels, the others 1 "
        "(1: the source's plain loss).",
        exclusive_minimum=0,
    )
    tail_weight: float = param(
        5.0,
        "Extra weight in eq. 8 of training rows near a safety limit (see tail_band; 0: none); "
        "with the reward spec only.",
        minimum=0,
    )
    tail_band: float = param(
        0.8,
        "A row is near a limit when some safety channel is beyond this share of the way from its "
        "training mean to its threshold.",
        exclusive_minimum=0,
        maximum=1,
    )
    carry_focus: bool = param(
        False,
        "Carry the target and the reward's five safety channels beside the code as explicit state "
        "(standardised, unchanged): the dynamics model predicts them and the reward reads them with no "
        "decoding; the code then has code_dim + 6 elements (false: the source's code).",
    )
    line_memory: bool = param(
        False,
        "Add the line memory to the learned world's state: the target concentration's exponential mean "
        "over the line's time constant, read from the logs (pplc.line_memory; false: the source's state, "
        "the code alone).",
    )
    threads: int = param(2, "Torch threads (the rule's threads).", minimum=1, job=False)


def _plot_reconstruction(path, time_min, actual, sdae, pca, channels, why, units, r2, title, code_dim):
    fig, axes = subplots(len(channels), 1, figsize=(10, 2.3 * len(channels)), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, i in zip(axes, range(len(channels))):
        ax.plot(time_min, actual[:, i], color="0.25", lw=0.8, label="actual (held out)")
        ax.plot(time_min, sdae[:, i], color="C0", lw=1.2, label="SDAE reconstruction")
        ax.plot(time_min, pca[:, i], color="C1", lw=0.9, ls="--", label=f"PCA-{code_dim} reconstruction")
        unit = units.get(channels[i], "")
        ax.set_ylabel(f"{channels[i]}\n[{unit}]" if unit else channels[i], fontsize=8)
        ax.set_title(
            f"{channels[i]} ({why[i]}): held-out R² SDAE {r2['sdae'][i]:.3f}, "
            f"PCA-{code_dim} {r2['pca'][i]:.3f}",
            fontsize=9,
        )
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(
        handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.965), ncol=3, fontsize=8, frameon=False
    )
    axes[-1].set_xlabel("time since start of the shown held-out window [min]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    save_figure(path, fig, dpi=110)


def _channels_to_show(channels, target, z_train, r2_test, k=3, constant=()):
    """(channel, why) for the figure: the target, the worst-reconstructed other channel of those
    that vary held out (``constant``: those that do not, whose R² is undefined), then the other
    channels least correlated with the target (what the target does not show)."""
    shown = [(target, "target")] if target in channels else []
    rest = [i for i, c in enumerate(channels) if c != target]
    if not rest:
        return shown
    worst = min(rest, key=lambda i: (channels[i] in constant, r2_test[i]))
    shown.append((channels[worst], "worst reconstructed"))
    rest = [i for i in rest if i != worst and channels[i] not in constant]
    if target in channels:
        t = z_train[:, channels.index(target)]
        r = np.abs(pearson(z_train[:, rest], t))
        corr = dict(zip(rest, r))
        rest.sort(key=lambda i: corr[i])
    return shown + [(channels[i], "least correlated with the target") for i in rest[: k - 1]]


def _line_memory(model, logs: pd.DataFrame, table, target: str, action: str, n_train: int):
    """M2 of :mod:`pplc.line_memory` on the training rows: the target's memory that explains the velocity."""
    from pplc.line_memory import LineMemory

    velocity = table.safety.get("velocity")
    if velocity is None or velocity not in logs.columns or target not in model.channels_:
        raise UserInputError(
            "the line memory needs the target among the SDAE's channels and a velocity channel in the logs"
        )
    k = model.channels_.index(target)
    train = logs.iloc[:n_train]
    return LineMemory.fit(
        target,
        train[target].to_numpy(float),
        train[velocity].to_numpy(float),
        train[action].to_numpy(float),
        train["run"].to_numpy(),
        mean=float(model.mean_[k]),
        scale=float(model.scale_[k]),
    )


@dataclass(frozen=True)
class _Rows:
    """The rows the stage fits and scores: the clean logs less those with NaN/inf in an input or action."""

    logs: pd.DataFrame
    table: ChannelTable
    channels: list[str]  # the SDAE's inputs (the action left out)
    X: np.ndarray  # ``logs[channels]``
    n_train: int
    n_dropped: int

    @property
    def n_test(self) -> int:
        return len(self.logs) - self.n_train

    def index(self, names) -> list[int]:
        """The columns of ``X`` that hold ``names``."""
        return [self.channels.index(c) for c in names]


def _read_rows(inputs, log) -> _Rows:
    """The selected channels of the clean logs, the rows with NaN/inf dropped (their runs cut there)."""
    selected = read_json(inputs["selected"])
    table = read_channel_table(inputs["channels"])
    target, action = table.target, table.action
    channels = [c for c in selected["channels"] if c != action]
    if len(channels) < len(selected["channels"]):
        log(f"sdae: the action channel {action!r} was listed among the channels; it is not an input")
    if target not in channels:
        log(f"sdae: warning: the target {target!r} is not among the selected channels")

    logs = read_clean_logs(inputs["logs"])
    missing = [c for c in [action, *channels] if c not in logs.columns]
    if missing:
        raise UserInputError(f"selected channels missing from the clean logs: {missing}", file=inputs["logs"])
    kept = np.isfinite(logs[[*channels, action]].to_numpy(dtype=float)).all(axis=1)
    n_dropped = int((~kept).sum())
    if n_dropped:
        log(
            f"sdae: dropping {n_dropped} of {len(logs)} rows with NaN/inf in the inputs or the action "
            "(runs cut there)"
        )
        logs = drop_rows(logs, kept)
    n = len(logs)
    n_train = n_train_rows(logs)
    if n_train < 2 or n - n_train < 2:
        raise UserInputError(f"too few rows ({n_train} train, {n - n_train} held out) for the SDAE")
    X = logs[channels].to_numpy(dtype=float)
    log(
        f"sdae: {n} rows ({n_train} train, {n - n_train} held out), {len(channels)} channels, target {target}"
    )
    return _Rows(logs, table, channels, X, n_train, n_dropped)


def _focus(inputs, rows: _Rows) -> tuple[RewardSpec | None, list[str]]:
    """The reward spec (None when not handed in) and the focus channels: its safety channels, the target."""
    spec = RewardSpec.load(inputs["reward"]) if inputs.get("reward") else None
    if spec is not None:
        absent = [c for c in spec.channels if c not in rows.channels]
        if absent:
            raise UserInputError(
                f"the reward's safety channels {absent} are not among the selected channels",
                file=inputs["selected"],
            )
    target = rows.table.target
    focus = [*(spec.channels if spec is not None else ()), *([target] if target in rows.channels else [])]
    return spec, focus


def _weights(params: Params, rows: _Rows, spec: RewardSpec | None, focus: list[str], log):
    """Eq. 8's weights: ``focus_weight`` per focus channel and, with the spec, ``tail_weight`` per training
    row near a safety limit. Returns ``(channel_weights, sample_weight)``, each None when plain."""
    channel_weights = (
        None
        if params.focus_weight == 1.0
        else [params.focus_weight if c in focus else 1.0 for c in rows.channels]
    )
    sample_weight = None
    if spec is None and params.tail_weight > 0:
        log("sdae: no reward spec handed in: the rows near the safety limits are not weighted (tail_weight)")
    elif params.tail_weight > 0:
        h_train = rows.X[: rows.n_train, rows.index(spec.channels)]
        near = near_limits(spec, h_train, h_train.mean(0), params.tail_band)
        sample_weight = 1.0 + params.tail_weight * near
        log(f"sdae: {near.mean():.1%} of the training rows are near a safety limit "
            f"(weight {1 + params.tail_weight:g})")  # fmt: skip
    return channel_weights, sample_weight


def _fit(rows: _Rows, params: Params, weights, explicit: list[str], seed: int, threads: int, log):
    """The SDAE fitted on the training rows (the held-out ones only monitored, as ``val_loss``)."""
    from pplc.sdae.estimator import SDAE

    channel_weights, sample_weight = weights
    hp = {k: v for k, v in as_dict(params).items() if k in SDAE_PARAMS}
    if explicit:
        log(f"sdae: {', '.join(explicit)} carried beside the {params.code_dim}-element learned code")
    model = SDAE(**hp, channel_weights=channel_weights, explicit=explicit, seed=seed, threads=threads)
    X_train, X_test = rows.X[: rows.n_train], rows.X[rows.n_train :]
    model.fit(
        pd.DataFrame(X_train, columns=rows.channels), X_val=X_test, log=log, sample_weight=sample_weight
    )
    log(f"sdae: fitted in {model.fit_seconds_:.1f} s")
    return model


def _metrics_document(rows: _Rows, model, table: Table1, explicit: list[str], limits: dict | None) -> dict:
    """``metrics.json``: Table 1, the data and the model, the focus channels' limits."""
    doc = {
        **table.document(),
        "target": rows.table.target,
        "action": rows.table.action,
        "channels": rows.channels,
        "n_train": rows.n_train,
        "n_test": rows.n_test,
        "n_channels": len(rows.channels),
        "code_dim": model.code_dim,
        "n_codes": model.n_codes,
        "explicit": {f"code_{model.code_dim + j}": c for j, c in enumerate(explicit)},
        "n_dropped_nan": rows.n_dropped,
        "fit_seconds": model.fit_seconds_,
        "params": model.get_params(),
    }
    if limits is not None:
        doc["limits"] = limits
    return doc


def _flat_metrics(rows: _Rows, model, table: Table1, limits: dict | None, spec) -> dict[str, float]:
    """The tracker's flat metrics: Table 1, the data and the model, the focus channels' limits."""
    flat = table.flat(rows.table.target)
    flat.update(
        n_train=float(rows.n_train),
        n_test=float(rows.n_test),
        n_channels=float(len(rows.channels)),
        code_dim=float(model.code_dim),
        n_codes=float(model.n_codes),
        n_dropped_nan=float(rows.n_dropped),
        fit_seconds=float(model.fit_seconds_),
    )
    if limits is not None:
        flat.update(flat_limits(limits, spec.concerns if spec is not None else ()))
    return flat


def _write_files(outdir: Path, model, rows: _Rows, codes: np.ndarray, metrics_json: dict) -> list[Path]:
    """``model.pt``, ``codes.parquet`` (the data facts, the codes, the line memory, the action),
    ``metrics.json`` and ``curve.csv``."""
    action, logs = rows.table.action, rows.logs
    model_path = model.save(outdir / "model.pt")
    codes_df = logs[list(FACT_COLUMNS)].copy()  # the data facts travel with the codes
    for i in range(model.n_codes):  # the learned code, then the explicit channels (standardised)
        codes_df[f"code_{i}"] = codes[:, i]
    if model.line_memory_ is not None:
        codes_df[LINE_MEMORY] = model.line_memory_.over_logs(
            logs[rows.table.target].to_numpy(float), logs["run"]
        )
    codes_df[action] = logs[action].to_numpy(dtype=float)
    codes_path, metrics_path = outdir / "codes.parquet", outdir / "metrics.json"
    curve_path = outdir / "curve.csv"
    write_parquet(codes_path, codes_df)
    write_json(metrics_path, metrics_json)
    curve = pd.DataFrame(model.history_, columns=["phase", "epoch", "train_loss", "val_loss"])
    write_csv(curve_path, curve)
    return [model_path, codes_path, metrics_path, curve_path]


def _figure(path: Path, rows: _Rows, recon: Reconstruction, table: Table1, code_dim: int, explicit) -> Path:
    """``reconstruction.png``: the shown channels over the first 30 min of the held-out rows."""
    channels, target, n_train = rows.channels, rows.table.target, rows.n_train
    shown_why = _channels_to_show(
        channels, target, recon.Z[:n_train], [table.r2(c) for c in channels], constant=table.constant
    )
    shown, why = [c for c, _ in shown_why], [w for _, w in shown_why]
    idx = rows.index(shown)
    w = slice(n_train, min(len(rows.logs), n_train + 1800))  # the first 30 min (at 1 Hz) of the held-out part
    ts = rows.logs["timestamp"].iloc[w]
    if np.issubdtype(ts.dtype, np.datetime64):
        tmin = (ts - ts.iloc[0]).dt.total_seconds().to_numpy() / 60.0
        start = str(ts.iloc[0])
    else:
        tmin = np.arange(len(ts)) / 60.0
        start = f"row {n_train}"
    _plot_reconstruction(
        path,
        tmin,
        recon.X[w][:, idx],
        recon.sdae[w][:, idx],
        recon.pca[w][:, idx],
        shown,
        why,
        rows.table.units(shown),
        {"sdae": [table.r2(c) for c in shown], "pca": [table.pca_r2(c) for c in shown]},
        f"SDAE ({len(channels)} channels → {code_dim}-element codes"
        + (f" + {len(explicit)} carried" if explicit else "")
        + f") on held-out data from {start}; "
        f"mean R² SDAE {table.sdae['r2']:.3f}, PCA-{code_dim} {table.pca['r2']:.3f}",
        code_dim,
    )
    return path


def _loss_curves(history: list[dict]) -> dict[str, list[float]]:
    """The fit's train and val loss per phase (pre-training layers, fine-tuning), for the tracker."""
    curves = {}
    for phase in dict.fromkeys(r["phase"] for r in history):
        rows = [r for r in history if r["phase"] == phase]
        curves[f"sdae_{phase}_train_loss"] = [r["train_loss"] for r in rows]
        curves[f"sdae_{phase}_val_loss"] = [r["val_loss"] for r in rows]
    return curves


def _summary(table: Table1, limits: dict | None, code_dim: int, seconds: float) -> str:
    """The stage's last log line: held-out R² and EVS beside the floor's, the worst channels."""
    sd, pca, constant = table.sdae, table.pca, table.constant
    return (
        f"sdae: held-out R² {sd['r2']:.4f} EVS {sd['evs']:.4f} "
        + (f"({table.r2_varying:.4f} without {', '.join(constant)}, constant held out) " if constant else "")
        + f"(PCA-{code_dim}: R² {pca['r2']:.4f} EVS {pca['evs']:.4f}); "
        f"worst channel R² {table.r2_min_channel:.3f}"
        + (f", worst focus channel R² {limits['r2_min']:.3f}" if limits else "")
        + f"; {seconds:.1f} s in all"
    )


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``sdae`` (see the module docstring)."""
    from pplc.seeding import torch_session

    with torch_session(seed, threads):  # inference after fitting runs seeded and on these threads too
        return _fit_and_score(inputs, Path(outdir), params, seed, threads, log)


def _fit_and_score(inputs, outdir: Path, params: Params, seed: int, threads: int, log) -> StageResult:
    """Read, weigh, fit, score (Table 1, the limits), fit the line memory, write the files and the figure."""
    t_start = time.perf_counter()
    rows = _read_rows(inputs, log)
    target, n_train = rows.table.target, rows.n_train
    spec, focus = _focus(inputs, rows)
    weights = _weights(params, rows, spec, focus, log)
    explicit = focus if params.carry_focus else []
    model = _fit(rows, params, weights, explicit, seed, threads, log)

    recon = Reconstruction.of(model, rows.X, rows.channels, explicit, n_train, seed)
    table = Table1.score(recon, rows.channels, n_train)
    safe_idx = rows.index(spec.channels) if spec is not None else []
    limits = focus_limits(
        table,
        focus,
        spec,
        recon.X[n_train:, safe_idx],
        recon.sdae[n_train:, safe_idx],
        rows.logs["run"].to_numpy()[n_train:],
        carried=bool(explicit),
    )
    metrics_json = _metrics_document(rows, model, table, explicit, limits)

    if params.line_memory:
        model.line_memory_ = _line_memory(model, rows.logs, rows.table, target, rows.table.action, n_train)
        log(f"sdae: line memory of {target!r} with tau {model.line_memory_.tau_s:g} s (velocity R² "
            f"{model.line_memory_.r2[str(int(model.line_memory_.tau_s))]:.3f})")  # fmt: skip
        metrics_json["line_memory"] = model.line_memory_.to_dict()

    artifacts = _write_files(outdir, model, rows, recon.codes, metrics_json)
    artifacts.append(_figure(outdir / "reconstruction.png", rows, recon, table, model.code_dim, explicit))

    flat = _flat_metrics(rows, model, table, limits, spec)
    if limits is not None and "decoded" in limits:
        log(f"sdae: held-out violations seen after decoding (recall/precision, logged s): "
            f"{fidelity_line(limits['decoded'], spec.concerns)}; the logs' centred 3-s median: "
            f"{fidelity_line(limits['logs_median_3s'], spec.concerns)}")  # fmt: skip
    log(_summary(table, limits, model.code_dim, time.perf_counter() - t_start))
    return StageResult(
        metrics=flat,
        params={"n_channels": len(rows.channels)},
        artifacts=artifacts,
        curves=_loss_curves(model.history_),
    )


STAGE = Stage(
    name="sdae",
    help="stacked denoising autoencoder to codes of code_dim elements (14; the source 7; §3.1.2, Table 1)",
    inputs={
        "logs": CLEAN_LOGS,
        "selected": SELECTED,
        "channels": CHANNEL_TABLE,
        "reward": Input("reward/spec.json (the focus channels, their thresholds)", optional=True),
    },
    params=Params,
    run=run,
    threads=True,
)
