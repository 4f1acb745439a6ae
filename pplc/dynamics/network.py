"""The CNN state-transition networks: improved (source Fig. 6, eq. 9) and conventional."""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn

ARCHS = ("improved", "conventional")


def check_arch(arch: str) -> None:
    if arch not in ARCHS:
        raise ValueError(f"unknown dynamics architecture {arch!r}; known: {list(ARCHS)}")


def pooled_size(n: int, k: int, s: int) -> int:
    """Output length of a ceil-mode pooling (PyTorch's rule: the last region starts inside)."""
    if k <= 1 and s <= 1:
        return n
    out = math.ceil((n - k) / s) + 1 if n >= k else 1
    if (out - 1) * s >= n:
        out -= 1
    return out


class SoftPool2d(nn.Module):
    """Soft pooling, eq. 9: ``y = Σ_{i∈R} softmax(a_R)_i · a_i`` over each region ``R``.

    Square regions of ``kernel_size`` with ``stride`` (default: the kernel), ceil
    mode as ``nn.MaxPool2d(..., ceil_mode=True)``: a region cut short by the edge
    pools only the entries it has. Computed as ``Σ a e^a / Σ e^a`` with two
    average poolings (the region sizes cancel); the exponent is shifted by the
    (gradient-free) maximum of each feature map, which the ratio does not feel.
    """

    def __init__(self, kernel_size: int = 2, stride: int | None = None):
        super().__init__()
        self.kernel_size = int(kernel_size)
        self.stride = int(stride or kernel_size)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        e = torch.exp(x - x.detach().amax(dim=(-2, -1), keepdim=True))
        k, s = self.kernel_size, self.stride
        return F.avg_pool2d(x * e, k, s, ceil_mode=True) / F.avg_pool2d(e, k, s, ceil_mode=True)

    def extra_repr(self) -> str:
        return f"kernel_size={self.kernel_size}, stride={self.stride}"


class ConvBlock(nn.Module):
    """One convolution layer ``tanh(conv(x))``, plus the bypass ``B(x)`` when residual (Fig. 6).

    ``y = B(x) + tanh(conv(x))``; ``B`` is the identity when the widths match and a
    1 × 1 convolution (a projection) where they change. Without the bypass
    (``residual=False``, the conventional CNN) ``y = tanh(conv(x))``.
    """

    def __init__(self, c_in: int, c_out: int, kernel: int = 3, residual: bool = True):
        super().__init__()
        self.residual = bool(residual)
        self.conv = nn.Conv2d(c_in, c_out, kernel, padding=kernel // 2)
        self.bypass = nn.Conv2d(c_in, c_out, 1, bias=False) if self.residual and c_in != c_out else None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = torch.tanh(self.conv(x))
        if not self.residual:
            return h
        return (x if self.bypass is None else self.bypass(x)) + h


class CNNDynamics(nn.Module):
    """(normalised window (B, W, D), normalised action (B,)) → normalised Δcode (B, D).

    The window is a one-channel W × D image (rows = time steps, columns = the code's elements,
    source Fig. 5). Per width in ``channels``: a ``ConvBlock`` and a pooling of
    ``pool`` × ``pool`` with stride ``pool`` (soft pooling for ``improved``, max
    pooling for ``conventional``). The flattened features and the action, as one
    more input, feed a fully connected head ``Linear → tanh → Linear``.
    """

    def __init__(
        self,
        window: int = 7,
        code_dim: int = 7,
        arch: str = "improved",
        channels: Sequence[int] = (64, 64),
        kernel: int = 3,
        pool: int = 2,
        hidden: int = 128,
    ):
        super().__init__()
        check_arch(arch)
        improved = arch == "improved"
        layers: list[nn.Module] = []
        c_in, h, w = 1, int(window), int(code_dim)
        for c in channels:
            layers.append(ConvBlock(c_in, int(c), int(kernel), residual=improved))
            if pool > 1:
                layers.append(SoftPool2d(pool) if improved else nn.MaxPool2d(pool, ceil_mode=True))
                h, w = pooled_size(h, pool, pool), pooled_size(w, pool, pool)
            c_in = int(c)
        self.features = nn.Sequential(*layers)
        self.n_features = c_in * h * w
        self.head = nn.Sequential(
            nn.Linear(self.n_features + 1, int(hidden)), nn.Tanh(), nn.Linear(int(hidden), int(code_dim))
        )

    def forward(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        f = self.features(x.unsqueeze(1)).flatten(1)
        return self.head(torch.cat([f, a.reshape(-1, 1)], dim=1))


def make_net(arch: str, window: int, code_dim: int, hp: dict) -> CNNDynamics:
    """A network from the hyper-parameter dict (``channels``, ``kernel``, ``pool``, ``hidden``)."""
    return CNNDynamics(
        window=window,
        code_dim=code_dim,
        arch=arch,
        channels=hp["channels"],
        kernel=hp["kernel"],
        pool=hp["pool"],
        hidden=hp["hidden"],
    )
