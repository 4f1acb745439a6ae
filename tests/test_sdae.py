"""Tests of pplc.sdae (source §3.1.2, Table 1) on small synthetic dredging logs."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from conftest import write_clean
from scipy.signal import lfilter

from pplc.io import UserInputError
from pplc.metrics import regression_metrics
from pplc.params import parse
from pplc.runs import read_clean_logs
from pplc.sdae import SDAE
from pplc.sdae.stage import Params, run


def run_sdae(folder, frame, selected, out, params: dict, seed=0, log=lambda s: None):
    """The stage on ``frame`` written as clean logs under ``folder``."""
    inputs = write_clean(folder, frame, selected["target"], selected["action"])
    (folder / "selected.json").write_text(json.dumps(selected))
    return run(
        {**inputs, "selected": folder / "selected.json"}, out, parse(Params, params), seed=seed, log=log
    )


TARGET, ACTION = "slurry_cv_pct", "swing_speed_setpoint_m_min"


# --------------------------------------------------------------------------- #
# synthetic logs: a few smooth latent processes through nonlinear maps + noise
# --------------------------------------------------------------------------- #
def _lag(x, tau):
    """First-order lag with time constant tau (samples), started at x[0]."""
    a = np.exp(-1.0 / tau)
    y, _ = lfilter([1 - a], [1, -a], x, zi=[a * x[0]])
    return y


def _ou(rng, n, tau):
    """Smooth unit-variance process: white noise through two first-order lags."""
    z = _lag(_lag(rng.standard_normal(n), tau), tau)
    return (z - z.mean()) / z.std()


def synthetic_logs(n: int = 20_000, seed: int = 0) -> tuple[pd.DataFrame, dict]:
    """Dredging-like 1 Hz logs: ~25 state channels, the target and the action.

    Latent processes: geology (cutting energy), layer thickness, the operator's
    swing speed (an oscillating loop, with stops for stepping), the mixture
    concentration (lagged production) and the line-mean concentration (a slow
    lag of it). Channels are nonlinear functions of them plus white noise; two
    channels (wind, hull vibration) are nearly independent of all of it.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n, dtype=float)
    geology = _ou(rng, n, 600)  # specific cutting energy, standardised
    layer = 1.4 + 0.3 * _ou(rng, n, 300)  # layer thickness [m]
    # working / stopped for stepping: work 300-700 s, stop 60-180 s
    on = np.zeros(n)
    i = 0
    while i < n:
        w = int(rng.integers(300, 700))
        on[i : i + w] = 1.0
        i += w + int(rng.integers(60, 180))
    on = _lag(on, 8)
    period = 90 + 20 * _ou(rng, n, 2000)
    phase = 2 * np.pi * np.cumsum(1 / period)
    swing = on * np.clip(11 + 2.5 * np.sin(phase) + 1.5 * _ou(rng, n, 120) - 1.0 * geology, 2, 22)  # m/min
    q_cut = swing * 1.5 * layer * 60 / 1.0  # in-situ production [m3/h] (v * step * h)
    spill = 0.05 + 0.25 / (1 + np.exp(-(swing - 15) / 2))
    cv = _lag(26 * np.tanh(0.6 * (1 - spill) * q_cut / 1500), 10)  # mixture Cv [%]
    cv_line = _lag(cv, 300)  # line-mean concentration
    velocity = 5.9 - 1.1 * np.tanh(cv_line / 14) - 0.015 * cv  # m/s
    flow = velocity * np.pi * 0.65**2 / 4 * 3600
    density = 1.025 + cv / 100 * 1.625
    cutter_power = 250 + (300 + 120 * geology) * np.maximum(q_cut, 0) / 1200  # kW
    wind = 6 + 2.5 * _ou(rng, n, 400)  # nearly independent

    def noisy(x, rel):
        return x + rel * np.std(x) * rng.standard_normal(n)

    ch = {
        TARGET: noisy(cv, 0.03),
        "mixture_density_t_m3": noisy(density, 0.04),
        "slurry_cw_pct": noisy(100 * cv / 100 * 2.65 / density, 0.03),
        "flow_velocity_m_s": noisy(velocity, 0.04),
        "flow_m3_h": noisy(flow, 0.04),
        "suction_vacuum_kpa": noisy(28 + 1.1 * cv + 0.9 * velocity**2 - 0.1 * (velocity - 5) ** 3, 0.04),
        "pump_current_a": noisy(100 + 0.9 * density * flow**1.5 / 5200, 0.04),
        "pump_discharge_bar": noisy(4 + 2.6 * density * (velocity / 5) ** 2 + 0.4 * cv_line / 10, 0.04),
        "engine_load_pct": noisy(40 + 30 * np.tanh(density * flow / 6000), 0.05),
        "cutter_current_a": noisy(30 + cutter_power / 5, 0.05),
        "cutter_power_kw": noisy(cutter_power, 0.04),
        "cutter_torque_knm": noisy(cutter_power / (2 * np.pi * 30 / 60) / (1 + 0.05 * geology), 0.05),
        "swing_winch_current_a": noisy(20 + 3 * swing * np.exp(0.3 * geology), 0.05),
        "swing_winch_tension_kn": noisy(50 + 8 * swing * (1 + 0.4 * np.tanh(geology)) * layer, 0.05),
        "production_m3_h": noisy(cv / 100 * flow, 0.04),
        "production_solids_t_h": noisy(2.65 * cv / 100 * flow, 0.04),
        "spillage_pct": noisy(100 * spill * on, 0.05),
        "line_pressure_mid_bar": noisy(
            2 + 1.4 * density * (velocity / 5) ** 2 * (1 + 0.5 * np.tanh(cv_line / 10)), 0.04
        ),
        "suction_pressure_bar": noisy(-0.01 * (28 + 1.1 * cv + 0.9 * velocity**2), 0.05),
        "cutter_bearing_temp_degc": noisy(40 + 0.02 * _lag(cutter_power, 400), 0.05),
        "generator_kw": noisy(300 + 0.8 * cutter_power + 20 * swing, 0.05),
        "hydraulic_pressure_bar": noisy(120 + 4 * swing * np.exp(0.2 * geology), 0.05),
        "ladder_winch_tension_kn": noisy(300 + 40 * np.tanh(geology) + 10 * layer, 0.06),
        "wind_speed_m_s": noisy(wind, 0.3),
        "hull_vibration_mm_s": noisy(1 + 0.2 * np.tanh(cutter_power / 600), 1.0),
    }
    df = pd.DataFrame(ch)
    df.insert(0, "timestamp", pd.Timestamp("2024-05-01 06:00:00") + pd.to_timedelta(t, unit="s"))
    df.insert(1, "segment", np.where(t < n // 3, 0, 1).astype("int64"))
    df[ACTION] = np.round(swing + 0.2 * rng.standard_normal(n), 1)
    selected = {"target": TARGET, "action": ACTION, "channels": list(ch)}
    return df, selected


@pytest.fixture(scope="module")
def small():
    return synthetic_logs(3000, seed=1)


FAST = dict(hidden=(32, 16), code_dim=5, pretrain_epochs=3, finetune_epochs=25, batch_size=64, lr=3e-3)


@pytest.fixture(scope="module")
def fitted(small):
    df, sel = small
    return SDAE(**FAST, seed=3).fit(df[sel["channels"]].iloc[:2400], X_val=df[sel["channels"]].iloc[2400:])


# --------------------------------------------------------------------------- #
def test_shapes(fitted, small):
    df, sel = small
    X = df[sel["channels"]]
    codes = fitted.encode(X)
    assert codes.shape == (len(df), 5)
    assert fitted.decode(codes).shape == X.shape
    assert fitted.decode(codes[0]).shape == (X.shape[1],)
    assert fitted.reconstruct(X.to_numpy()).shape == X.shape
    # a DataFrame with its columns in another order is read by name
    np.testing.assert_allclose(fitted.encode(X[X.columns[::-1]]), codes)
    with pytest.raises(ValueError):
        fitted.decode(np.zeros((3, 4)))
    with pytest.raises(ValueError):
        fitted.encode(X.to_numpy()[:, :-1])


def test_same_seed_gives_identical_codes(small):
    df, sel = small
    X = df[sel["channels"]].iloc[:800]
    kw = dict(FAST, pretrain_epochs=1, finetune_epochs=3)
    a = SDAE(**kw, seed=11).fit(X).encode(X)
    b = SDAE(**kw, seed=11).fit(X).encode(X)
    c = SDAE(**kw, seed=12).fit(X).encode(X)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_weights_only_round_trip(fitted, small, tmp_path):
    df, sel = small
    path = fitted.save(tmp_path / "model.pt")
    raw = torch.load(path, weights_only=True)
    assert {"state_dict", "mean", "std", "channels", "params"} <= set(raw)
    assert raw["channels"] == sel["channels"]
    loaded = SDAE.load(path)
    codes = np.random.default_rng(0).standard_normal((64, 5))
    assert np.array_equal(loaded.decode(codes), fitted.decode(codes))
    assert np.array_equal(loaded.encode(df[sel["channels"]]), fitted.encode(df[sel["channels"]]))
    assert loaded.get_params() == fitted.get_params()
    assert not list(tmp_path.glob(".*tmp"))


def test_beats_pca_on_nonlinear_data():
    """Data on a 1-D curve (a helix) in 12 dimensions: one code suffices, one PCA axis does not."""
    from sklearn.decomposition import PCA

    rng = np.random.default_rng(0)
    s = rng.uniform(-np.pi, np.pi, 3000)
    X = np.column_stack([f(k * s) for k in (1, 2, 3) for f in (np.sin, np.cos)] * 2)
    X = X + 0.02 * rng.standard_normal(X.shape)
    Xtr, Xte = X[:2400], X[2400:]
    model = SDAE(hidden=(32, 16), code_dim=2, pretrain_epochs=3, finetune_epochs=40, batch_size=64, seed=0)
    sdae_r2 = regression_metrics(Xte, model.fit(Xtr).reconstruct(Xte))["r2"]
    mu, sd = Xtr.mean(0), Xtr.std(0)
    pca = PCA(2).fit((Xtr - mu) / sd)
    pca_r2 = regression_metrics(Xte, pca.inverse_transform(pca.transform((Xte - mu) / sd)) * sd + mu)["r2"]
    assert pca_r2 < 0.5
    assert sdae_r2 > 0.9
    assert sdae_r2 > pca_r2 + 0.3


def test_greedy_pretraining_happens(fitted):
    h = pd.DataFrame(fitted.history_)
    phases = list(dict.fromkeys(h["phase"]))
    assert phases == ["pretrain0", "pretrain1", "pretrain2", "finetune"]
    for phase in phases:
        loss = h.loc[h["phase"] == phase, "train_loss"].to_numpy()
        assert len(loss) >= 3
        assert loss[-1] < loss[0], phase
    val = h.loc[h["phase"] == "finetune", "val_loss"].to_numpy()
    assert np.all(np.isfinite(val)) and val[-1] < val[0]


def test_scaler_uses_training_rows_only(small, tmp_path):
    df, sel = small
    kw = dict(FAST, pretrain_epochs=0, finetune_epochs=1)
    a = SDAE(**kw).fit(df[sel["channels"]].iloc[:2400])
    np.testing.assert_allclose(a.mean_, df[sel["channels"]].iloc[:2400].mean().to_numpy())

    # through the stage: changing the held-out rows changes neither scaler nor weights
    changed = df.copy()
    test_rows = changed.index[int(len(df) * 0.8) :]
    changed.loc[test_rows, sel["channels"]] *= 3.0
    out = {}
    for name, frame in {"orig": df, "changed": changed}.items():
        d = tmp_path / name
        run_sdae(d, frame, sel, d / "out", kw, seed=0)
        out[name] = torch.load(d / "out" / "model.pt", weights_only=True)
    assert torch.equal(out["orig"]["mean"], out["changed"]["mean"])
    assert torch.equal(out["orig"]["std"], out["changed"]["std"])
    for k, v in out["orig"]["state_dict"].items():
        assert torch.equal(v, out["changed"]["state_dict"][k]), k


def test_run_sdae_writes_the_contract(small, tmp_path):
    df, sel = small
    df = df.copy()
    df.loc[100:104, "flow_m3_h"] = np.nan  # five bad rows: dropped, their run cut there
    sel_with_action = {**sel, "channels": [*sel["channels"], ACTION]}
    lines = []
    params = dict(FAST)
    res = run_sdae(tmp_path / "clean", df, sel_with_action, tmp_path / "sdae", params, 0, log=lines.append)
    out = tmp_path / "sdae"
    for f in ("model.pt", "codes.parquet", "metrics.json", "curve.csv", "reconstruction.png"):
        assert (out / f).stat().st_size > 0
        assert out / f in res.artifacts
    assert any("dropping 5" in s for s in lines)
    assert any("finetune epoch" in s for s in lines)

    codes = pd.read_parquet(out / "codes.parquet")
    facts = ["timestamp", "segment", "split", "run"]
    assert list(codes.columns) == [*facts, *[f"code_{i}" for i in range(5)], ACTION]
    assert len(codes) == len(df) - 5
    assert codes["split"].iloc[0] == "train" and codes["split"].iloc[-1] == "test"
    n_train = int(0.8 * len(df)) - 5  # the split of the clean logs, less the dropped rows
    assert (codes["split"] == "train").sum() == n_train
    assert codes["segment"].nunique() == 2
    # runs: segment 0 cut by the dropped rows, segment 1 cut by the split
    assert codes["run"].nunique() == 4
    assert codes[[f"code_{i}" for i in range(5)]].notna().all().all()

    m = json.loads((out / "metrics.json").read_text())
    for k in ("mae", "rmse", "r2", "evs"):
        assert k in m and k in m["standardized"] and k in m["pca"] and k in m["train"]
        assert set(m["physical"][TARGET]) == {"mae", "rmse", "r2", "evs"}
    assert ACTION not in m["physical"] and len(m["physical"]) == len(sel["channels"])
    assert (m["n_train"], m["n_test"], m["n_channels"], m["code_dim"]) == (
        n_train,
        len(codes) - n_train,
        len(sel["channels"]),
        5,
    )
    # even this tiny fit is far from useless; the mean R² is not asserted: over 600 held-out
    # seconds the slow channels (bearing temperature, geology) barely vary and score R² < 0
    assert m["physical"][TARGET]["r2"] > 0.9
    assert np.median([v["r2"] for v in m["physical"].values()]) > 0.9

    curve = pd.read_csv(out / "curve.csv")
    assert list(curve.columns) == ["phase", "epoch", "train_loss", "val_loss"]
    assert {"mae", "rmse", "r2", "evs", "pca_r2", "pca_evs", "train_r2", "target_r2"} <= set(res.metrics)
    assert all(isinstance(v, float) for v in res.metrics.values())
    assert len(res.curves["sdae_finetune_val_loss"]) == FAST["finetune_epochs"]
    assert m["params"]["code_dim"] == 5

    # the stage is deterministic: a rerun gives identical codes
    run_sdae(tmp_path / "clean", df, sel_with_action, tmp_path / "again", params, 0)
    again = pd.read_parquet(tmp_path / "again" / "codes.parquet")
    pd.testing.assert_frame_equal(codes, again)


def test_a_channel_constant_in_the_held_out_rows_is_named_and_left_out_of_the_varying_mean(small, tmp_path):
    df, sel = small
    df = df.copy()
    df["anchor_move_flag"] = 0.0
    df.loc[200:260, "anchor_move_flag"] = 1.0  # an operation the held-out rows do not hold
    sel = {**sel, "channels": [*sel["channels"], "anchor_move_flag", ACTION]}
    lines = []
    res = run_sdae(tmp_path / "clean", df, sel, tmp_path / "sdae", dict(FAST), 0, log=lines.append)
    m = json.loads((tmp_path / "sdae" / "metrics.json").read_text())
    assert m["constant_held_out"] == ["anchor_move_flag"]
    others = [v["r2"] for c, v in m["physical"].items() if c != "anchor_move_flag"]
    assert m["r2_varying"] == pytest.approx(np.mean(others))
    assert m["r2"] == pytest.approx(np.mean([*others, m["physical"]["anchor_move_flag"]["r2"]]), abs=1e-9)
    assert res.metrics["n_constant_held_out"] == 1.0
    assert any("without anchor_move_flag, constant held out" in s for s in lines)
    # the figure shows the worst of the channels that vary, and never the constant one
    from pplc.sdae.stage import _channels_to_show

    z = np.random.default_rng(0).standard_normal((50, 4))
    shown = _channels_to_show(["cv", "flag", "a", "b"], "cv", z, [0.9, 0.0, 0.5, 0.8], constant=("flag",))
    assert shown[1] == ("a", "worst reconstructed") and "flag" not in [c for c, _ in shown]


def test_unknown_parameter_is_rejected():
    with pytest.raises(UserInputError, match="hiden"):
        parse(Params, {"hiden": (8,)}, "sdae")


# --------------------------------------------------------------------------- #
# fidelity at the limits: weighted eq. 8 and the violations seen after decoding
# --------------------------------------------------------------------------- #
SAFETY = {
    "density": "mixture_density_t_m3",
    "cutter_current": "cutter_current_a",
    "pump_current": "pump_current_a",
    "vacuum": "suction_vacuum_kpa",
    "velocity": "flow_velocity_m_s",
}


def test_channel_weights_buy_accuracy_where_they_are_put(small):
    """Two codes for 14 channels: weighing the target 20x reconstructs it better than the plain loss."""
    df, sel = small
    X = df[sel["channels"]]
    hp = {**FAST, "code_dim": 2}
    i = sel["channels"].index(TARGET)
    weights = [20.0 if c == TARGET else 1.0 for c in sel["channels"]]

    def target_r2(model):
        z = (X.iloc[2400:].to_numpy() - model.mean_) / model.scale_
        zr = (model.reconstruct(X.iloc[2400:]) - model.mean_) / model.scale_
        return regression_metrics(z[:, [i]], zr[:, [i]])["r2"]

    plain = SDAE(**hp, seed=0).fit(X.iloc[:2400])
    weighted = SDAE(**hp, seed=0, channel_weights=weights).fit(X.iloc[:2400])
    assert 1 - target_r2(weighted) < 0.7 * (1 - target_r2(plain))  # measured: 0.0059 vs 0.0114
    assert weighted.get_params()["channel_weights"] == weights


def test_weights_are_checked(small):
    df, sel = small
    X = df[sel["channels"]].iloc[:500]
    with pytest.raises(ValueError, match="sample_weight"):
        SDAE(**FAST).fit(X, sample_weight=np.ones(499))
    with pytest.raises(ValueError, match="sample_weight"):
        SDAE(**FAST).fit(X, sample_weight=np.zeros(500))
    with pytest.raises(ValueError, match="channel_weights"):
        SDAE(**FAST, channel_weights=[1.0, 2.0]).fit(X)


def test_stage_with_the_reward_spec_weighs_and_reports_the_limits(small, tmp_path):
    from conftest import toy_reward_spec

    df, sel = small
    toy = toy_reward_spec(df.iloc[:2400], SAFETY, target=TARGET)
    H = df.iloc[:2400][list(SAFETY.values())].to_numpy()
    high = np.array([s == "high" for s in toy.sides])
    # thresholds at mean ± 1 std, so the 600 held-out rows cross some
    spec = dataclasses.replace(toy, threshold=np.where(high, H.mean(0) + H.std(0), H.mean(0) - H.std(0)))
    spec.save(tmp_path / "spec.json")
    inputs = write_clean(tmp_path / "clean", df, TARGET, ACTION)
    (tmp_path / "selected.json").write_text(json.dumps(sel))
    inputs = {**inputs, "selected": tmp_path / "selected.json", "reward": tmp_path / "spec.json"}
    lines = []
    params = parse(Params, {**FAST, "focus_weight": 10.0, "tail_weight": 4.0})
    res = run(inputs, tmp_path / "sdae", params, log=lines.append)
    m = json.loads((tmp_path / "sdae" / "metrics.json").read_text())
    lim = m["limits"]
    assert lim["focus_channels"] == [*SAFETY.values(), TARGET]
    assert set(lim["r2"]) == set(lim["focus_channels"]) and lim["r2_min"] == min(lim["r2"].values())
    # the fidelity is the held-out rows' own count, recomputed here from the saved model
    model = SDAE.load(tmp_path / "sdae" / "model.pt")
    n_train = m["n_train"]
    held = df[sel["channels"]].iloc[n_train:]
    logged = held[list(SAFETY.values())].to_numpy()
    seen = model.reconstruct(held)[:, [sel["channels"].index(c) for c in SAFETY.values()]]
    v, s = spec.violations(logged), spec.violations(seen)
    for j, concern in enumerate(SAFETY):
        d = lim["decoded"][concern]
        hits = (v[:, j] & s[:, j]).sum()
        assert (d["logged"], d["seen"], d["hits"]) == (v[:, j].sum(), s[:, j].sum(), hits)
    assert lim["decoded"]["any"]["logged"] > 0
    # the reference: each held-out run of the logs through a centred 3-s median (1 or 2 rows at its ends)
    runs = read_clean_logs(inputs["logs"])["run"].to_numpy()[n_train:]
    med = np.empty_like(logged)
    for r in np.unique(runs):
        idx = np.flatnonzero(runs == r)
        for k, i in enumerate(idx):
            med[i] = np.median(logged[idx[max(k - 1, 0) : k + 2]], axis=0)
    m3 = spec.violations(med)
    for j, concern in enumerate(SAFETY):
        assert lim["logs_median_3s"][concern]["hits"] == (v[:, j] & m3[:, j]).sum()
    assert "limits_logs_median_3s_recall_min" in res.metrics
    assert res.metrics["limits_r2_min"] == lim["r2_min"]
    assert "limits_decoded_recall_density" in res.metrics
    weights = m["params"]["channel_weights"]
    assert [w for w, c in zip(weights, sel["channels"]) if c in lim["focus_channels"]] == [10.0] * 6
    assert any("near a safety limit" in s for s in lines)
    assert any("seen after decoding" in s and "centred 3-s median" in s for s in lines)


def test_without_the_reward_spec_only_the_target_is_weighted(small, tmp_path):
    df, sel = small
    lines = []
    run_sdae(tmp_path / "clean", df, sel, tmp_path / "sdae", {**FAST, "tail_weight": 2.0}, log=lines.append)
    m = json.loads((tmp_path / "sdae" / "metrics.json").read_text())
    weights = dict(zip(sel["channels"], m["params"]["channel_weights"]))
    assert weights[TARGET] == Params().focus_weight == 5.0
    assert sum(w == 1.0 for w in weights.values()) == len(weights) - 1
    assert m["limits"]["focus_channels"] == [TARGET] and "decoded" not in m["limits"]
    assert any("not weighted (tail_weight)" in s for s in lines)


def test_explicit_channels_are_carried_beside_the_code_and_read_back_exactly(small, tmp_path):
    """``explicit``: encode appends the standardised channels, decode returns them, eq. 8 leaves them out."""
    df, sel = small
    X = df[sel["channels"]]
    carried = [TARGET, *SAFETY.values()][:3]
    model = SDAE(**dict(FAST, finetune_epochs=5), explicit=carried, seed=3).fit(X.iloc[:2400])
    assert model.n_codes == 5 + 3
    codes = model.encode(X)
    idx = [sel["channels"].index(c) for c in carried]
    z = ((X.to_numpy() - model.mean_) / model.scale_)[:, idx]
    np.testing.assert_array_equal(codes[:, 5:], z)
    rec = model.decode(codes)
    np.testing.assert_allclose(rec[:, idx], X.to_numpy()[:, idx], rtol=1e-12, atol=1e-12)  # float64
    # the other channels come from the decoder of the learned code alone
    other = codes.copy()
    other[:, 5:] = 0.0
    rest = [i for i in range(X.shape[1]) if i not in idx]
    np.testing.assert_array_equal(model.decode(other)[:, rest], rec[:, rest])
    loaded = SDAE.load(model.save(tmp_path / "model.pt"))
    assert loaded.explicit == tuple(carried) and np.array_equal(loaded.encode(X), codes)
    with pytest.raises(ValueError, match="expected codes with 8 elements"):
        model.decode(codes[:, :5])
    with pytest.raises(ValueError, match="not among the SDAE's inputs"):
        SDAE(**FAST, explicit=["no_such_channel"]).fit(X.iloc[:100])


def test_the_safety_decoder_reads_explicit_channels_and_decodes_the_others(small):
    """The learned env's cut-down decoder equals SDAE.decode, with some channels explicit and some not."""
    from pplc.envs.world import SafetyDecoder

    df, sel = small
    X = df[sel["channels"]]
    carried = list(SAFETY.values())[:2]
    model = SDAE(**dict(FAST, finetune_epochs=3), explicit=carried, seed=3).fit(X.iloc[:2400])
    wanted = [*carried, TARGET, list(SAFETY.values())[3]]  # two read, two decoded
    dec = SafetyDecoder(model, wanted)
    codes = model.encode(X.iloc[:200])
    ref = model.decode(codes)[:, [sel["channels"].index(c) for c in wanted]]
    got = dec(torch.from_numpy(codes.astype(np.float32)))
    np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-9)
    only_read = SafetyDecoder(model, carried)
    assert only_read.decoded == []
    np.testing.assert_allclose(only_read(torch.from_numpy(codes.astype(np.float32))), ref[:, :2], rtol=1e-6)


def test_stage_carrying_the_focus_channels_writes_the_longer_code(small, tmp_path):
    """carry_focus: the codes hold the target and the safety channels beside the learned code."""
    from conftest import toy_reward_spec

    df, sel = small
    toy_reward_spec(df.iloc[:2400], SAFETY, target=TARGET).save(tmp_path / "spec.json")
    inputs = write_clean(tmp_path / "clean", df, TARGET, ACTION)
    (tmp_path / "selected.json").write_text(json.dumps(sel))
    inputs = {**inputs, "selected": tmp_path / "selected.json", "reward": tmp_path / "spec.json"}
    lines = []
    params = parse(Params, {**FAST, "finetune_epochs": 3, "carry_focus": True})
    run(inputs, tmp_path / "sdae", params, log=lines.append)
    m = json.loads((tmp_path / "sdae" / "metrics.json").read_text())
    focus = [*SAFETY.values(), TARGET]
    assert m["code_dim"] == 5 and m["n_codes"] == 11
    assert m["explicit"] == {f"code_{5 + j}": c for j, c in enumerate(focus)}
    codes = pd.read_parquet(tmp_path / "sdae" / "codes.parquet")
    assert [c for c in codes.columns if c.startswith("code_")] == [f"code_{i}" for i in range(11)]
    model = SDAE.load(tmp_path / "sdae" / "model.pt")
    clean = pd.read_parquet(inputs["logs"]).set_index("timestamp")
    x = clean.loc[codes["timestamp"], TARGET].to_numpy()
    i = sel["channels"].index(TARGET)
    np.testing.assert_allclose(codes["code_10"] * model.scale_[i] + model.mean_[i], x, rtol=1e-12, atol=1e-12)
    assert all(m["physical"][c]["r2"] > 0.999999 for c in focus)  # read back, not decoded
    assert any("carried beside the 5-element learned code" in s for s in lines)


def test_tradeoff_script_runs_the_stage_for_each_setting(small, tmp_path):
    """scripts/sdae_tradeoff.py as a user runs it: one row per setting, each the stage's own metrics."""
    import subprocess
    import sys

    import yaml
    from conftest import toy_reward_spec

    df, sel = small
    root = tmp_path / "results"
    write_clean(root / "clean", df, TARGET, ACTION, SAFETY)
    (root / "screen").mkdir()
    (root / "screen/selected.json").write_text(json.dumps(sel))
    (root / "reward").mkdir()
    toy_reward_spec(df.iloc[:2400], SAFETY, target=TARGET).save(root / "reward/spec.json")
    base = {k: list(v) if isinstance(v, tuple) else v for k, v in FAST.items()}
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"seed": 3, "sdae": base}))
    script = Path(__file__).resolve().parent.parent / "scripts" / "sdae_tradeoff.py"
    cmd = [sys.executable, str(script), "--results", str(root), "--config", str(tmp_path / "config.yaml")]
    cmd += ["--try", "focus_weight=1,tail_weight=0", "--try", "focus_weight=10", "--threads", "1"]
    cmd += ["--json", str(tmp_path / "rows.json")]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rows = json.loads((tmp_path / "rows.json").read_text())
    assert [r["setting"] for r in rows] == ["focus_weight=1,tail_weight=0", "focus_weight=10"]
    assert len(done.stdout.strip().splitlines()) == 2
    # the second row is what the stage itself writes for that setting
    inputs = {
        "logs": root / "clean/logs.parquet",
        "selected": root / "screen/selected.json",
        "channels": root / "clean/channels.csv",
        "reward": root / "reward/spec.json",
    }
    params = parse(Params, {**base, "focus_weight": 10})
    run(inputs, tmp_path / "direct", params, seed=3, threads=1, log=lambda _: None)
    m = json.loads((tmp_path / "direct/metrics.json").read_text())
    assert rows[1]["mean_r2"] == m["r2"] and rows[1]["focus_r2_min"] == m["limits"]["r2_min"]
    # a missing input is one line naming the file
    bad = subprocess.run([*cmd[:3], str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "logs.parquet" in bad.stderr and "Traceback" not in bad.stderr


def test_stage_with_the_line_memory_writes_it_after_the_code(small, tmp_path):
    """line_memory: the codes end with M1 of the target per run, its tau chosen by M2 on the training rows."""
    from pplc.line_memory import exponential_mean

    df, sel = small
    inputs = write_clean(tmp_path / "clean", df, TARGET, ACTION, safety=SAFETY)
    (tmp_path / "selected.json").write_text(json.dumps(sel))
    inputs = {**inputs, "selected": tmp_path / "selected.json"}
    lines = []
    run(
        inputs,
        tmp_path / "sdae",
        parse(Params, {**FAST, "finetune_epochs": 2, "line_memory": True}),
        log=lines.append,
    )
    model = SDAE.load(tmp_path / "sdae" / "model.pt")
    lm = model.line_memory_
    assert lm is not None and lm.channel == TARGET and model.n_state == model.n_codes + 1
    assert str(int(lm.tau_s)) == max(lm.r2, key=lm.r2.get)
    codes = pd.read_parquet(tmp_path / "sdae" / "codes.parquet")
    assert list(codes.columns[-2:]) == ["line_memory", ACTION]
    clean = pd.read_parquet(inputs["logs"]).set_index("timestamp").loc[codes["timestamp"]]
    i = model.channels_.index(TARGET)
    z = (clean[TARGET].to_numpy() - model.mean_[i]) / model.scale_[i]
    np.testing.assert_allclose(codes["line_memory"], exponential_mean(z, codes["run"].to_numpy(), lm.tau_s))
    state = codes[[c for c in codes.columns if c.startswith("code_")] + ["line_memory"]].to_numpy()
    np.testing.assert_allclose(model.decode(state[:5]), model.decode(state[:5, :-1]))
    assert json.loads((tmp_path / "sdae" / "metrics.json").read_text())["line_memory"]["tau_s"] == lm.tau_s
    assert any("line memory of" in s for s in lines)
