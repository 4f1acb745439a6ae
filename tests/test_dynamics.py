"""Tests of pplc.dynamics (source §3.2, §4.2, eq. 9-10, Table 2, Fig. 11) on small synthetic data."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
import torch
from scipy.signal import lfilter

from pplc.dynamics import (
    CNNDynamics,
    ConvBlock,
    DynamicsModel,
    SoftPool2d,
    WindowData,
    fit_dynamics,
    plot_fig11_compare,
    stack_windows,
    window_index,
)
from pplc.dynamics.params import Params
from pplc.dynamics.stage import run
from pplc.dynamics.train import _Member
from pplc.io import UserInputError
from pplc.metrics import regression_metrics
from pplc.params import parse
from pplc.runs import run_ids


def with_runs(frame: pd.DataFrame) -> pd.DataFrame:
    """The ``run`` column ingest would write: cut at segments, the split and gaps in the time stamps."""
    steps = frame["timestamp"].diff().dt.total_seconds().to_numpy()
    contiguous = np.concatenate([[True], steps[1:] == 1.0])
    frame["run"] = run_ids(frame["segment"].to_numpy(), frame["split"].to_numpy(), contiguous)
    return frame


def run_dynamics(sdae_dir, out, arch, params, seed=0, log=lambda _: None, checkpoint=None):
    """The stage on the fixture's folders, as the rule calls it."""
    inputs = {
        "codes": sdae_dir / "codes.parquet",
        "sdae": sdae_dir / "model.pt",
        "channels": sdae_dir.parent / "clean" / "channels.csv",
    }
    if checkpoint is not None:
        inputs["checkpoint"] = checkpoint
    return run(inputs, out, parse(Params, {**params, "arch": arch}, "dynamics"), seed=seed, log=log)


ACTION = "swing_speed_setpoint_m_min"
CODES = [f"code_{i}" for i in range(7)]


# --------------------------------------------------------------------------- #
# synthetic data
# --------------------------------------------------------------------------- #
def code_system(n: int = 3000, seed: int = 0, noise: float = 0.003, cut: float = 0.4) -> pd.DataFrame:
    """A codes frame from a small nonlinear dynamic system driven by the swing setpoint.

    Seven coupled states with lags of 5-100 steps (a fast "winch" state, a slow
    "mixing" state, nonlinear couplings), a piecewise-constant setpoint held for
    5-40 s, white noise of ``noise``. Two segments (cut at ``cut`` of the rows),
    the usual 80/20 chronological split.
    """
    rng = np.random.default_rng(seed)
    u = np.empty(n)
    i = 0
    while i < n:
        k = int(rng.integers(5, 40))
        u[i : i + k] = rng.uniform(4, 20)
        i += k
    z = (u - 12) / 4
    s = np.zeros((n, 7))
    for t in range(n - 1):
        s0, s1, s2, s3, s4, s5, s6 = s[t]
        s[t + 1] = (
            0.8 * s0 + 0.2 * np.tanh(z[t]),
            0.95 * s1 + 0.05 * s0,
            0.9 * s2 + 0.1 * s1**2,
            0.97 * s3 + 0.03 * np.sin(2 * s1),
            0.9 * s4 + 0.1 * (s0 - s2),
            0.85 * s5 + 0.15 * s1 * s3,
            0.99 * s6 + 0.01 * s4,
        )
        s[t + 1] += noise * rng.standard_normal(7)
    frame = pd.DataFrame(s / s.std(0), columns=CODES)
    frame.insert(0, "timestamp", pd.Timestamp("2024-05-01") + pd.to_timedelta(np.arange(n), unit="s"))
    frame.insert(1, "segment", (np.arange(n) >= int(cut * n)).astype("int64"))
    frame.insert(2, "split", np.where(np.arange(n) < int(0.8 * n), "train", "test"))
    frame[ACTION] = u
    return with_runs(frame)


def _lag(x, tau):
    a = np.exp(-1.0 / tau)
    return lfilter([1 - a], [1, -a], x, zi=[a * x[0]])[0]


def dredger_logs(n: int = 2400, seed: int = 0) -> tuple[pd.DataFrame, dict]:
    """Small 1 Hz logs whose channels follow the swing setpoint with lags (winch 3 s, mixing 10 s,
    line 120 s); two segments, the cut inside the training part."""
    rng = np.random.default_rng(seed)
    hold = np.repeat(rng.uniform(4, 20, n // 5 + 1), 5)[:n]
    setpoint = np.round(_lag(hold, 20) + 2 * np.sin(np.arange(n) / 15), 1)
    swing = np.concatenate([[setpoint[0]], _lag(setpoint, 3)[:-1]])
    cv = _lag(25 * np.tanh(swing / 14), 10)
    line = _lag(cv, 120)
    ch = {
        "slurry_cv_pct": cv,
        "mixture_density_t_m3": 1.025 + cv / 100 * 1.625,
        "flow_velocity_m_s": 5.9 - 1.1 * np.tanh(line / 14) - 0.015 * cv,
        "suction_vacuum_kpa": 28 + 1.1 * cv + 2 * np.tanh(line / 10),
        "cutter_current_a": 60 + 4 * swing,
        "swing_winch_current_a": 20 + 3 * swing,
        "pump_current_a": 140 + 0.8 * cv - 0.2 * line,
        "spillage_pct": 5 + 25 / (1 + np.exp(-(swing - 15) / 2)),
    }
    ch = {k: v + 0.02 * np.std(v) * rng.standard_normal(n) for k, v in ch.items()}
    df = pd.DataFrame(ch)
    df.insert(0, "timestamp", pd.Timestamp("2024-05-01 06:00") + pd.to_timedelta(np.arange(n), unit="s"))
    df.insert(1, "segment", (np.arange(n) >= n // 3).astype("int64"))
    df[ACTION] = setpoint
    return df, {"target": "slurry_cv_pct", "action": ACTION, "channels": list(ch)}


FAST = dict(epochs=4, batch_size=64, lr=3e-3, rollout_starts=50, horizons=[10, 60])


@pytest.fixture(scope="module")
def system():
    return code_system(3000, seed=0)


@pytest.fixture(scope="module")
def trained(system):
    """An improved K = 2 ensemble after 4 epochs on 2,400 rows (the oracle scores R² 0.94 on the change)."""
    return fit_dynamics(system, "improved", {**FAST, "ensemble": 2}, seed=0)


# --------------------------------------------------------------------------- #
# windows
# --------------------------------------------------------------------------- #
def _crafted(gap_at: int | None = None) -> pd.DataFrame:
    n = 30
    ts = np.arange(n, dtype=float)
    if gap_at is not None:
        ts[gap_at:] += 10  # a 10 s hole inside segment 1
    frame = pd.DataFrame(
        {
            "timestamp": pd.Timestamp("2024-01-01") + pd.to_timedelta(ts, unit="s"),
            "segment": [0] * 8 + [1] * 12 + [2] * 10,
            "split": ["train"] * 24 + ["test"] * 6,
            **{c: np.arange(n) + 0.1 * i for i, c in enumerate(CODES)},
            ACTION: np.arange(n, dtype=float),
        }
    )
    return with_runs(frame)


def test_windows_never_cross_segments_or_the_split():
    f = _crafted()
    idx = window_index(f, window=3)
    # seg 0 = rows 0-7, seg 1 = 8-19, seg 2 = 20-29 with the split at row 24
    assert idx["train"].tolist() == [2, 3, 4, 5, 6, *range(10, 19), 22]
    assert idx["test"].tolist() == [26, 27, 28]
    # a hole in the time stamps (a run ends there) cuts as well (rows 8-13 and 14-19)
    idx = window_index(_crafted(gap_at=14), window=3)
    assert idx["train"].tolist() == [2, 3, 4, 5, 6, 10, 11, 12, 16, 17, 18, 22]
    # the property itself, for the source's window of 7, on data with four segments
    f = code_system(600, cut=0.3)
    f.loc[400:, "segment"] = 2
    f = with_runs(f)
    for name, ends in window_index(f, window=7).items():
        assert len(ends) > 0
        for t in ends:
            rows = f.iloc[t - 6 : t + 2]
            assert rows["segment"].nunique() == 1 and set(rows["split"]) == {name}
    h = stack_windows(f[CODES].to_numpy(), np.array([6, 10]), 7)
    assert h.shape == (2, 7, 7)
    np.testing.assert_array_equal(h[1], f[CODES].to_numpy()[4:11])


def test_normalisation_uses_training_rows_only(system):
    changed = system.copy()
    changed.loc[changed["split"] == "test", CODES] *= 5.0
    changed.loc[changed["split"] == "test", ACTION] += 100.0
    a, b = WindowData(system), WindowData(changed)
    for k in a.stats:
        np.testing.assert_array_equal(a.stats[k], b.stats[k])
    np.testing.assert_allclose(a.stats["code_mean"], system.loc[system["split"] == "train", CODES].mean())
    assert a.action_range == (system[ACTION][:2400].min(), system[ACTION][:2400].max())


# --------------------------------------------------------------------------- #
# layers
# --------------------------------------------------------------------------- #
def test_soft_pooling_matches_eq9_by_hand():
    x = torch.tensor([[[[1.0, 2.0], [3.0, 4.0]]]])
    e = [math.exp(v) for v in (1, 2, 3, 4)]
    expected = sum(v * w for v, w in zip((1, 2, 3, 4), e)) / sum(e)  # Σ softmax(a)_i a_i
    assert SoftPool2d(2)(x).item() == pytest.approx(expected, rel=1e-6)
    assert expected == pytest.approx(3.4927, abs=1e-4)  # (e + 2e² + 3e³ + 4e⁴) / (e + e² + e³ + e⁴)
    # 3×3 in ceil mode → 2×2, and a region cut by the edge pools only what it holds
    x = torch.tensor([[[[0.0, 1.0, 5.0], [2.0, 0.0, -1.0], [7.0, 3.0, 9.0]]]])
    y = SoftPool2d(2)(x)
    assert y.shape == (1, 1, 2, 2) == torch.nn.MaxPool2d(2, ceil_mode=True)(x).shape
    assert y[0, 0, 1, 1].item() == pytest.approx(9.0)
    w = np.exp([5.0, -1.0])
    assert y[0, 0, 0, 1].item() == pytest.approx((5 * w[0] - w[1]) / w.sum(), rel=1e-6)
    # it lies between the mean and the max of every region, and large values do not overflow
    big = 500 + 10 * torch.randn(3, 4, 7, 7)
    yb = SoftPool2d(2)(big)
    assert torch.isfinite(yb).all()
    assert (yb <= torch.nn.functional.max_pool2d(big, 2, ceil_mode=True) + 1e-3).all()


def test_residual_block_is_residual():
    torch.manual_seed(0)
    x = torch.randn(4, 8, 7, 7)
    block = ConvBlock(8, 8, residual=True)
    plain = ConvBlock(8, 8, residual=False)
    with torch.no_grad():
        for b in (block, plain):
            b.conv.weight.zero_()
            b.conv.bias.zero_()
    assert block.bypass is None
    assert torch.equal(block(x), x)  # tanh(0) = 0: only the bypass is left
    assert torch.equal(plain(x), torch.zeros_like(x))
    # where the width changes the bypass is a 1×1 projection
    first = ConvBlock(1, 8, residual=True)
    with torch.no_grad():
        first.conv.weight.zero_()
        first.conv.bias.zero_()
    x1 = torch.randn(2, 1, 7, 7)
    assert torch.allclose(first(x1), first.bypass(x1))


def test_shapes_and_the_three_differences():
    imp, conv = CNNDynamics(arch="improved"), CNNDynamics(arch="conventional")
    x, a = torch.randn(5, 7, 7), torch.randn(5)
    for net in (imp, conv):
        assert net(x, a).shape == (5, 7)
        assert net.n_features == 64 * 2 * 2  # 7×7 → 4×4 → 2×2
        assert net.head[0].in_features == 64 * 2 * 2 + 1  # the action enters the head
    kinds = {type(m).__name__ for m in imp.modules()}
    assert "SoftPool2d" in kinds and "MaxPool2d" not in kinds
    assert all(b.residual for b in imp.modules() if isinstance(b, ConvBlock))
    kinds = {type(m).__name__ for m in conv.modules()}
    assert "MaxPool2d" in kinds and "SoftPool2d" not in kinds
    assert not any(b.residual for b in conv.modules() if isinstance(b, ConvBlock))
    hp = {"channels": [64, 64], "kernel": 3, "pool": 2, "hidden": 32, "lr": 1e-3, "sgd_lr": 0.05}
    hp.update(sgd_momentum=0.0, weight_decay=0.0)
    assert isinstance(_Member("improved", 7, 7, hp, 0).opt, torch.optim.Adam)
    sgd = _Member("conventional", 7, 7, hp, 0).opt
    assert isinstance(sgd, torch.optim.SGD) and sgd.param_groups[0]["momentum"] == 0.0
    # the action changes the prediction
    assert not torch.allclose(imp(x, a), imp(x, a + 1.0))


# --------------------------------------------------------------------------- #
# learning, determinism, persistence
# --------------------------------------------------------------------------- #
def test_improved_model_learns_the_dynamics(trained, system):
    model, history = trained
    data = WindowData(system)
    te = data.test
    mean, _ = model.predict(data.histories(te), data.actions[te])
    true, last = data.codes[te + 1], data.codes[te]
    r2 = regression_metrics(true, mean)["r2"]
    r2_delta = regression_metrics(true - last, mean - last)["r2"]  # skill beyond "next = last"
    assert r2 > 0.995
    assert r2_delta > 0.75, r2_delta
    assert regression_metrics(true, mean)["mae"] < 0.5 * regression_metrics(true, last)["mae"]
    losses = [h["train_loss"] for h in history]
    assert losses[-1] < 0.5 * losses[0]
    # 10 steps open loop with the logged actions still beat holding the last code
    t0 = te[(te + 10 < len(system)) & (te % 7 == 0)][:-10]
    traj, _ = model.rollout(data.histories(t0), data.actions[t0[:, None] + np.arange(10)])
    r2_roll = regression_metrics(data.codes[t0 + 10], traj[:, -1])["r2"]
    r2_hold = regression_metrics(data.codes[t0 + 10], data.codes[t0])["r2"]
    assert r2_roll > 0.95 and r2_roll > r2_hold + 0.02, (r2_roll, r2_hold)


def test_ensemble_spread_and_batched_predict(trained, system):
    model, _ = trained
    data = WindowData(system)
    ends = data.test[:16]
    hist, act = data.histories(ends), data.actions[ends]
    mean, std = model.predict(hist, act)
    assert mean.shape == std.shape == (16, 7)
    assert np.all(std > 0)
    _, std_total = model.predict(hist, act, with_residual=True)
    assert np.all(model.residual_std > 0) and np.all(std_total >= std)
    members = model.predict_members(hist, act)
    assert members.shape == (2, 16, 7)
    np.testing.assert_allclose(mean, members.mean(0), atol=1e-6)
    np.testing.assert_allclose(std, members.std(0, ddof=1), atol=1e-6)
    # one history at a time gives the same as the batch
    m0, s0 = model.predict(hist[3], act[3])
    assert m0.shape == (7,)
    np.testing.assert_allclose(m0, mean[3], atol=1e-5)
    np.testing.assert_allclose(s0, std[3], atol=1e-5)
    assert (model.window, model.code_dim, model.ensemble_size) == (7, 7, 2)
    assert model.action_low == pytest.approx(data.action_range[0])
    assert model.action_high == pytest.approx(data.action_range[1])
    with pytest.raises(ValueError):
        model.predict(hist[:, :6], act)
    with pytest.raises(ValueError):
        model.predict(hist, act[:3])


def test_weights_only_round_trip(trained, system, tmp_path):
    model, _ = trained
    path = model.save(tmp_path / "model.pt")
    raw = torch.load(path, weights_only=True)
    assert {"format", "meta", "stats", "members"} <= set(raw) and len(raw["members"]) == 2
    loaded = DynamicsModel.load(path)
    data = WindowData(system)
    hist, act = data.histories(data.test), data.actions[data.test]
    for a, b in zip(model.predict(hist, act), loaded.predict(hist, act)):
        assert np.array_equal(a, b)
    assert loaded.meta == model.meta
    assert not list(tmp_path.glob(".*tmp"))


def test_same_seed_same_model():
    f = code_system(1200, seed=3)
    params = {**FAST, "epochs": 1, "ensemble": 1, "channels": [8, 8], "hidden": 16}

    def settings():
        return (
            torch.are_deterministic_algorithms_enabled(),
            torch.get_num_threads(),
            torch.utils.deterministic.fill_uninitialized_memory,
        )

    before = settings()
    a, _ = fit_dynamics(f, "improved", params, seed=5)
    b, _ = fit_dynamics(f, "improved", params, seed=5)
    c, _ = fit_dynamics(f, "improved", params, seed=6)
    data = WindowData(f)
    h, u = data.histories(data.test), data.actions[data.test]
    assert np.array_equal(a.predict(h, u)[0], b.predict(h, u)[0])
    assert not np.allclose(a.predict(h, u)[0], c.predict(h, u)[0])
    assert settings() == before  # restored


def test_checkpoint_resumes_bit_identically(tmp_path):
    f = code_system(1200, seed=4)
    params = {**FAST, "epochs": 2, "ensemble": 2, "channels": [8, 8], "hidden": 16}
    straight, hist_a = fit_dynamics(f, "improved", params, seed=1)

    def interrupt(line):
        if "epoch 1/2" in line:
            raise KeyboardInterrupt

    ckpt = tmp_path / "checkpoint.pt"
    with pytest.raises(KeyboardInterrupt):
        fit_dynamics(f, "improved", params, seed=1, log=interrupt, checkpoint=ckpt)
    assert torch.load(ckpt, weights_only=True)["epoch"] == 1
    lines = []
    resumed, hist_b = fit_dynamics(f, "improved", params, seed=1, log=lines.append, checkpoint=ckpt)
    assert any("resuming" in s for s in lines) and sum("epoch 2/2" in s for s in lines) == 1
    data = WindowData(f)
    h, u = data.histories(data.test), data.actions[data.test]
    assert np.array_equal(straight.predict_members(h, u), resumed.predict_members(h, u))
    assert [r["train_loss"] for r in hist_a] == [r["train_loss"] for r in hist_b]
    # other parameters: the checkpoint is not used
    lines.clear()
    fit_dynamics(f, "improved", {**params, "lr": 1e-3}, seed=1, log=lines.append, checkpoint=ckpt)
    assert any("ignoring" in s for s in lines)


def test_divergence_stops_with_a_message():
    f = code_system(600, seed=5)
    with pytest.raises(FloatingPointError, match="sgd_lr"):
        fit_dynamics(f, "conventional", {**FAST, "epochs": 1, "sgd_lr": 1e6, "channels": [8, 8]}, seed=0)


# --------------------------------------------------------------------------- #
# the stage
# --------------------------------------------------------------------------- #
@pytest.fixture(scope="module")
def sdae_dir(tmp_path_factory):
    """A small real SDAE and its codes, laid out as the sdae stage writes them (``codes.parquet``:
    timestamp, segment, split, code_0..6, the action; ``model.pt``). Built here rather than by
    ``run_sdae`` to keep the test fast (no reconstruction figure)."""
    from pplc.sdae import SDAE

    d = tmp_path_factory.mktemp("results")
    logs, selected = dredger_logs(2400)
    n_train = int(0.8 * len(logs))
    channels = selected["channels"]
    sdae = SDAE(hidden=(16, 8), code_dim=7, pretrain_epochs=1, finetune_epochs=8, batch_size=64, seed=0)
    sdae.fit(logs[channels].iloc[:n_train])
    (d / "screen").mkdir()
    (d / "screen" / "selected.json").write_text(json.dumps(selected))
    (d / "clean").mkdir()
    table = pd.DataFrame(
        {"name": [*channels, ACTION], "role": ["target"] + [""] * (len(channels) - 1) + ["action"]}
    )
    table.to_csv(d / "clean" / "channels.csv", index=False)
    sdae.save(d / "sdae" / "model.pt")
    codes = sdae.encode(logs[channels])
    frame = pd.DataFrame(
        {
            "timestamp": logs["timestamp"],
            "segment": logs["segment"],
            "split": np.where(np.arange(len(logs)) < n_train, "train", "test"),
            **{c: codes[:, i] for i, c in enumerate(CODES)},
            ACTION: logs[ACTION],
        }
    )
    with_runs(frame).to_parquet(d / "sdae" / "codes.parquet", index=False)
    return d / "sdae"


def test_run_dynamics_writes_the_contract(sdae_dir, tmp_path):
    params = {"epochs": 2, "batch_size": 128, "rollout_starts": 8, "horizons": [10, 60, 300]}
    results, metric_names = {}, {}
    for arch, k in (("improved", 2), ("conventional", None)):
        lines = []
        out = tmp_path / arch
        p = {**params, **({"ensemble": k} if k else {})}
        ckpt = tmp_path / "scratch" / arch
        res = run_dynamics(sdae_dir, out, arch, p, seed=0, log=lines.append, checkpoint=ckpt)
        results[arch] = res
        for f in ("model.pt", "metrics.json", "curve.csv", "fig11.png"):
            assert (out / f).stat().st_size > 0 and out / f in res.artifacts
        assert not (ckpt / "checkpoint.pt").exists()  # written per epoch, removed when done
        assert sorted(p.name for p in out.iterdir()) == ["curve.csv", "fig11.png", "metrics.json", "model.pt"]
        assert sum(f"{arch} epoch" in s for s in lines) == 2

        m = json.loads((out / "metrics.json").read_text())
        for key in ("mae", "rmse", "r2", "evs"):
            assert isinstance(m[key], float)
            assert key in m["physical"] and key in m["persistence"] and key in m["delta"]
            for h in ("10", "60", "300"):
                assert key in m["rollout"][h] and key in m["rollout"][h]["physical"]
        selected = json.loads((sdae_dir.parent / "screen" / "selected.json").read_text())
        assert list(m["physical"]["channels"]) == selected["channels"]
        assert m["rollout"]["300"]["n_starts"] == 8
        assert m["ensemble"] == (2 if arch == "improved" else 1)
        if arch == "improved":
            u = m["uncertainty"]
            assert {"spearman_pooled", "spearman_per_sample", "within_1sigma", "within_2sigma"} <= set(u)
            assert 0 <= u["within_1sigma"] <= u["within_2sigma"] <= 1
        else:
            assert m["uncertainty"]["ensemble"] == 1
        assert 0 <= m["accuracy"]["value"] <= 1 and m["accuracy"]["tolerance"] == 0.1

        curve = pd.read_csv(out / "curve.csv")
        assert list(curve.columns[:4]) == ["epoch", "train_loss", "val_loss", "val_accuracy"]
        assert curve["epoch"].tolist() == [1, 2]
        assert res.curves["val_loss"] == pytest.approx(curve["val_loss"].tolist())
        assert all(len(v) == 2 for v in res.curves.values())

        model = DynamicsModel.load(out / "model.pt")  # weights_only inside
        codes = pd.read_parquet(sdae_dir / "codes.parquet")
        train = codes[codes["split"] == "train"]
        assert model.action_low == train[ACTION].min() and model.action_high == train[ACTION].max()
        assert model.ensemble_size == m["ensemble"]
        assert all(isinstance(v, float) for v in res.metrics.values())
        metric_names[arch] = {k for k in res.metrics if not k.startswith("uncertainty_")}
    assert metric_names["improved"] == metric_names["conventional"]
    need = {"mae", "rmse", "r2", "evs", "physical_r2", "rollout_r2_10", "rollout_r2_60", "rollout_r2_300"}
    assert need <= metric_names["improved"]
    assert "uncertainty_spearman_pooled" in results["improved"].metrics

    fig = plot_fig11_compare(
        {a: pd.read_csv(tmp_path / a / "curve.csv") for a in ("improved", "conventional")}
    )
    ax_loss, ax_acc = fig.axes
    assert len(ax_loss.lines) == 4 and len(ax_acc.lines) == 2
    assert "±0.1 training std" in ax_acc.get_title()


def test_unknown_parameter_is_rejected(sdae_dir, tmp_path):
    with pytest.raises(UserInputError, match="dynamics.epoch"):
        run_dynamics(sdae_dir, tmp_path, "improved", {"epoch": 3})
    with pytest.raises(UserInputError, match="dynamics.arch"):
        run_dynamics(sdae_dir, tmp_path, "resnet", {})


def test_run_dynamics_scores_the_violations_it_sees(sdae_dir, tmp_path):
    """With the reward spec and the clean logs, ``limits`` counts the held-out violations, by hand."""
    import dataclasses

    from conftest import toy_reward_spec

    from pplc.dynamics.stage import logged_channels
    from pplc.reward.spec import RewardSpec
    from pplc.sdae import SDAE

    safety = {
        "density": "mixture_density_t_m3",
        "cutter_current": "cutter_current_a",
        "pump_current": "pump_current_a",
        "vacuum": "suction_vacuum_kpa",
        "velocity": "flow_velocity_m_s",
    }
    logs, _ = dredger_logs(2400)
    n_train = int(0.8 * len(logs))
    logs["split"] = np.where(np.arange(len(logs)) < n_train, "train", "test")
    logs = with_runs(logs)
    logs.to_parquet(tmp_path / "logs.parquet", index=False)
    toy = toy_reward_spec(logs.iloc[:n_train], safety)
    H = logs.iloc[:n_train][list(safety.values())].to_numpy()
    high = np.array([s == "high" for s in toy.sides])
    spec = dataclasses.replace(toy, threshold=np.where(high, H.mean(0) + H.std(0), H.mean(0) - H.std(0)))
    spec.save(tmp_path / "spec.json")
    inputs = {
        "codes": sdae_dir / "codes.parquet",
        "sdae": sdae_dir / "model.pt",
        "channels": sdae_dir.parent / "clean" / "channels.csv",
        "reward": tmp_path / "spec.json",
        "logs": tmp_path / "logs.parquet",
    }
    p = {"epochs": 1, "ensemble": 2, "rollout_starts": 8, "horizons": [10], "limit_horizons": [30]}
    p["limit_starts"] = 40
    lines = []
    res = run(inputs, tmp_path / "out", parse(Params, {**p, "arch": "improved"}), log=lines.append)
    lim = json.loads((tmp_path / "out" / "metrics.json").read_text())["limits"]
    assert {"decoded", "one_step", "rollout_30"} <= set(lim) and lim["rollout_30"]["n_starts"] == 40

    # "decoded": the true codes of the held-out targets t+1, decoded, against the logged rows
    codes = pd.read_parquet(sdae_dir / "codes.parquet")
    sdae, spec = SDAE.load(sdae_dir / "model.pt"), RewardSpec.load(tmp_path / "spec.json")
    logged = logged_channels(tmp_path / "logs.parquet", codes, spec.channels)
    assert np.array_equal(logged, logs[list(safety.values())].to_numpy())  # same timestamps here
    from pplc.dynamics.data import WindowData

    data = WindowData(codes, window=7, action=ACTION)
    rows = data.test + 1
    seen = sdae.decode(data.codes[rows])[:, [sdae.channels_.index(c) for c in spec.channels]]
    v, s = spec.violations(logged[rows]), spec.violations(seen)
    for j, concern in enumerate(safety):
        d = lim["decoded"][concern]
        assert (d["logged"], d["hits"]) == (v[:, j].sum(), (v[:, j] & s[:, j]).sum())
    assert lim["decoded"]["any"]["logged"] > 0
    # the references: the code of the second before decoded, and the logs of the second before
    held = sdae.decode(data.codes[data.test])[:, [sdae.channels_.index(c) for c in spec.channels]]
    h = spec.violations(held)
    prev = spec.violations(logged[data.test])
    for j, concern in enumerate(safety):
        assert lim["one_step_persistence"][concern]["hits"] == (v[:, j] & h[:, j]).sum()
        assert lim["logged_persistence"][concern]["hits"] == (v[:, j] & prev[:, j]).sum()
    assert "limits_logged_persistence_recall_min" in res.metrics
    assert {"limits_one_step_recall_min", "limits_rollout_30_recall_density"} <= set(res.metrics)
    assert any("violations seen, one_step" in s for s in lines)


def test_logged_channels_match_by_timestamp(tmp_path):
    from pplc.dynamics.stage import logged_channels

    logs, _ = dredger_logs(100)
    logs["split"] = np.where(np.arange(100) < 80, "train", "test")
    logs = with_runs(logs)
    logs.to_parquet(tmp_path / "logs.parquet", index=False)
    frame = logs[["timestamp"]].iloc[[5, 50, 7]].reset_index(drop=True)
    frame.loc[3, "timestamp"] = pd.Timestamp("2030-01-01")  # not in the logs
    got = logged_channels(tmp_path / "logs.parquet", frame, ["cutter_current_a"])
    expected = logs["cutter_current_a"].to_numpy()[[5, 50, 7]]
    assert np.array_equal(got[:3, 0], expected) and np.isnan(got[3, 0])
    with pytest.raises(UserInputError, match="not in the clean logs"):
        logged_channels(tmp_path / "logs.parquet", frame, ["no_such_channel"])
