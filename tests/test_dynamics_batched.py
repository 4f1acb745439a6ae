"""The batched ensemble training (pplc.dynamics.train) against K sequential trainings, eq. 9-10."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import torch
import torch.nn.functional as F

from pplc.dynamics import SoftPool2d, WindowData, fit_dynamics, member_seeds
from pplc.dynamics.network import make_net
from pplc.dynamics.train import _SoftPool, lr_factor, resolve_params
from pplc.runs import run_ids
from pplc.seeding import torch_session

#: Largest weight difference allowed between the batched and the sequential training. Both do the
#: same arithmetic up to the order of floating-point sums (grouped vs single convolutions, the soft
#: pooling's closed-form backward vs autograd's): float32 rounding, which after 2 epochs of Adam is
#: ~6e-8 here (2.9e-7 of the largest weight). A mix-up of batch orders moves the weights by ~4e-2.
TOL = 1e-5

SMALL = dict(epochs=2, batch_size=64, channels=[8, 8], hidden=16, rollout_starts=10, horizons=[10])


def codes_frame(n: int = 1000, seed: int = 0) -> pd.DataFrame:
    """Seven smooth codes driven by a piecewise-constant action; two segments, 80/20 split."""
    rng = np.random.default_rng(seed)
    u = np.repeat(rng.uniform(4, 20, n // 10 + 1), 10)[:n]
    s = np.zeros((n, 7))
    for t in range(n - 1):
        s[t + 1] = 0.9 * s[t] + 0.1 * np.tanh((u[t] - 12) / 4 * np.arange(1, 8) / 4)
        s[t + 1, 1:] += 0.05 * s[t, :-1] ** 2
    s += 0.01 * rng.standard_normal(s.shape)
    frame = pd.DataFrame(s, columns=[f"code_{i}" for i in range(7)])
    frame.insert(0, "timestamp", pd.Timestamp("2024-05-01") + pd.to_timedelta(np.arange(n), unit="s"))
    frame.insert(1, "segment", (np.arange(n) >= n // 3).astype("int64"))
    frame.insert(2, "split", np.where(np.arange(n) < int(0.8 * n), "train", "test"))
    frame["swing_speed_setpoint_m_min"] = u
    contiguous = np.ones(n, dtype=bool)
    frame["run"] = run_ids(frame["segment"].to_numpy(), frame["split"].to_numpy(), contiguous)
    return frame


def sequential(data: WindowData, arch: str, params: dict, seed: int, order_of=None) -> list:
    """The members trained one after another, as before the batching (the old ``_Member``).

    ``order_of(k)``: whose batch-order generator member k uses (default its own), to show
    that the comparison notices a mix-up.
    """
    hp = resolve_params(arch, params)
    x, a, y = data.tensors(data.train)
    n, bs = len(x), hp["batch_size"]
    total = hp["epochs"] * math.ceil(n / bs)
    seeds = member_seeds(seed, hp["ensemble"])
    nets = []
    with torch_session(seed, 1):
        for k, s in enumerate(seeds):
            torch.manual_seed(s)
            net = make_net(arch, data.window, data.code_dim, hp)
            gen = torch.Generator().manual_seed(seeds[order_of(k)] if order_of else s)
            if arch == "improved":  # eq. 10
                opt = torch.optim.Adam(net.parameters(), lr=hp["lr"], weight_decay=hp["weight_decay"])
            else:
                opt = torch.optim.SGD(
                    net.parameters(),
                    lr=hp["sgd_lr"],
                    momentum=hp["sgd_momentum"],
                    weight_decay=hp["weight_decay"],
                )
            base, step = opt.param_groups[0]["lr"], 0
            for _ in range(hp["epochs"]):
                perm = torch.randperm(n, generator=gen)
                for i in range(0, n, bs):
                    idx = perm[i : i + bs]
                    for g in opt.param_groups:
                        g["lr"] = base * lr_factor(step, total)
                    loss = F.mse_loss(net(x[idx], a[idx]), y[idx])
                    opt.zero_grad(set_to_none=True)
                    loss.backward()
                    opt.step()
                    step += 1
            nets.append(net)
    return nets


def max_diff(nets_a, nets_b) -> float:
    return max(
        (p - q).abs().max().item()
        for na, nb in zip(nets_a, nets_b)
        for p, q in zip(na.state_dict().values(), nb.state_dict().values())
    )


@pytest.fixture(scope="module")
def data():
    return WindowData(codes_frame())


def initial(arch: str, params: dict, seed: int) -> list:
    hp, nets = resolve_params(arch, params), []
    for s in member_seeds(seed, hp["ensemble"]):
        torch.manual_seed(s)
        nets.append(make_net(arch, 7, 7, hp))
    return nets


# every bypass: a scale of the one input channel, a 1 × 1 projection (8 → 16), the identity (8 → 8)
@pytest.mark.parametrize(
    "arch, k, channels", [("improved", 3, [8, 16]), ("improved", 2, [8, 8]), ("conventional", 1, [8, 8])]
)
def test_batched_training_equals_sequential_members(data, arch, k, channels):
    params = {**SMALL, "ensemble": k, "channels": channels}
    model, history = fit_dynamics(data, arch, params, seed=3)
    reference = sequential(data, arch, params, seed=3)
    diff = max_diff(model.nets, reference)
    assert diff < TOL, diff
    assert max_diff(reference, initial(arch, params, seed=3)) > 100 * TOL  # the weights did train
    assert len(history) == 2 and history[-1]["train_loss"] < history[0]["train_loss"]
    if k > 1:  # the comparison notices batch orders handed to the wrong members
        swapped = sequential(data, arch, params, seed=3, order_of=lambda m: (m + 1) % k)
        assert max_diff(model.nets, swapped) > 100 * TOL


def test_batched_training_is_deterministic(data):
    params = {**SMALL, "epochs": 1, "ensemble": 2}
    a, hist_a = fit_dynamics(data, "improved", params, seed=1)
    b, hist_b = fit_dynamics(data, "improved", params, seed=1)
    assert max_diff(a.nets, b.nets) == 0.0
    assert hist_a[0]["train_loss"] == hist_b[0]["train_loss"]
    assert hist_a[0]["val_loss"] == hist_b[0]["val_loss"]


def test_soft_pooling_and_its_backward_match_the_network_layer():
    """Ceil mode on a non-square map: the edge regions of 1 or 2 entries, in float64."""
    torch.manual_seed(0)
    a = (3 * torch.randn(4, 3, 7, 5, dtype=torch.float64)).requires_grad_()
    ref = SoftPool2d(2)(a)
    g = torch.randn_like(ref)
    (grad_ref,) = torch.autograd.grad(ref, a, g)
    a_cl = a.detach().permute(0, 2, 3, 1).contiguous().requires_grad_()  # channels-last
    buf = a.new_zeros(2, 4, 8, 6, 3)
    out = _SoftPool.apply(a_cl, 2, buf)
    (grad,) = torch.autograd.grad(out, a_cl, g.permute(0, 2, 3, 1))
    torch.testing.assert_close(out, ref.detach().permute(0, 2, 3, 1), rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(grad, grad_ref.permute(0, 2, 3, 1), rtol=1e-12, atol=1e-12)
    # a second forward into the same buffer before the first backward is refused, not silently wrong
    first = _SoftPool.apply(a_cl, 2, buf)
    _SoftPool.apply(a_cl * 2, 2, buf)
    with pytest.raises(RuntimeError, match="modified by an inplace operation"):
        first.sum().backward()
