"""Actor and critics of S learners at once: stacked weights, one ``torch.baddbmm`` per layer.

A stack of ``n`` MLPs with the same sizes is a list ``[W1, b1, W2, b2, ...]``
with ``W`` of shape ``(n, in, out)`` and ``b`` of shape ``(n, 1, out)``;
network ``k`` maps ``x[k]`` (``(n, batch, in)``) through ``relu(x W + b)``. The
actor stack has ``n = S`` (one per seed), the critic stack ``n = C·S`` with
``C = 2`` twin critics (critic ``j`` of seed ``i`` at ``j·S + i``) or ``C = 1``,
so the twin critics are one fused network. Hidden ReLU, actor output tanh in
[-1, 1] (Table 4: hidden (64, 64)). All tensors of a stack are views into one
flat tensor, and so are their gradients: Adam and the soft target update are a
few ops on ``flat`` for every weight of every seed.

The gradients are backpropagated by hand (:func:`backward`, three lines per
layer; the tests check it against autograd): at these sizes autograd's
bookkeeping costs more than the arithmetic.

Each seed's initial weights come from its own generator (actor, then critic 1,
then critic 2), so they do not depend on which other seeds share the stack.
A trained actor leaves as a plain ``nn.Sequential`` state dict of one seed
(:func:`unstack_actor`), loaded and run alone with :func:`policy_network` or
:func:`policy_forward`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn


def init_mlp(sizes: Sequence[int], gen: torch.Generator) -> list[torch.Tensor]:
    """One MLP's ``[W1, b1, ...]`` (``W`` is ``(in, out)``): nn.Linear's init U(±1/√fan_in) from ``gen``."""
    out = []
    for fan_in, fan_out in zip(sizes[:-1], sizes[1:]):
        bound = 1.0 / math.sqrt(fan_in)
        out.append((torch.rand(fan_in, fan_out, generator=gen) * 2 - 1) * bound)
        out.append((torch.rand(1, fan_out, generator=gen) * 2 - 1) * bound)
    return out


def _views(flat: torch.Tensor, shapes: Sequence[torch.Size]) -> list[torch.Tensor]:
    out, start = [], 0
    for shape in shapes:
        out.append(flat[start : start + shape.numel()].view(shape))
        start += shape.numel()
    return out


class Stack:
    """Stacked MLPs: ``params`` ``[W1, b1, ...]`` are views into ``flat``, ``grads`` into ``grad``."""

    def __init__(self, flat: torch.Tensor, shapes: Sequence[torch.Size]):
        self.flat, self.shapes = flat, list(shapes)
        self.params = _views(flat, self.shapes)
        self.grad = torch.zeros_like(flat)
        self.grads = _views(self.grad, self.shapes)

    @classmethod
    def of(cls, nets: Sequence[list[torch.Tensor]]) -> Stack:
        """Stack MLPs of the same sizes (leading axis: the networks)."""
        layers = [torch.stack(layer) for layer in zip(*nets)]
        return cls(torch.cat([t.reshape(-1) for t in layers]), [t.shape for t in layers])

    def copy(self) -> Stack:
        """Target networks θ' ← θ."""
        return Stack(self.flat.clone(), self.shapes)

    def head(self, k: int) -> list[torch.Tensor]:
        """The first ``k`` networks' tensors (views; e.g. Q1 of the twin critics)."""
        return [p[:k] for p in self.params]


def forward(params: Sequence[torch.Tensor], x: torch.Tensor, tanh: bool = False, inputs=None) -> torch.Tensor:
    """The stacked MLPs on ``x`` ``(n, batch, in)``; each layer's input appended to ``inputs`` if given."""
    last = len(params) - 2
    for k in range(0, last + 2, 2):
        if inputs is not None:
            inputs.append(x)
        x = torch.baddbmm(params[k + 1], x, params[k])
        if k < last:
            x = torch.relu_(x)
    return torch.tanh_(x) if tanh else x


def backward(params, inputs, dout, grads=None, need_input: bool = False):
    """Backpropagate ``dout``, the loss gradient of the last layer's linear output, through a ReLU MLP.

    ``inputs`` are the layer inputs :func:`forward` recorded. Writes dL/dW and
    dL/db into ``grads`` (if given); returns dL/d(input) if ``need_input``.
    """
    dz = dout
    for k in range(len(params) - 2, -1, -2):
        x = inputs[k // 2]
        if grads is not None:
            torch.bmm(x.transpose(1, 2), dz, out=grads[k])  # dL/dW = xᵀ dz
            torch.sum(dz, 1, keepdim=True, out=grads[k + 1])  # dL/db = Σ_batch dz
        if k == 0 and not need_input:
            return None
        dz = torch.bmm(dz, params[k].transpose(1, 2))  # dL/dx = dz Wᵀ
        if k > 0:
            dz.mul_(x > 0)  # through the ReLU that made x
    return dz


def forward_samples(params: Sequence[torch.Tensor], obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
    """Q of M actions per state for every critic of a fused stack: ``(C·S, B, M)``.

    ``obs`` ``(S, B, d)``, ``act`` ``(S, B, M, a)``; the same numbers as
    :func:`forward` on the states repeated M times, cheaper: the first layer
    splits as ``[s, a] W1 = s W_s + a W_a``, so its state part is computed once
    per state, not per sample, and the layers run feature-major (``Wᵀ xᵀ``,
    features by rows), where the single-output last layer is one fast product.
    """
    cs, d = params[0].shape[0], obs.shape[-1]
    s, b, m, a = act.shape
    reps = cs // s
    w1 = params[0]
    obs_t = _tile(obs, reps).transpose(1, 2)  # (C·S, d, B)
    h = torch.baddbmm(params[1].transpose(1, 2), w1[:, :d].transpose(1, 2), obs_t)  # s W_s + b1: (C·S, H, B)
    h = h.unsqueeze(-1).expand(-1, -1, -1, m).reshape(cs, -1, b * m)
    act_t = _tile(act, reps).view(cs, b * m, a).transpose(1, 2)  # (C·S, a, B·M)
    h = torch.baddbmm(h, w1[:, d:].transpose(1, 2), act_t).relu_()  # + a W_a
    for k in range(2, len(params), 2):
        h = torch.baddbmm(params[k + 1].transpose(1, 2), params[k].transpose(1, 2), h)
        if k < len(params) - 2:
            h = h.relu_()
    return h.view(cs, b, m)


def critic_input(obs: torch.Tensor, act: torch.Tensor, n_critics: int) -> torch.Tensor:
    """``(C·S, B, d + a)``: each seed's (s, a) once per critic of the fused twin."""
    return _tile(torch.cat((obs, act), -1), n_critics)


def _tile(x: torch.Tensor, reps: int) -> torch.Tensor:
    """``x`` repeated ``reps`` times along its first axis (``torch.cat``: at these sizes a fifth of
    ``Tensor.repeat``'s time, the same numbers)."""
    return torch.cat([x] * reps) if reps > 1 else x


@torch.no_grad()
def soft_update(target: Stack, online: Stack, tau: float) -> None:
    """θ' ← τθ + (1 − τ)θ', every tensor of every network in one op."""
    target.flat.lerp_(online.flat, tau)


def unstack_actor(params: Sequence[torch.Tensor], i: int) -> dict[str, torch.Tensor]:
    """Seed ``i``'s actor as the state dict of ``nn.Sequential(Linear, ReLU, ..., Linear, Tanh)``."""
    sd = {}
    for layer, k in enumerate(range(0, len(params), 2)):
        sd[f"{2 * layer}.weight"] = params[k][i].T.clone(memory_format=torch.contiguous_format)
        sd[f"{2 * layer}.bias"] = params[k + 1][i, 0].clone()
    return sd


def policy_network(state_dict: dict[str, torch.Tensor]) -> nn.Sequential:
    """The actor of one seed (``TrainResult.actors[i]``) as an ``nn.Sequential``: obs → action in [-1, 1]."""
    n_layers = len(state_dict) // 2
    mods: list[nn.Module] = []
    for layer in range(n_layers):
        out_f, in_f = state_dict[f"{2 * layer}.weight"].shape
        mods += [nn.Linear(in_f, out_f), nn.ReLU() if layer < n_layers - 1 else nn.Tanh()]
    net = nn.Sequential(*mods)
    net.load_state_dict(state_dict)
    return net.eval()


def policy_forward(state_dict: dict[str, torch.Tensor], obs) -> torch.Tensor:
    """Actions in [-1, 1] of one seed's actor for ``obs`` (``(d,)`` or ``(B, d)``, array or tensor)."""
    x = torch.as_tensor(obs, dtype=torch.float32)
    n_layers = len(state_dict) // 2
    with torch.inference_mode():
        for layer in range(n_layers):
            x = nn.functional.linear(x, state_dict[f"{2 * layer}.weight"], state_dict[f"{2 * layer}.bias"])
            x = torch.relu(x) if layer < n_layers - 1 else torch.tanh(x)
    return x
