"""The K ensemble members as one network (pplc.dynamics.model.GroupedEnsemble) equal them one by one."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pplc.dynamics.model import DynamicsModel, GroupedEnsemble
from pplc.dynamics.network import make_net

HP = {"channels": [64, 64], "kernel": 3, "pool": 2, "hidden": 128}


def random_model(arch: str, k: int, window: int = 7, code_dim: int = 7, hp=None, seed: int = 0):
    """K freshly initialised members (torch's default init, seeded) with made-up normalisation."""
    hp = {**HP, **(hp or {})}
    torch.manual_seed(seed)
    nets = [make_net(arch, window, code_dim, hp) for _ in range(k)]
    rng = np.random.default_rng(seed)
    stats = {
        "code_mean": rng.normal(0, 2, code_dim),
        "code_std": rng.uniform(0.5, 3, code_dim),
        "action_mean": np.array(11.0),
        "action_std": np.array(6.0),
        "delta_mean": rng.normal(0, 0.01, code_dim),
        "delta_std": rng.uniform(0.05, 0.3, code_dim),
    }
    meta = {
        "arch": arch,
        "window": window,
        "code_dim": code_dim,
        "action": "swing_speed_setpoint_m_min",
        "action_low": 0.0,
        "action_high": 20.0,
        "hparams": hp,
    }
    return DynamicsModel(nets, stats, meta)


def inputs(model: DynamicsModel, n: int, seed: int = 1):
    """Histories around the training codes (up to 3 stds out) and setpoints in and beyond the range."""
    rng = np.random.default_rng(seed)
    st = model.stats
    h = st["code_mean"] + st["code_std"] * rng.normal(0, 1.5, (n, model.window, model.code_dim))
    return h, rng.uniform(-5, 25, n)


def reference(model: DynamicsModel, h, a) -> np.ndarray:
    with torch.inference_mode():
        out = model.members_torch_sequential(
            torch.as_tensor(h, dtype=torch.float32), torch.as_tensor(a).float()
        )
    return out.double().numpy()


@pytest.mark.parametrize("arch", ["improved", "conventional"])
@pytest.mark.parametrize("k", [1, 5])
def test_grouped_equals_members_one_by_one(arch, k):
    model = random_model(arch, k)
    h, a = inputs(model, 64)
    ref = reference(model, h, a)  # (K, B, D), the members' own forward passes
    scale = model.stats["code_std"]  # the code scale: errors within float32 rounding of it
    members = model.predict_members(h, a)
    assert members.shape == (k, 64, model.code_dim)
    assert np.max(np.abs(members - ref) / scale) <= 1e-5
    mean, std = model.predict(h, a)
    assert np.max(np.abs(mean - ref.mean(0)) / scale) <= 1e-5
    want_std = ref.std(0, ddof=1) if k > 1 else np.zeros_like(mean)
    assert np.max(np.abs(std - want_std) / scale) <= 1e-5
    for b in (1, 3):  # small batches take the same path
        assert np.max(np.abs(model.predict_members(h[:b], a[:b]) - ref[:, :b]) / scale) <= 1e-5
    one_mean, _ = model.predict(h[0], a[0])  # one (window, code_dim) history
    assert np.max(np.abs(one_mean - ref[:, 0].mean(0)) / scale) <= 1e-5


@pytest.mark.parametrize(
    "arch, window, code_dim, hp",
    [
        ("improved", 9, 5, {"channels": [8, 16, 16], "hidden": 12}),  # a projection after the first block
        ("conventional", 6, 7, {"channels": [8, 8], "pool": 3, "hidden": 12}),  # 3 × 3 regions, cut short
        ("improved", 7, 7, {"channels": [4], "pool": 1, "hidden": 8}),  # no pooling
        ("improved", 5, 4, {"channels": [6, 6], "kernel": 5, "hidden": 8}),  # 5 × 5 kernels
    ],
)
def test_grouped_follows_the_geometry(arch, window, code_dim, hp):
    model = random_model(arch, 3, window, code_dim, hp, seed=4)
    h, a = inputs(model, 10)
    assert (
        np.max(np.abs(model.predict_members(h, a) - reference(model, h, a)) / model.stats["code_std"]) <= 1e-5
    )


def test_grouped_network_direct_and_after_reload(tmp_path):
    model = random_model("improved", 5)
    x = torch.randn(6, 7, 7)
    a = torch.randn(6)
    with torch.inference_mode():
        direct = GroupedEnsemble(model.nets, 7, 7)(x, a)
        ref = torch.stack([net(x, a) for net in model.nets])
    assert direct.shape == (5, 6, 7)
    assert torch.max(torch.abs(direct - ref)) <= 1e-5
    # the file still holds the members one by one; loading rebuilds the grouped network from them
    path = model.save(tmp_path / "model.pt")
    d = torch.load(path, weights_only=True)
    assert len(d["members"]) == 5 and set(d["members"][0]) == set(model.nets[0].state_dict())
    again = DynamicsModel.load(path)
    h, act = inputs(model, 8)
    np.testing.assert_array_equal(again.predict_members(h, act), model.predict_members(h, act))
    assert len(again.nets) == 5
