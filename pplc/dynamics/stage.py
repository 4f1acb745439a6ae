"""The ``dynamics`` stage: train one architecture on the SDAE codes, score it, write its files."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from pplc.channels import read_channel_table
from pplc.dynamics.params import Params
from pplc.io import UserInputError, save_figure, write_csv, write_json
from pplc.metrics import METRIC_NAMES
from pplc.reward.fidelity import fidelity_line, flat_fidelity
from pplc.reward.spec import RewardSpec
from pplc.runs import read_clean_logs
from pplc.stage import CHANNEL_TABLE, Input, Stage, StageResult

CURVE_COLUMNS = ("epoch", "train_loss", "val_loss", "val_accuracy")


def run(inputs, outdir, params: Params, *, seed: int = 0, threads: int = 1, log=print) -> StageResult:
    """Stage ``dynamics`` ``{arch}``: train on the training windows, score the held-out ones.

    Reads ``inputs["codes"]`` (``sdae/codes.parquet``, with the runs and the
    split of the clean logs), ``inputs["sdae"]`` (``sdae/model.pt``, to score
    after decoding) and the action's name from ``inputs["channels"]``; with
    ``inputs["reward"]`` and ``inputs["logs"]`` also whether the model sees the
    logged violations (``limits`` in ``metrics.json``, ``limits_*`` metrics).
    Writes under ``outdir``: ``model.pt`` (``DynamicsModel``), ``metrics.json``,
    ``curve.csv`` (epoch, train_loss, val_loss, val_accuracy, and the ensemble's
    columns) and ``fig11.png``. With ``inputs["checkpoint"]`` (a scratch
    folder) a checkpoint is written there after every epoch, resumed from when
    it matches, and removed at the end. The flat metric names are the same for
    both architectures, except the ensemble-spread ones
    (``uncertainty_spearman_*``, ``uncertainty_within_*``, ...) that exist only for K > 1.
    """
    from pplc.dynamics.data import WindowData
    from pplc.dynamics.evaluate import Decoder, limits, one_step, rollouts
    from pplc.dynamics.figures import plot_fig11
    from pplc.dynamics.train import fit_dynamics, resolve_params
    from pplc.sdae import SDAE
    from pplc.seeding import torch_session

    t_start = time.perf_counter()
    arch, window = params.arch, params.window
    hp = resolve_params(arch, params)
    K, tol = hp["ensemble"], hp["accuracy_tolerance"]
    outdir = Path(outdir)
    action = read_channel_table(inputs["channels"]).action
    frame = pd.read_parquet(inputs["codes"])
    if action not in frame.columns:
        raise UserInputError(f"the action channel '{action}' is not in the codes", file=inputs["codes"])
    data = WindowData(frame, window=window, action=action, log=log)
    if len(data.test) < 2:
        raise UserInputError(
            f"too few held-out windows ({len(data.test)}) of {window} rows", file=inputs["codes"]
        )
    sdae = SDAE.load(inputs["sdae"])
    log(
        f"dynamics {arch}: {len(data.train)} training / {len(data.test)} held-out windows of "
        f"{window}×{data.code_dim} codes, action {data.action!r}; K={K}, {hp['epochs']} epochs, "
        f"{'Adam' if arch == 'improved' else 'SGD'}, {threads} thread(s)"
    )
    ckpt = Path(inputs["checkpoint"]) / "checkpoint.pt" if inputs.get("checkpoint") else None
    model, history = fit_dynamics(data, arch, hp, seed=seed, threads=threads, log=log, checkpoint=ckpt)
    model_path = model.save(outdir / "model.pt")

    t_eval = time.perf_counter()
    with torch_session(seed, threads):
        decoder = Decoder(sdae, data.codes[data.train_rows])
        one, uncertainty, one_mean = one_step(model, data, tol, decoder)
        roll = rollouts(model, data, hp["horizons"], hp["rollout_starts"], decoder, log)
        fidelity = None
        if inputs.get("reward") and inputs.get("logs"):
            spec = RewardSpec.load(inputs["reward"])
            logged = logged_channels(inputs["logs"], data.frame, spec.channels)
            fidelity = limits(
                model, data, sdae, spec, logged, params.limit_horizons, params.limit_starts, one_mean
            )
    eval_seconds = time.perf_counter() - t_eval
    train_seconds = float(model.meta["train_seconds"])

    curve = pd.DataFrame(
        history, columns=[*CURVE_COLUMNS, "ensemble_val_loss", "ensemble_val_accuracy", "seconds"]
    )
    curve["accuracy_tolerance"] = tol
    curve_path = outdir / "curve.csv"
    write_csv(curve_path, curve)
    metrics_json = {
        **{k: one[k] for k in METRIC_NAMES},
        "units": "code units (the SDAE's codes); physical: see physical.definition",
        "accuracy": one["accuracy"],
        "per_code": one["per_code"],
        "delta": one["delta"],
        "persistence": one["persistence"],
        "physical": one["physical"],
        "rollout": roll,
        "uncertainty": uncertainty,
        **({"members": one["members"]} if "members" in one else {}),
        "arch": arch,
        "ensemble": K,
        "window": int(window),
        "code_dim": data.code_dim,
        "action": data.action,
        "action_low": model.action_low,
        "action_high": model.action_high,
        "n_train_windows": int(len(data.train)),
        "n_test_windows": int(len(data.test)),
        "train_seconds": train_seconds,
        "eval_seconds": eval_seconds,
        "threads": int(threads),
        "params": hp,
        "seed": int(seed),
        "member_seeds": model.meta["member_seeds"],
    }
    if fidelity is not None:
        metrics_json["limits"] = fidelity
    metrics_path = outdir / "metrics.json"
    write_json(metrics_path, metrics_json)
    fig_path = outdir / "fig11.png"
    save_figure(fig_path, plot_fig11(curve, arch, tol, K, one["accuracy"]["persistence"]))
    if ckpt is not None:
        ckpt.unlink(missing_ok=True)

    flat = {k: one[k] for k in METRIC_NAMES}
    flat["accuracy"] = one["accuracy"]["value"]
    flat.update({f"delta_{k}": one["delta"][k] for k in METRIC_NAMES})
    flat.update({f"persistence_{k}": one["persistence"][k] for k in METRIC_NAMES})
    flat.update({f"physical_{k}": one["physical"][k] for k in METRIC_NAMES})
    for h in hp["horizons"]:
        r = roll[str(h)]
        if "r2" in r:
            flat.update({f"rollout_{k}_{h}": r[k] for k in METRIC_NAMES})
            flat[f"rollout_physical_r2_{h}"] = r["physical"]["r2"]
            flat[f"rollout_persistence_r2_{h}"] = r["persistence"]["r2"]
    if K > 1:
        for k in ("spearman_pooled", "spearman_per_sample", "within_1sigma", "within_2sigma", "median_abs_z"):
            flat[f"uncertainty_{k}"] = uncertainty[k]
        flat["uncertainty_ood_action_std_ratio"] = uncertainty["ood_action_std_ratio"]
    for k in ("within_1sigma", "within_2sigma"):
        flat[f"uncertainty_with_residual_{k}"] = uncertainty["with_residual"][k]
    last = history[-1] if history else {}
    flat.update(
        ensemble=K,
        n_train_windows=len(data.train),
        n_test_windows=len(data.test),
        train_seconds=train_seconds,
        eval_seconds=eval_seconds,
        final_train_loss=last.get("train_loss", float("nan")),
        final_val_loss=last.get("val_loss", float("nan")),
    )
    if fidelity is not None:
        for where in [k for k in fidelity if isinstance(fidelity[k], dict) and "any" in fidelity[k]]:
            flat.update(flat_fidelity(fidelity[where], f"limits_{where}", spec.concerns))
            log(f"dynamics {arch}: violations seen, {where} (recall/precision, logged s): "
                f"{fidelity_line(fidelity[where], spec.concerns)}")  # fmt: skip
    flat = {k: float(v) for k, v in flat.items()}
    log(
        f"dynamics {arch}: held-out one-step R² {one['r2']:.4f} (persistence {one['persistence']['r2']:.4f}; "
        f"R² of the change {one['delta']['r2']:.3f}), MAE {one['mae']:.4f}, "
        f"physical R² {one['physical']['r2']:.4f}; "
        + ", ".join(f"{h}-step rollout R² {roll[str(h)].get('r2', float('nan')):.3f}" for h in hp["horizons"])
        + f"; {train_seconds:.0f} s training, {time.perf_counter() - t_start:.0f} s in all"
    )
    return StageResult(
        metrics=flat,
        params={"ensemble": K, "action": data.action},
        artifacts=[model_path, metrics_path, curve_path, fig_path],
        curves={k: [float(r[k]) for r in history] for k in ("train_loss", "val_loss", "val_accuracy")},
    )


def logged_channels(logs_path, frame: pd.DataFrame, channels) -> np.ndarray:
    """The logged ``channels`` at every row of the codes ``frame`` (matched by timestamp; NaN if absent)."""
    logs = read_clean_logs(logs_path)
    missing = [c for c in channels if c not in logs.columns]
    if missing:
        raise UserInputError(f"the reward's channels {missing} are not in the clean logs", file=logs_path)
    by_time = logs.drop_duplicates("timestamp").set_index("timestamp")[list(channels)]
    return by_time.reindex(frame["timestamp"]).to_numpy(dtype=float)


STAGE = Stage(
    name="dynamics",
    help="CNN dynamics model, improved or conventional (source §3.2, Table 2)",
    inputs={
        "codes": Input("sdae's codes.parquet"),
        "sdae": Input("sdae's model.pt (to score after decoding)"),
        "channels": CHANNEL_TABLE,
        "reward": Input("reward/spec.json (to score the violations the model sees)", optional=True),
        "logs": Input("clean/logs.parquet (the logged safety channels to score against)", optional=True),
        "checkpoint": Input("folder for the per-epoch checkpoint (resume)", scratch=True),
    },
    params=Params,
    run=run,
    threads=True,
)
