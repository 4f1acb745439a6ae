"""SOM indicator extraction (source §4.3.1, eq. 11-13, Table 3) on small synthetic dredger logs.

``dredger_logs`` and ``write_clean_dir`` build a clean-stage folder with the
embedded dredger's channel names; ``test_reward`` uses them too.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from minisom import MiniSom

from pplc.io import write_json
from pplc.params import parse
from pplc.runs import chronological_split, run_ids
from pplc.som import SOM, best_matching_units, contribution_degrees
from pplc.som import stage as som_stage

TARGET = "slurry_cv_pct"
ACTION = "swing_speed_setpoint_m_min"
SAFETY = {
    "density": "mixture_density_t_m3",
    "cutter_current": "cutter_motor_current_a",
    "pump_current": "ladder_pump_motor_current_a",
    "vacuum": "suction_vacuum_kpa",
    "velocity": "flow_velocity_m_s",
}
ALARMS = {  # channel: (alarm_low, alarm_high)
    "mixture_density_t_m3": (np.nan, 1.45),
    "cutter_motor_current_a": (np.nan, 170.0),
    "ladder_pump_motor_current_a": (np.nan, 180.0),
    "suction_vacuum_kpa": (np.nan, 65.0),
    "flow_velocity_m_s": (4.2, np.nan),
}
UNITS = {
    TARGET: "%",
    ACTION: "m/min",
    "mixture_density_t_m3": "t/m3",
    "cutter_motor_current_a": "A",
    "ladder_pump_motor_current_a": "A",
    "suction_vacuum_kpa": "kPa",
    "flow_velocity_m_s": "m/s",
    "cv_noisy_copy_pct": "%",
    "air_temp_degc": "degC",
    "noise_a": "",
    "noise_b": "",
}


def _smooth(x: np.ndarray, tau: float) -> np.ndarray:
    a = 1.0 / tau
    out = np.empty_like(x)
    acc = x[0]
    for i, v in enumerate(x):
        acc += a * (v - acc)
        out[i] = acc
    return out


def dredger_logs(n: int = 4000, seed: int = 0, gap_at: int | None = None) -> pd.DataFrame:
    """A dredger-like clean log: swing drives Cv with a lag; safety channels follow Cv; noise channels.

    Two segments (a 60-s gap at ``gap_at``, default ``n // 2``), an aggressive
    stretch that pushes density, vacuum and pump current past their alarms,
    and a hard lens that overloads the cutter.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n, dtype=float)
    swing = 11 + 3.5 * np.sin(2 * np.pi * t / 90) + 1.5 * np.sin(2 * np.pi * t / 700) + rng.normal(0, 0.3, n)
    push = np.exp(-0.5 * ((t - 0.3 * n) / max(0.02 * n, 150)) ** 2)  # an aggressive stretch
    swing = np.clip(swing + 8 * push, 0, 25)
    cv = 3 + 1.1 * _smooth(np.roll(swing, 10), 8.0) + rng.normal(0, 0.4, n)
    hard = 1 + 0.5 * np.exp(-0.5 * ((t - 0.75 * n) / max(0.01 * n, 60)) ** 2)  # a hard lens
    df = pd.DataFrame(
        {
            TARGET: cv,
            ACTION: swing,
            "mixture_density_t_m3": 1.025 + cv / 100 * 1.625 + rng.normal(0, 0.004, n),
            "cutter_motor_current_a": 60 + 5.0 * swing * hard + rng.normal(0, 3, n),
            "ladder_pump_motor_current_a": 140 + 1.3 * cv + rng.normal(0, 1.5, n),
            "suction_vacuum_kpa": 25 + 1.45 * cv + rng.normal(0, 1.0, n),
            "flow_velocity_m_s": 5.8 - 0.05 * cv + rng.normal(0, 0.03, n),
            "cv_noisy_copy_pct": cv + rng.normal(0, 1.5, n),
            "air_temp_degc": 15 + np.cumsum(rng.normal(0, 0.01, n)),
            "noise_a": rng.normal(0, 1, n),
            "noise_b": rng.uniform(0, 1, n),
        }
    )
    gap_at = n // 2 if gap_at is None else gap_at
    seconds = np.where(t < gap_at, t, t + 60)
    df.insert(0, "segment", (t >= gap_at).astype(np.int64))
    df.insert(0, "timestamp", pd.Timestamp("2024-05-01 06:00:00") + pd.to_timedelta(seconds, unit="s"))
    df["timestamp"] = df["timestamp"].astype("datetime64[ns]")
    return df


def write_clean_dir(
    root, df: pd.DataFrame, alarms: dict | None = None, channels: list | None = None, train_fraction=0.8
):
    """Write ``root/clean/{logs.parquet,channels.csv}`` as ingest would, and ``root/screen/selected.json``.

    Returns the inputs of the som and reward stages.
    """
    alarms = ALARMS if alarms is None else alarms
    clean = root / "clean"
    clean.mkdir(parents=True, exist_ok=True)
    split = chronological_split(len(df), train_fraction)
    df = df.copy()
    df.insert(2, "split", split)
    df.insert(3, "run", run_ids(df["segment"].to_numpy(), split))
    df.to_parquet(clean / "logs.parquet", index=False)
    concern_of = {ch: c for c, ch in SAFETY.items()}
    rows = []
    for name in df.columns[4:]:
        role = (
            "target"
            if name == TARGET
            else "action"
            if name == ACTION
            else "safety"
            if name in concern_of
            else ""
        )
        lo, hi = alarms.get(name, (np.nan, np.nan))
        rows.append(
            {
                "name": name,
                "unit": UNITS.get(name, ""),
                "subsystem": "test",
                "description": name.replace("_", " "),
                "alarm_low": lo,
                "alarm_high": hi,
                "role": role,
                "concern": concern_of.get(name, ""),
            }
        )
    pd.DataFrame(rows).to_csv(clean / "channels.csv", index=False)
    if channels is None:
        channels = [TARGET, *[c for c in df.columns[4:] if c not in (TARGET, ACTION)]]
    selected = {"target": TARGET, "action": ACTION, "channels": channels, "safety": SAFETY}
    write_json(root / "screen" / "selected.json", selected)
    return {
        "logs": clean / "logs.parquet",
        "channels": clean / "channels.csv",
        "selected": root / "screen" / "selected.json",
    }


def run_som(inputs, outdir, params=None, seed=0, log=lambda _: None):
    return som_stage.run(inputs, outdir, parse(som_stage.Params, params or {}, "som"), seed=seed, log=log)


FAST = {"rows": 8, "cols": 8, "sigma": 2.0, "iterations": 3000, "top_k": 5}


# --------------------------------------------------------------------------- #
def test_cosine_winner_agrees_with_minisom():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(300, 4))
    m = MiniSom(6, 5, 4, sigma=1.5, learning_rate=0.5, activation_distance="cosine", random_seed=1)
    m.pca_weights_init(X)
    m.train(X, 500, random_order=True)
    W = m.get_weights()
    ours = best_matching_units(W, X, k=1)[0]
    theirs = np.array([np.ravel_multi_index(m.winner(x), (6, 5)) for x in X])
    np.testing.assert_array_equal(ours, theirs)
    # eq. 11 by hand: the largest cosine similarity
    x = X[0]
    cos = (W.reshape(-1, 4) @ x) / (np.linalg.norm(W.reshape(-1, 4), axis=1) * np.linalg.norm(x))
    assert ours[0] == int(np.argmax(cos))
    # the second best is a different node with a cosine no larger than the best
    first, second = best_matching_units(W, X, k=2)
    assert np.all(first != second)


def test_som_is_deterministic_with_a_seed():
    X = dredger_logs(n=1500, seed=1)[[TARGET, "mixture_density_t_m3", "noise_a"]].to_numpy()
    a = SOM(rows=6, cols=6, iterations=800, seed=3).fit(X)
    b = SOM(rows=6, cols=6, iterations=800, seed=3).fit(X)
    c = SOM(rows=6, cols=6, iterations=800, seed=4).fit(X)
    np.testing.assert_array_equal(a.weights_, b.weights_)
    assert not np.array_equal(a.weights_, c.weights_)
    assert a.quantization_error(X) == b.quantization_error(X)
    assert a.hits(X).sum() == len(X)


def test_training_orders_the_map():
    """A trained map keeps neighbours together (low topographic error), its weights shuffled do not."""
    X = dredger_logs(n=1500, seed=1)[[TARGET, "mixture_density_t_m3", "noise_a"]].to_numpy()
    som = SOM(rows=6, cols=6, iterations=1500, seed=3).fit(X)
    shuffled = SOM(rows=6, cols=6, iterations=1, seed=3).fit(X)
    flat = som.weights_.reshape(-1, som.weights_.shape[2])
    shuffled.weights_ = np.random.default_rng(0).permutation(flat).reshape(som.weights_.shape)
    assert som.topographic_error(X) < 0.5 * shuffled.topographic_error(X)
    assert som.quantization_error(X) == pytest.approx(shuffled.quantization_error(X))  # same node set


def test_quantization_error_uses_the_cosine_winner():
    rng = np.random.default_rng(2)
    X = rng.normal(size=(200, 3))
    som = SOM(rows=4, cols=4, iterations=300, seed=0).fit(X)
    Z = som.normalize(X)
    flat = som.weights_.reshape(-1, 3)
    w = som.winners(X)
    expected = np.mean([np.linalg.norm(Z[i] - flat[w[i]]) for i in range(len(Z))])
    assert som.quantization_error(X) == pytest.approx(expected)


def test_contribution_degrees_by_hand():
    rng = np.random.default_rng(0)
    y = rng.normal(size=(3, 3))
    planes = np.stack([y, 2 * y + 1, -y, rng.normal(size=(3, 3))])
    deg = contribution_degrees(planes, np.ones((3, 3)), target_index=0)
    assert np.isnan(deg["contribution"][0])
    assert deg["plane_correlation"][1] == pytest.approx(1.0)
    assert deg["plane_correlation"][2] == pytest.approx(-1.0)
    s3 = abs(np.corrcoef(y.ravel(), planes[3].ravel())[0, 1])
    np.testing.assert_allclose(deg["contribution"][1:], np.array([1, 1, s3]) / (2 + s3))
    # nodes without hits do not count
    hits = np.ones((3, 3))
    hits[0, 0] = 0
    planes[3, 0, 0] = 1e6
    deg = contribution_degrees(planes, hits, target_index=0)
    mask = hits.ravel() > 0
    s3 = abs(np.corrcoef(y.ravel()[mask], planes[3].ravel()[mask])[0, 1])
    assert deg["similarity"][3] == pytest.approx(s3)


@pytest.fixture(scope="module")
def som_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("som")
    inputs = write_clean_dir(root, dredger_logs(n=4000, seed=0))
    res = run_som(inputs, root / "som", params=FAST, seed=0)
    return root, inputs, res


def test_run_som_writes_contributions_and_planes(som_run):
    root, _, res = som_run
    for key in ("quantization_error", "topographic_error", "n_channels", "fit_seconds"):
        assert key in res.metrics
    assert [p.name for p in res.artifacts] == ["contributions.csv", "planes.png"]
    for p in res.artifacts:
        assert p.exists() and p.stat().st_size > 0
    table = pd.read_csv(root / "som" / "contributions.csv")
    assert list(table.columns[:3]) == ["channel", "contribution", "rank"]
    assert TARGET not in set(table["channel"]) and ACTION not in set(table["channel"])
    assert table["contribution"].sum() == pytest.approx(1.0)
    assert (table["contribution"] >= 0).all()
    assert table["contribution"].is_monotonic_decreasing
    assert list(table["rank"]) == list(range(1, len(table) + 1))
    rank = dict(zip(table["channel"], table["rank"]))
    # a noisy copy of the target and the density rank above independent noise
    for related in ("cv_noisy_copy_pct", "mixture_density_t_m3"):
        for noise in ("noise_a", "noise_b"):
            assert rank[related] < rank[noise]
    assert table.loc[table["channel"] == "mixture_density_t_m3", "concern"].item() == "density"
    assert res.metrics["n_train"] == int(4000 * 0.8)  # ingest's split


def test_run_som_is_deterministic_and_subsamples(tmp_path, som_run):
    root, inputs, _ = som_run
    selected = json.loads((root / "screen" / "selected.json").read_text())
    assert selected["target"] == TARGET
    lines = []
    run_som(inputs, tmp_path / "a", FAST, seed=0, log=lines.append)
    a = pd.read_csv(tmp_path / "a" / "contributions.csv")
    b = pd.read_csv(root / "som" / "contributions.csv")
    pd.testing.assert_frame_equal(a, b)
    res = run_som(inputs, tmp_path / "c", {**FAST, "max_rows": 1000}, seed=0, log=lines.append)
    assert res.metrics["n_rows_fit"] == 1000
    assert any("subsampled 1000" in line for line in lines)
