"""Training: K members in lock-step, Adam (eq. 10) or plain SGD, per-epoch checkpoints."""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import torch
import torch.nn.functional as F

from pplc import params as P
from pplc.dynamics.data import WindowData
from pplc.dynamics.model import DynamicsModel
from pplc.dynamics.network import check_arch, make_net
from pplc.dynamics.params import HYPER_PARAMETERS, Params
from pplc.io import atomic_path
from pplc.seeding import torch_session


def defaults(arch: str) -> dict:
    """The default hyper-parameters of ``arch`` (a fresh dict; the conventional model is one member)."""
    return resolve_params(arch, {})


def resolve_params(arch: str, params: dict | Params | None) -> dict:
    """The hyper-parameters of ``arch`` as a plain dict (:data:`HYPER_PARAMETERS`).

    ``params`` is a :class:`Params` or a mapping of some of its keys (checked:
    an unknown key or a bad value is a :class:`~pplc.io.UserInputError`). The
    conventional baseline is always a single model (``ensemble`` = 1).
    """
    check_arch(arch)
    if not isinstance(params, Params):
        params = P.parse(Params, dict(params or {}), "dynamics")
    hp = {k: v for k, v in P.as_dict(params).items() if k in HYPER_PARAMETERS}
    if arch == "conventional":
        hp["ensemble"] = 1
    return hp


def member_seeds(seed: int, k: int) -> list[int]:
    """K independent member seeds from the stage seed (``numpy.random.SeedSequence``)."""
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(int(seed)).spawn(int(k))]


def lr_factor(step: int, total: int) -> float:
    """Cosine decay of the step size from 1 to 0.05 of its base over the training steps."""
    return 0.05 + 0.95 * 0.5 * (1.0 + math.cos(math.pi * min(step, total) / max(1, total)))


def forward_batched(net, x: torch.Tensor, a: torch.Tensor, bs: int = 8192) -> torch.Tensor:
    with torch.inference_mode():
        return torch.cat([net(x[i : i + bs], a[i : i + bs]) for i in range(0, len(x), bs)])


def accuracy(pred: np.ndarray, true: np.ndarray, code_std: np.ndarray, tol: float) -> float:
    """Share of rows whose every code is within ``tol`` training stds of the truth."""
    return float(np.mean(np.all(np.abs(pred - true) <= tol * code_std, axis=1)))


class _Member:
    """One ensemble member under training: its net, optimiser and batch-order generator."""

    def __init__(self, arch: str, window: int, code_dim: int, hp: dict, seed: int):
        torch.manual_seed(seed)
        self.net = make_net(arch, window, code_dim, hp)
        self.gen = torch.Generator().manual_seed(seed)
        if arch == "improved":  # eq. 10
            self.opt = torch.optim.Adam(self.net.parameters(), lr=hp["lr"], weight_decay=hp["weight_decay"])
        else:
            self.opt = torch.optim.SGD(
                self.net.parameters(),
                lr=hp["sgd_lr"],
                momentum=hp["sgd_momentum"],
                weight_decay=hp["weight_decay"],
            )
        self.base_lr = self.opt.param_groups[0]["lr"]

    def state(self) -> dict:
        return {"net": self.net.state_dict(), "opt": self.opt.state_dict(), "gen": self.gen.get_state()}

    def restore(self, d: dict) -> None:
        self.net.load_state_dict(d["net"])
        self.opt.load_state_dict(d["opt"])
        self.gen.set_state(d["gen"])

    def train_epoch(self, x, a, y, batch_size: int, step0: int, total: int) -> float:
        """One pass in a fresh random order; the mean training loss (MSE of the normalised Δ)."""
        self.net.train()
        n = x.shape[0]
        perm = torch.randperm(n, generator=self.gen)
        loss_sum, step = 0.0, step0
        for i in range(0, n, batch_size):
            idx = perm[i : i + batch_size]
            for g in self.opt.param_groups:
                g["lr"] = self.base_lr * lr_factor(step, total)
            loss = F.mse_loss(self.net(x[idx], a[idx]), y[idx])
            if not torch.isfinite(loss):
                name = "sgd_lr" if isinstance(self.opt, torch.optim.SGD) else "lr"
                raise FloatingPointError(f"training diverged (loss {loss.item()}); lower {name}")
            self.opt.zero_grad(set_to_none=True)
            loss.backward()
            self.opt.step()
            loss_sum += loss.item() * len(idx)
            step += 1
        self.net.eval()
        return loss_sum / n


def _fingerprint(arch, hp, seed, data: WindowData) -> str:
    """What a checkpoint must match: data, training parameters, seed (not the rollout settings)."""
    hp = {k: v for k, v in hp.items() if k not in ("rollout_starts", "horizons")}
    h = hashlib.sha256(
        json.dumps([arch, hp, int(seed), data.window, data.code_columns], sort_keys=True).encode()
    )
    for a in (data.codes, data.actions, data.train, data.test):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def fit_dynamics(
    data: WindowData | pd.DataFrame,
    arch: str = "improved",
    params: dict | None = None,
    seed: int = 0,
    threads: int = 1,
    log: Callable[[str], None] | None = None,
    checkpoint=None,
    window: int = 7,
) -> tuple[DynamicsModel, list[dict]]:
    """Train ``arch`` on the training windows of ``data``; return the model and one history row per epoch.

    All K members train in lock-step (epoch e of every member, then epoch e+1),
    so each epoch has an ensemble score as well. The held-out windows are only
    *monitored* (``val_loss``, ``val_accuracy``): nothing is chosen by them.
    ``checkpoint`` (a path): written after every epoch; when it exists and
    matches data, parameters and seed, training resumes after its last epoch
    (bit-identical to an uninterrupted run). It is left in place; the caller
    removes it when done.
    """
    check_arch(arch)
    hp = resolve_params(arch, params)
    if not isinstance(data, WindowData):
        data = WindowData(data, window=window, log=log)
    K, D, W = hp["ensemble"], data.code_dim, data.window
    x_tr, a_tr, y_tr = data.tensors(data.train)
    has_val = len(data.test) > 0
    if has_val:
        x_te, a_te, y_te = data.tensors(data.test)
        last_te, true_te = data.codes[data.test], data.codes[data.test + 1]
    st, tol = data.stats, hp["accuracy_tolerance"]

    def to_codes(out: torch.Tensor) -> np.ndarray:
        return last_te + out.double().numpy() * st["delta_std"] + st["delta_mean"]

    seeds = member_seeds(seed, K)
    epochs, bs = hp["epochs"], hp["batch_size"]
    steps_per_epoch = math.ceil(len(data.train) / bs)
    total = epochs * steps_per_epoch
    key = _fingerprint(arch, hp, seed, data)
    history: list[dict] = []
    with torch_session(seed, threads):
        members = [_Member(arch, W, D, hp, s) for s in seeds]
        start, elapsed0 = 0, 0.0
        ckpt = Path(checkpoint) if checkpoint is not None else None
        if ckpt is not None and ckpt.exists():
            ck = torch.load(ckpt, map_location="cpu", weights_only=True)
            if ck.get("key") == key and len(ck["members"]) == K:
                for m, d in zip(members, ck["members"]):
                    m.restore(d)
                start, history, elapsed0 = int(ck["epoch"]), list(ck["history"]), float(ck["elapsed"])
                if log is not None:
                    log(f"dynamics {arch}: resuming from {ckpt.name} after epoch {start}")
            elif log is not None:
                log(f"dynamics {arch}: ignoring {ckpt.name}: other data, parameters or seed")
        t0 = time.perf_counter() - elapsed0
        for epoch in range(start + 1, epochs + 1):
            losses, vlosses, vaccs, outs = [], [], [], []
            for m in members:
                losses.append(m.train_epoch(x_tr, a_tr, y_tr, bs, (epoch - 1) * steps_per_epoch, total))
                if has_val:
                    out = forward_batched(m.net, x_te, a_te)
                    outs.append(out)
                    vlosses.append(float(F.mse_loss(out, y_te)))
                    vaccs.append(accuracy(to_codes(out), true_te, st["code_std"], tol))
            row = {"epoch": epoch, "train_loss": float(np.mean(losses))}
            if has_val:
                ens = torch.stack(outs).mean(0)
                row.update(
                    val_loss=float(np.mean(vlosses)),
                    val_accuracy=float(np.mean(vaccs)),
                    ensemble_val_loss=float(F.mse_loss(ens, y_te)),
                    ensemble_val_accuracy=accuracy(to_codes(ens), true_te, st["code_std"], tol),
                )
            else:
                row.update(val_loss=math.nan, val_accuracy=math.nan, ensemble_val_loss=math.nan)
                row["ensemble_val_accuracy"] = math.nan
            row["seconds"] = time.perf_counter() - t0
            history.append(row)
            if ckpt is not None:
                state = {
                    "key": key,
                    "epoch": epoch,
                    "history": history,
                    "elapsed": row["seconds"],
                    "members": [m.state() for m in members],
                }
                with atomic_path(ckpt) as tmp:
                    torch.save(state, tmp)
            if log is not None:
                ens_txt = f" (ensemble {row['ensemble_val_loss']:.4f}, {row['ensemble_val_accuracy']:.3f})"
                log(
                    f"dynamics {arch} epoch {epoch}/{epochs}: train_loss {row['train_loss']:.4f} "
                    f"val_loss {row['val_loss']:.4f} val_accuracy {row['val_accuracy']:.3f}"
                    + (ens_txt if K > 1 else "")
                    + f" [{row['seconds']:.0f} s]"
                )
    low, high = data.action_range
    meta = {
        "arch": arch,
        "window": W,
        "code_dim": D,
        "code_columns": list(data.code_columns),
        "action": data.action,
        "action_low": low,
        "action_high": high,
        "hparams": hp,
        "seed": int(seed),
        "member_seeds": seeds,
        "target": "delta",
        "train_seconds": history[-1]["seconds"] if history else 0.0,
    }
    model = DynamicsModel([m.net for m in members], data.stats, meta)
    # what the ensemble mean still misses on (up to 5,000 evenly spaced) training windows, per code
    ends = data.train[np.unique(np.linspace(0, len(data.train) - 1, 5000).round().astype(int))]
    with torch_session(seed, threads):
        mean, _ = model.predict(data.histories(ends), data.actions[ends])
    model.residual_std = np.sqrt(np.mean((mean - data.codes[ends + 1]) ** 2, axis=0))
    model.meta["residual_std"] = model.residual_std.tolist()
    return model, history
