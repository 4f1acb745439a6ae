"""Training: the K members in one batched pass per step, Adam (eq. 10) or plain SGD, per-epoch checkpoints.

Each member keeps what it had when the members trained one after another
(``_Member``): its seeded initial weights, its own batch-order generator, its
own optimiser, the shared cosine schedule. Only the arithmetic is batched: at
every step member k's mini-batch ``x[perm_k[i:i+B]]`` goes through
:class:`_Grouped`, all K nets as one network over their own parameters
(channels-last features ``(B, H, W, K·C)``, one ``conv2d`` with ``groups=K``
per layer, one soft pooling with a closed-form backward, :class:`_SoftPool`,
the head as batched matrix products), and the loss is the *sum* of the
members' mean losses, so each member's gradient is its own. The result equals
K sequential trainings up to floating-point summation order
(``tests/test_dynamics_batched.py``); the members stay ordinary ``CNNDynamics``
throughout, so the checkpoint and ``model.pt`` hold them as before.

The work per step is mostly memory-bound passes over the first block's
activations (B·K × window × code_dim × 64), not per-call overhead: batching alone gains
little; the speed comes from fewer and cheaper passes (the pooling's
closed-form backward, no two-axis reductions, its largest buffer reused).
"""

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
from pplc.dynamics.network import ConvBlock, SoftPool2d, check_arch, make_net, pooled_size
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


def accuracy(pred: np.ndarray, true: np.ndarray, code_std: np.ndarray, tol: float) -> float:
    """Share of rows whose every code element is within ``tol`` training stds of the truth."""
    return float(np.mean(np.all(np.abs(pred - true) <= tol * code_std, axis=1)))


def _region_sums(v: torch.Tensor) -> torch.Tensor:
    """(..., H', k, W', k, C) → (..., H', W', C) by adding strided slices (a two-axis ``sum``: ~8× slower)."""
    rows = v[..., 0, :, :, :]
    for i in range(1, v.shape[-4]):
        rows = rows + v[..., i, :, :, :]
    out = rows[..., 0, :]
    for j in range(1, v.shape[-2]):
        out = out + rows[..., j, :]
    return out


class _SoftPool(torch.autograd.Function):
    """Soft pooling, eq. 9, of channels-last features (B, H, W, C): k × k regions, stride k, ceil mode.

    ``SoftPool2d``'s ``Σ a e^a / Σ e^a`` per region (the exponent shifted by
    each feature map's maximum, as there). Both sums come from ``buf`` (2, B,
    H'k, W'k, C) holding ``e^a`` and ``a e^a`` inside a zero margin, which adds
    nothing to either sum, so a region cut short by the edge pools only what it
    has. The caller keeps ``buf`` from step to step (its margin stays zero),
    which spares a fresh allocation of the largest activation per step; reusing
    it while an older graph still needs it fails that graph's backward
    (autograd's version check). The backward is the closed form ``∂y/∂a_i =
    e_i (1 + a_i − y) / Σe``, i.e. ``e (c − c y) + (a e) c`` with ``c = g / Σe``
    of the region: two passes where autograd through two average poolings
    makes many.
    """

    @staticmethod
    def forward(ctx, a: torch.Tensor, k: int, buf: torch.Tensor) -> torch.Tensor:
        n, h, w, c = a.shape
        e, ae = buf[0, :, :h, :w], buf[1, :, :h, :w]
        torch.sub(a, a.flatten(1, 2).amax(1)[:, None, None], out=e).exp_()
        torch.mul(a, e, out=ae)
        sums = _region_sums(buf.view(2, n, buf.shape[2] // k, k, buf.shape[3] // k, k, c))
        y = sums[1] / sums[0]
        ctx.save_for_backward(buf, sums[0], y)
        ctx.size = (h, w, k)
        return y

    @staticmethod
    def backward(ctx, g: torch.Tensor):
        buf, sum_e, y = ctx.saved_tensors
        (h, w, k), (n, ho, wo, c) = ctx.size, y.shape
        cg = (g / sum_e)[:, :, None, :, None]
        e, ae = buf.view(2, n, ho, k, wo, k, c)
        grad = torch.mul(e, cg - cg * y[:, :, None, :, None]).addcmul_(ae, cg)
        return grad.view(n, ho * k, wo * k, c)[:, :h, :w], None, None


class _Grouped:
    """K ``CNNDynamics`` (equal hyper-parameters) as one differentiable network over their own weights.

    ``_Grouped(nets)(x, a)`` with windows ``x`` (K, B, W, D), member k's in
    ``x[k]``, and actions ``a`` (K, B) returns ``torch.stack([net(x[k], a[k]) for
    k, net in enumerate(nets)])`` up to rounding, with the gradients landing in
    each net's own parameters (concatenated per call: cheap next to the
    activations). Features are channels-last (B, H, W, K·C), member k's
    channels the k-th block, so each convolution (and bypass projection) is one
    ``conv2d`` with ``groups=K``; max pooling (``conventional``) is the net's
    own module, per channel.
    """

    def __init__(self, nets):
        self.nets = list(nets)
        self._buffers: dict[tuple, torch.Tensor] = {}

    def _pool_buffer(self, i: int, h: torch.Tensor, k: int) -> torch.Tensor:
        """Layer ``i``'s zero-margined soft-pooling buffer for features ``h``: kept per batch size in
        training, fresh in inference (an inference tensor could not serve a later backward)."""
        n, hh, ww, c = h.shape
        shape = (2, n, pooled_size(hh, k, k) * k, pooled_size(ww, k, k) * k, c)
        if not torch.is_grad_enabled():
            return h.new_zeros(shape)
        if (i, n) not in self._buffers:
            self._buffers[i, n] = h.new_zeros(shape)
        return self._buffers[i, n]

    def _block(self, i: int, h: torch.Tensor) -> torch.Tensor:
        """``ConvBlock`` i of every member: ``B(x) + tanh(conv(x))`` (Fig. 6), or ``tanh(conv(x))``."""
        blocks = [net.features[i] for net in self.nets]
        K, conv, x = len(blocks), blocks[0].conv, h.permute(0, 3, 1, 2)  # the NCHW view of channels-last
        weight = torch.cat([b.conv.weight for b in blocks])
        bias = torch.cat([b.conv.bias for b in blocks])
        y = F.conv2d(x, weight, bias, padding=conv.padding, groups=K).tanh_().permute(0, 2, 3, 1)
        if not blocks[0].residual:
            return y.contiguous()
        if blocks[0].bypass is None:
            return y + h
        bypass = torch.cat([b.bypass.weight for b in blocks])
        if conv.in_channels == 1:  # projecting one channel is scaling it: no convolution, no copy
            c = conv.out_channels
            return torch.addcmul(y.view(*y.shape[:3], K, c), h.unsqueeze(-1), bypass.view(K, c)).flatten(3)
        return y + F.conv2d(x, bypass, groups=K).permute(0, 2, 3, 1)

    def __call__(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        K, n = x.shape[:2]
        h = x.permute(1, 2, 3, 0).contiguous()  # (B, W, D, K): one input channel per member
        for i, mod in enumerate(self.nets[0].features):
            if isinstance(mod, ConvBlock):
                h = self._block(i, h)
            elif isinstance(mod, SoftPool2d):
                if mod.stride != mod.kernel_size:
                    raise ValueError(f"the batched training pools with stride = kernel only, not {mod}")
                h = _SoftPool.apply(h, mod.kernel_size, self._pool_buffer(i, h, mod.kernel_size))
            else:
                h = mod(h.permute(0, 3, 1, 2)).permute(0, 2, 3, 1).contiguous()
        ho, wo = h.shape[1:3]
        f = h.view(n, ho, wo, K, -1).permute(3, 0, 4, 1, 2).reshape(K, n, -1)  # each net's (C, H, W) order
        f = torch.cat([f, a.unsqueeze(-1)], dim=-1)
        z = self._linear(0, f).tanh()
        return self._linear(2, z)

    def _linear(self, i: int, f: torch.Tensor) -> torch.Tensor:
        """Head layer ``i`` of every member on its own rows: (K, B, in) → (K, B, out)."""
        layers = [net.head[i] for net in self.nets]
        weight, bias = torch.stack([m.weight for m in layers]), torch.stack([m.bias for m in layers])
        return torch.baddbmm(bias.unsqueeze(1), f, weight.mT)

    def predict(self, x: torch.Tensor, a: torch.Tensor, bs: int = 256) -> torch.Tensor:
        """Every member on the same windows (B, W, D), (B,) → (K, B, D), in chunks, no gradients."""
        K = len(self.nets)
        with torch.inference_mode():
            return torch.cat(
                [
                    self(x[None, i : i + bs].expand(K, -1, -1, -1), a[None, i : i + bs].expand(K, -1))
                    for i in range(0, len(x), bs)
                ],
                dim=1,
            )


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

    def set_lr(self, factor: float) -> None:
        for g in self.opt.param_groups:
            g["lr"] = self.base_lr * factor

    def diverged(self, loss: torch.Tensor) -> FloatingPointError:
        name = "sgd_lr" if isinstance(self.opt, torch.optim.SGD) else "lr"
        return FloatingPointError(f"training diverged (loss {loss.item()}); lower {name}")


def _train_epoch(members, net: _Grouped, x, a, y, batch_size: int, step0: int, total: int) -> np.ndarray:
    """One pass of every member in its own fresh random order; each member's mean training loss.

    The loss (MSE of the normalised Δ) is the *sum* of the members' mean
    losses, so each member's gradient is that of its own loss alone.
    """
    n = x.shape[0]
    perms = torch.stack([torch.randperm(n, generator=m.gen) for m in members])
    loss_sum = torch.zeros(len(members), dtype=torch.float64)
    for step, i in enumerate(range(0, n, batch_size), start=step0):
        idx = perms[:, i : i + batch_size]
        for m in members:
            m.set_lr(lr_factor(step, total))
        losses = (net(x[idx], a[idx]) - y[idx]).square().mean((1, 2))
        for m, loss in zip(members, losses):
            if not torch.isfinite(loss):
                raise m.diverged(loss)
            m.opt.zero_grad(set_to_none=True)
        losses.sum().backward()
        for m in members:
            m.opt.step()
        loss_sum += losses.detach().double() * idx.shape[1]
    return (loss_sum / n).numpy()


#: In the key of a checkpoint: one of the earlier, sequential training is not resumed (it would match
#: an uninterrupted run only within rounding).
_SCHEME = "batched-1"


def _fingerprint(arch, hp, seed, data: WindowData) -> str:
    """What a checkpoint must match: scheme, data, training parameters, seed (not the rollout settings)."""
    hp = {k: v for k, v in hp.items() if k not in ("rollout_starts", "horizons")}
    h = hashlib.sha256(
        json.dumps([_SCHEME, arch, hp, int(seed), data.window, data.code_columns], sort_keys=True).encode()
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

    All K members train in one batched pass per step (module docstring), so
    each epoch has an ensemble score as well. The held-out windows are only
    *monitored* (``val_loss``, ``val_accuracy``): nothing is chosen by them.
    ``checkpoint`` (a path): written after every epoch; when it exists and
    matches data, parameters, seed and scheme, training resumes after its last epoch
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
                log(f"dynamics {arch}: ignoring {ckpt.name}: other data, parameters, seed or training scheme")
        t0 = time.perf_counter() - elapsed0
        net = _Grouped([m.net for m in members])
        for epoch in range(start + 1, epochs + 1):
            step0 = (epoch - 1) * steps_per_epoch
            losses = _train_epoch(members, net, x_tr, a_tr, y_tr, bs, step0, total)
            row = {"epoch": epoch, "train_loss": float(np.mean(losses))}
            if has_val:
                outs = net.predict(x_te, a_te)
                vlosses = [float(F.mse_loss(out, y_te)) for out in outs]
                vaccs = [accuracy(to_codes(out), true_te, st["code_std"], tol) for out in outs]
                ens = outs.mean(0)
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
        del net  # its pooling buffers, before the evaluation below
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
    # what the ensemble mean still misses on (up to 5,000 evenly spaced) training windows, per code element
    ends = data.train[np.unique(np.linspace(0, len(data.train) - 1, 5000).round().astype(int))]
    with torch_session(seed, threads):
        mean, _ = model.predict(data.histories(ends), data.actions[ends])
    model.residual_std = np.sqrt(np.mean((mean - data.codes[ends + 1]) ** 2, axis=0))
    model.meta["residual_std"] = model.residual_std.tolist()
    return model, history
