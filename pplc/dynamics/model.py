"""``DynamicsModel``: the trained ensemble as the learned environment and the agents use it.

The K members are saved and loaded one by one (``model.pt`` holds their state
dicts), but they run as one network, :class:`GroupedEnsemble`: the members'
weights stacked along a leading member axis, so a forward pass is one batched
matrix product per layer for all K members (``torch.baddbmm``) instead of K
passes of ~30 small torch operations each. The learned environment steps it
once per time step, so this is where its speed comes from.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from pplc.dynamics.network import CNNDynamics, ConvBlock, SoftPool2d, make_net, pooled_size
from pplc.io import atomic_path

FORMAT = "pplc.dynamics"
FORMAT_VERSION = 1


# --------------------------------------------------------------------------- #
# the K members as one network
# --------------------------------------------------------------------------- #
def _square(v) -> int:
    """One side of a square kernel, stride or padding (``nn.Conv2d`` keeps tuples, pooling ints)."""
    return int(v if isinstance(v, int) else v[0])


class _Conv:
    """K ``ConvBlock``s (source Fig. 6) as one im2col matrix product on (K, B, H, W, C) features.

    im2col: the zero-padded input's k × k neighbourhoods become rows of
    ``k·k·C_in`` entries (tap-major, channel-minor, the order of the stacked
    weights), so each member's convolution is one ``(B·H'·W', k·k·C_in) @
    (k·k·C_in, C_out)`` product and all K are one ``baddbmm``. The rows are
    gathered with one ``index_select`` of the input's ``C_in``-wide pixels (a
    zero pixel appended stands for the padding), from an index built once per
    batch size: a strided copy of the unfolded input, as ``F.pad`` and
    ``unfold`` give it, is several times slower at these sizes. The first
    layer's input (the window itself) is shared by the members: it enters with
    a member axis of 1 and is expanded, not copied.
    """

    def __init__(self, blocks: Sequence[ConvBlock], h: int, w: int):
        conv = blocks[0].conv
        if _square(conv.stride) != 1 or _square(conv.dilation) != 1 or conv.groups != 1:
            raise ValueError(f"the grouped ensemble runs stride-1 dense convolutions only, not {conv}")
        self.k, self.pad = _square(conv.kernel_size), _square(conv.padding)
        self.c_in, self.c_out = conv.in_channels, conv.out_channels
        self.h, self.w = h + 2 * self.pad - self.k + 1, w + 2 * self.pad - self.k + 1
        # (C_out, C_in, kh, kw) -> (kh·kw·C_in, C_out), the im2col row order
        rows = [b.conv.weight.permute(2, 3, 1, 0).reshape(-1, self.c_out) for b in blocks]
        self.weight = torch.stack(rows).contiguous()
        self.bias = torch.stack([b.conv.bias for b in blocks]).unsqueeze(1)
        self.h_in, self.w_in = h, w
        self._gather: dict[int, torch.Tensor] = {}  # batch size -> im2col index (see _index)
        self.residual = blocks[0].residual
        self.bypass = None  # identity, or the 1 × 1 projection as (K, C_in, C_out)
        if self.residual and blocks[0].bypass is not None:
            self.bypass = torch.stack([b.bypass.weight.reshape(self.c_out, self.c_in).t() for b in blocks])

    def _index(self, n: int) -> torch.Tensor:
        """Pixel of each im2col entry, (n·H'·W'·k·k,): into the n·H·W input pixels, n·H·W = the zero pad."""
        idx = self._gather.get(n)
        if idx is None:
            k, p, h, w = self.k, self.pad, self.h_in, self.w_in
            # the input row and column of each output pixel's taps: (H', 1, k, 1) and (1, W', 1, k)
            r = torch.arange(self.h).view(-1, 1, 1, 1) + torch.arange(k).view(1, 1, -1, 1) - p
            c = torch.arange(self.w).view(1, -1, 1, 1) + torch.arange(k).view(1, 1, 1, -1) - p
            inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)  # (H', W', k, k)
            pixel = torch.where(inside, r * w + c, -1)
            per_sample = torch.arange(n).view(-1, 1, 1, 1, 1) * (h * w) + pixel  # (n, H', W', k, k)
            idx = torch.where(pixel >= 0, per_sample, n * h * w).reshape(-1)
            if len(self._gather) >= 4:  # a few batch sizes at a time (the env's, the scoring chunks')
                self._gather.pop(next(iter(self._gather)))
            self._gather[n] = idx
        return idx

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        g, n = x.shape[:2]
        K, k = self.weight.shape[0], self.k
        pixels = x.reshape(g, n * self.h_in * self.w_in, self.c_in)
        pixels = torch.cat((pixels, pixels.new_zeros(g, 1, self.c_in)), 1)  # the zero pad, last
        col = pixels.index_select(1, self._index(n)).view(g, n * self.h * self.w, k * k * self.c_in)
        y = torch.baddbmm(self.bias, col.expand(K, -1, -1), self.weight).tanh_()
        y = y.view(K, n, self.h, self.w, self.c_out)
        if not self.residual:
            return y
        if self.bypass is None:
            return y.add_(x)
        if self.c_in == 1:  # a 1 × 1 projection of one channel is a per-channel scale
            return y.addcmul_(x, self.bypass.view(K, 1, 1, 1, self.c_out))
        return y.add_(torch.matmul(x.reshape(g, -1, self.c_in), self.bypass).view_as(y))


class _Pool:
    """Ceil-mode square pooling on (K, B, H, W, C): soft (eq. 9, ``improved``) or max (``conventional``).

    Soft pooling ``Σ a e^a / Σ e^a`` per region is two region sums, taken as one
    batched product with the 0/1 region matrix (H'W', HW), which handles the
    regions cut short by the edge for free. Max pooling pads the input to the
    ceil-mode extent with −inf and takes k − 1 strided maxima per axis. Both
    avoid torch's pooling and multi-axis reductions, which are far slower at
    these sizes. The exponent is shifted by each feature map's maximum, as in
    ``SoftPool2d``.
    """

    def __init__(self, pool: nn.Module, h: int, w: int):
        self.soft = isinstance(pool, SoftPool2d)
        if not self.soft and not (
            isinstance(pool, nn.MaxPool2d) and pool.ceil_mode and _square(pool.padding) == 0
        ):
            raise ValueError(f"the grouped ensemble pools softly or by ceil-mode max only, not {pool}")
        self.k, self.s = _square(pool.kernel_size), _square(pool.stride)
        self.h_in, self.w_in = h, w
        self.h, self.w = pooled_size(h, self.k, self.s), pooled_size(w, self.k, self.s)
        self.regions = torch.zeros(self.h * self.w, h * w)
        for i in range(self.h):
            for j in range(self.w):
                r = torch.arange(i * self.s, min(i * self.s + self.k, h))
                c = torch.arange(j * self.s, min(j * self.s + self.k, w))
                self.regions[i * self.w + j, (r[:, None] * w + c[None, :]).ravel()] = 1.0

    def _max(self, x: torch.Tensor) -> torch.Tensor:
        k, s = self.k, self.s
        pad_h = max(0, (self.h - 1) * s + k - self.h_in)
        pad_w = max(0, (self.w - 1) * s + k - self.w_in)
        t = F.pad(x, (0, 0, 0, pad_w, 0, pad_h), value=float("-inf"))
        rows = t[:, :, 0 : (self.h - 1) * s + 1 : s]
        for i in range(1, k):
            rows = torch.maximum(rows, t[:, :, i : i + (self.h - 1) * s + 1 : s])
        out = rows[:, :, :, 0 : (self.w - 1) * s + 1 : s]
        for j in range(1, k):
            out = torch.maximum(out, rows[:, :, :, j : j + (self.w - 1) * s + 1 : s])
        return out

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        if not self.soft:
            return self._max(x)
        g, n, h, w, c = x.shape
        both = x.new_empty(2, g, n, h, w, c)  # [0] = a e^a, [1] = e^a, one buffer for one product
        torch.sub(x, x.amax(dim=(2, 3), keepdim=True), out=both[1]).exp_()
        torch.mul(x, both[1], out=both[0])
        sums = torch.bmm(self.regions.expand(2 * g * n, -1, -1), both.view(2 * g * n, h * w, c))
        sums = sums.view(2, g, n, self.h, self.w, c)
        return sums[0] / sums[1]


class GroupedEnsemble:
    """K ``CNNDynamics`` members (equal hyper-parameters) as one network; equal to them within rounding.

    ``GroupedEnsemble(nets)(x, a)`` with the normalised window ``x`` (B, W, D)
    and action ``a`` (B,) returns every member's normalised Δ, (K, B, D), as
    ``torch.stack([net(x, a) for net in nets])`` does. Features run in a
    (K, B, H, W, C) layout (channels last, one slab per member); the head is
    two ``baddbmm``, the first with its weight's rows reordered from the
    members' (C, H, W) flattening to this (H, W, C) one. Built once from the
    members' weights (a snapshot: rebuild it after changing them); inference
    only, no gradients.
    """

    def __init__(self, nets: Sequence[CNNDynamics], window: int, code_dim: int):
        nets = list(nets)
        self.ensemble_size = len(nets)
        h, w = int(window), int(code_dim)
        self.layers: list = []
        with torch.no_grad():
            for mods in zip(*(net.features for net in nets)):
                layer = _Conv(mods, h, w) if isinstance(mods[0], ConvBlock) else _Pool(mods[0], h, w)
                self.layers.append(layer)
                h, w = layer.h, layer.w
            first, last = [net.head[0] for net in nets], [net.head[2] for net in nets]
            nf = nets[0].n_features
            c = nf // (h * w)
            feat = [
                lin.weight[:, :nf].reshape(-1, c, h * w).permute(2, 1, 0).reshape(nf, -1) for lin in first
            ]
            # (K, features, hidden), (K, 1, hidden) for the action input, (K, 1, hidden) bias
            self.head_weight = torch.stack(feat).contiguous()
            self.head_action = torch.stack([lin.weight[:, nf] for lin in first]).unsqueeze(1)
            self.head_bias = torch.stack([lin.bias for lin in first]).unsqueeze(1)
            # (K, hidden, D), (K, 1, D)
            self.out_weight = torch.stack([lin.weight.t() for lin in last]).contiguous()
            self.out_bias = torch.stack([lin.bias for lin in last]).unsqueeze(1)

    def __call__(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        n = x.shape[0]
        f = x.reshape(1, n, x.shape[1], x.shape[2], 1)  # one shared input channel
        for layer in self.layers:
            f = layer(f)
        f = f.reshape(self.ensemble_size, n, -1)
        z = torch.baddbmm(self.head_bias, f, self.head_weight).addcmul_(a.view(1, n, 1), self.head_action)
        return torch.baddbmm(self.out_bias, z.tanh_(), self.out_weight)


# --------------------------------------------------------------------------- #
# the model
# --------------------------------------------------------------------------- #
class DynamicsModel:
    """An ensemble of K CNN state-transition models with their normalisation.

    ``predict(history, action)`` takes windows of raw codes ``(B, window, code_dim)``
    (rows t-window+1 … t, oldest first) and the swing-speed setpoint at t in m/min
    ``(B,)`` and returns the ensemble mean and standard deviation (over the
    members, ddof 1; zeros for K = 1) of the code at t+1, each ``(B, code_dim)``.
    Each member predicts the normalised change, ``ŝ_{t+1} = s_t + Δ̂ σ_Δ + μ_Δ``.

    Attributes: ``window``, ``code_dim``, ``action`` (column name),
    ``action_low`` / ``action_high`` (the training data's range; the model was
    trained on nothing outside it and does not clip), ``arch``, ``ensemble_size``.
    Not thread-safe to share across torch thread settings; inference runs under
    ``torch.inference_mode`` with whatever threads the caller has set.

    ``nets`` are the members one by one (they are what ``save`` writes);
    inference runs them as one :class:`GroupedEnsemble` built here from them.
    """

    def __init__(self, nets: Sequence[CNNDynamics], stats: dict, meta: dict):
        if not nets:
            raise ValueError("a DynamicsModel needs at least one network")
        self.nets = [net.eval() for net in nets]
        self.stats = {k: np.asarray(v, dtype=np.float64) for k, v in stats.items()}
        self.meta = json.loads(json.dumps(meta))
        self.arch = self.meta["arch"]
        self.window = int(self.meta["window"])
        self.code_dim = int(self.meta["code_dim"])
        self.action = self.meta.get("action")
        self.code_columns = list(self.meta.get("code_columns", [f"code_{i}" for i in range(self.code_dim)]))
        self.action_low = float(self.meta["action_low"])
        self.action_high = float(self.meta["action_high"])
        self.residual_std = np.asarray(
            self.meta.get("residual_std", np.zeros(self.code_dim)), dtype=np.float64
        )
        self._t = {k: torch.as_tensor(v, dtype=torch.float32) for k, v in self.stats.items()}
        self.grouped = GroupedEnsemble(self.nets, self.window, self.code_dim)

    @property
    def ensemble_size(self) -> int:
        return len(self.nets)

    def __repr__(self) -> str:
        return (
            f"DynamicsModel(arch={self.arch!r}, K={self.ensemble_size}, window={self.window}, "
            f"code_dim={self.code_dim}, action in [{self.action_low:g}, {self.action_high:g}])"
        )

    # ---- inference -------------------------------------------------------------
    def members_torch(self, history: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """(K, B, D) next codes from float32 tensors (history (B, W, D), action (B,)); no checks.

        One forward of the :class:`GroupedEnsemble`; call it under ``torch.inference_mode``.
        """
        t = self._t
        x = (history - t["code_mean"]) / t["code_std"]
        a = (action - t["action_mean"]) / t["action_std"]
        return torch.addcmul(t["delta_mean"], self.grouped(x, a), t["delta_std"]).add_(history[:, -1, :])

    def members_torch_sequential(self, history: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """``members_torch`` computed member by member with the ``nets`` (the reference; slower)."""
        t = self._t
        x = (history - t["code_mean"]) / t["code_std"]
        a = (action - t["action_mean"]) / t["action_std"]
        last = history[:, -1, :]
        return torch.stack([last + net(x, a) * t["delta_std"] + t["delta_mean"] for net in self.nets])

    def _check(self, history, action):
        h = np.asarray(history, dtype=np.float32)
        single = h.ndim == 2
        if single:
            h = h[None]
        if h.ndim != 3 or h.shape[1:] != (self.window, self.code_dim):
            raise ValueError(
                f"history must be (B, {self.window}, {self.code_dim}) codes, got shape {np.shape(history)}"
            )
        a = np.asarray(action, dtype=np.float32).reshape(-1)
        if a.size == 1 and h.shape[0] > 1:
            a = np.full(h.shape[0], a[0], dtype=np.float32)
        if a.shape[0] != h.shape[0]:
            raise ValueError(f"{h.shape[0]} histories but {a.shape[0]} actions")
        if not (np.all(np.isfinite(h)) and np.all(np.isfinite(a))):
            raise ValueError("history or action holds NaN or infinite values")
        return torch.from_numpy(h), torch.from_numpy(a), single

    def predict_members(self, history, action) -> np.ndarray:
        """Every member's prediction of the code at t+1: (K, B, code_dim)."""
        h, a, single = self._check(history, action)
        with torch.inference_mode():
            out = self.members_torch(h, a).double().numpy()
        return out[:, 0] if single else out

    def predict(self, history, action, with_residual: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Ensemble mean and std of the code at t+1, each (B, code_dim); (code_dim,) for one history.

        ``std`` is the members' spread (epistemic: where the members disagree).
        ``with_residual=True`` adds, in quadrature, ``residual_std``: the RMS error
        of the ensemble mean on training windows per code element (what the model cannot
        predict at all, mostly measurement noise), for a stochastic environment.
        """
        h, a, single = self._check(history, action)
        with torch.inference_mode():
            m = self.members_torch(h, a)
            mean = m.mean(0)
            std = m.std(0) if m.shape[0] > 1 else torch.zeros_like(mean)
        mean, std = mean.double().numpy(), std.double().numpy()
        if with_residual:
            std = np.sqrt(std**2 + self.residual_std**2)
        return (mean[0], std[0]) if single else (mean, std)

    def rollout(self, history, actions) -> tuple[np.ndarray, np.ndarray]:
        """Open loop: the ensemble mean fed back for ``H`` steps.

        ``history`` (B, window, code_dim), ``actions`` (B, H) in m/min (the actions
        at t, t+1, …) → predicted codes at t+1 … t+H and the members' spread at
        each step (given the fed-back history), each (B, H, code_dim).
        """
        n = 1 if np.ndim(history) == 2 else len(history)
        h, _, _ = self._check(history, np.zeros(n))
        acts = torch.as_tensor(np.asarray(actions, dtype=np.float32).reshape(n, -1))
        means, stds = [], []
        with torch.inference_mode():
            for k in range(acts.shape[1]):
                m = self.members_torch(h, acts[:, k])
                mean = m.mean(0)
                means.append(mean)
                stds.append(m.std(0) if m.shape[0] > 1 else torch.zeros_like(mean))
                h = torch.cat([h[:, 1:], mean[:, None, :]], dim=1)
        return torch.stack(means, 1).double().numpy(), torch.stack(stds, 1).double().numpy()

    # ---- persistence -----------------------------------------------------------
    def to_dict(self) -> dict:
        """Tensors and plain containers only (``torch.load(..., weights_only=True)`` reads it)."""
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "meta": json.loads(json.dumps(self.meta)),
            "stats": {k: torch.from_numpy(v.copy()) for k, v in self.stats.items()},
            "members": [{k: v.detach().clone() for k, v in net.state_dict().items()} for net in self.nets],
        }

    def save(self, path) -> Path:
        """Write ``to_dict()`` atomically (temporary file + rename)."""
        path = Path(path)
        with atomic_path(path) as tmp:
            torch.save(self.to_dict(), tmp)
        return path

    @classmethod
    def from_dict(cls, d: dict) -> DynamicsModel:
        if d.get("format") != FORMAT:
            raise ValueError(f"not a dynamics model file (format {d.get('format')!r})")
        meta = d["meta"]
        nets = []
        for sd in d["members"]:
            net = make_net(meta["arch"], meta["window"], meta["code_dim"], meta["hparams"])
            net.load_state_dict(sd)
            nets.append(net)
        return cls(nets, {k: v.numpy() for k, v in d["stats"].items()}, meta)

    @classmethod
    def load(cls, path) -> DynamicsModel:
        return cls.from_dict(torch.load(path, map_location="cpu", weights_only=True))
