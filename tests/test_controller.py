"""The deployable learned controller on raw rows: loading, guards, consistency with training, robustness.

The artefacts are tiny and built here (a small SDAE fitted on synthetic rows,
a random actor in the ``policy.pt`` format of :mod:`pplc.agents.stage`), so
the tests run on a clean clone without a workflow run.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from conftest import synthetic_logs, toy_reward_spec, write_clean
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pplc.controller import Controller, RowGuard
from pplc.controller.guard import CleaningParams, Verdict
from pplc.io import UserInputError, write_json
from pplc.line_memory import COLUMN as LINE_MEMORY
from pplc.line_memory import LineMemory

SAFETY = {
    "density": "density_t_m3",
    "cutter_current": "cutter_a",
    "pump_current": "pump_a",
    "vacuum": "vacuum_kpa",
    "velocity": "velocity_m_s",
}
SDAE_CHANNELS = ["cv_pct", *SAFETY.values(), "air_temp_degc", "gear_mode"]
WINDOW, CODE_DIM = 3, 3


def build_results(root: Path, n: int = 400, explicit=(), line_memory: bool = False) -> Path:
    """A results root with what the controllers read: clean logs, channels, report, SDAE, policy, spec.

    ``explicit``: channels the SDAE carries beside its code (the policy then acts on the longer code).
    ``line_memory``: the state ends with the target's line memory (tau 20 s).
    """
    import dataclasses

    from pplc.sdae.estimator import SDAE

    raw = synthetic_logs(n)
    frame = raw.rename(columns={"time": "timestamp"}).assign(segment=0)
    frame = frame[["timestamp", "segment", *[c for c in raw.columns if c != "time"]]]
    write_clean(root / "clean", frame, target="cv_pct", action="swing_m_min", safety=SAFETY)
    write_json(
        root / "clean/report.json",
        {
            "roles": {
                "timestamp": "timestamp",
                "target": "cv_pct",
                "action": "swing_m_min",
                "safety": SAFETY,
            },
            "params": {**dataclasses.asdict(CleaningParams()), "window": WINDOW, "train_fraction": 0.8},
        },
    )
    train = frame.iloc[: int(0.8 * n)]
    sdae = SDAE(
        hidden=(8,), code_dim=CODE_DIM, pretrain_epochs=0, finetune_epochs=2, batch_size=64, explicit=explicit
    )
    sdae.fit(train[SDAE_CHANNELS])
    if line_memory:
        k = sdae.channels_.index("cv_pct")
        sdae.line_memory_ = LineMemory("cv_pct", 20.0, float(sdae.mean_[k]), float(sdae.scale_[k]))
    sdae.save(root / "sdae/model.pt")
    n_codes = sdae.n_state
    columns = [f"code_{i}" for i in range(sdae.n_codes)] + ([LINE_MEMORY] if line_memory else [])
    gen = torch.Generator().manual_seed(0)
    sizes = [WINDOW * n_codes, 16, 16, 1]
    actor = {}
    for k, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        actor[f"{2 * k}.weight"] = torch.randn(b, a, generator=gen) / math.sqrt(a)
        actor[f"{2 * k}.bias"] = torch.randn(b, generator=gen) * 0.1
    policy = {
        "format": "pplc.policy",
        "version": 1,
        "algo": "td3",
        "seed": 0,
        "actor": actor,
        "hidden": [16, 16],
        "window": WINDOW,
        "code_dim": n_codes,
        "code_columns": columns,
        "obs_mean": torch.randn(n_codes, generator=gen) * 0.1,
        "obs_std": torch.rand(n_codes, generator=gen) + 0.5,
        "action": {
            "channel": "swing_m_min",
            "low_m_min": 0.0,
            "high_m_min": 20.0,
            "rate_limit_m_min_per_s": 2.0,
        },
    }
    (root / "agents/td3/seed0").mkdir(parents=True, exist_ok=True)
    torch.save(policy, root / "agents/td3/seed0/policy.pt")
    spec = toy_reward_spec(train, SAFETY)
    spec.save(root / "reward/spec.json")
    return root


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    return build_results(tmp_path_factory.mktemp("results"))


@pytest.fixture(scope="module")
def clean(results) -> pd.DataFrame:
    return pd.read_parquet(results / "clean/logs.parquet")


def rows_of(frame: pd.DataFrame) -> list[dict]:
    return frame.drop(columns=["segment", "split", "run"]).to_dict("records")


# --------------------------------------------------------------------------- loading
def test_load_reads_the_run(results):
    c = Controller.load(results)
    assert c.channels == SDAE_CHANNELS and c.window == WINDOW and c.limits == (0.0, 20.0)
    assert c.action_channel == "swing_m_min" and c.guard.cleaning == CleaningParams()


@pytest.mark.parametrize(
    "rel, stage",
    [
        ("agents/td3/seed0/policy.pt", "agent td3"),
        ("sdae/model.pt", "sdae"),
        ("clean/report.json", "ingest"),
        ("clean/logs.parquet", "ingest"),
    ],
)
def test_a_missing_file_names_it_and_its_stage(results, tmp_path, rel, stage):
    import shutil

    root = tmp_path / "r"
    shutil.copytree(results, root)
    (root / rel).unlink()
    with pytest.raises(UserInputError, match=rf"{rel}.*'{stage}' stage"):
        Controller.load(root)


def test_numpy_networks_match_sdae_encode_and_policy_forward(results, clean):
    from pplc.agents.networks import policy_forward
    from pplc.sdae.estimator import SDAE

    c = Controller.load(results)
    sdae = SDAE.load(results / "sdae/model.pt")
    X = clean[SDAE_CHANNELS].to_numpy(float)[:50]
    mine = np.stack([c.encode(x) for x in X])
    np.testing.assert_allclose(mine, sdae.encode(X), atol=1e-6)
    policy = torch.load(results / "agents/td3/seed0/policy.pt", weights_only=True)
    obs = np.random.default_rng(0).normal(size=(20, WINDOW * CODE_DIM)).astype(np.float32)
    ref = policy_forward(policy["actor"], obs).numpy()[:, 0]
    np.testing.assert_allclose([c.actor(o)[0] for o in obs], ref, atol=1e-6)


def test_with_explicit_channels_the_code_carries_them_as_sdae_encode_does(tmp_path):
    """An SDAE with explicit channels: the controller's code is [learned code, standardised channels]."""
    from pplc.sdae.estimator import SDAE

    root = build_results(tmp_path / "r", explicit=["cv_pct", SAFETY["vacuum"]])
    c = Controller.load(root)
    sdae = SDAE.load(root / "sdae/model.pt")
    X = pd.read_parquet(root / "clean/logs.parquet")[SDAE_CHANNELS].to_numpy(float)[:50]
    mine = np.stack([c.encode(x) for x in X])
    assert mine.shape == (50, CODE_DIM + 2)
    np.testing.assert_allclose(mine, sdae.encode(X), atol=1e-6)
    setpoint, _ = c.act(rows_of(pd.read_parquet(root / "clean/logs.parquet"))[0])
    assert math.isfinite(setpoint)


def test_with_a_line_memory_the_state_ends_with_m1_over_the_rows_read(tmp_path):
    """The controller's memory is the logs' column (M1 over the run), and primed rows advance it."""
    from pplc.sdae.estimator import SDAE

    root = build_results(tmp_path / "r", line_memory=True)
    sdae = SDAE.load(root / "sdae/model.pt")
    clean = pd.read_parquet(root / "clean/logs.parquet")
    expected = sdae.line_memory_.over_logs(clean["cv_pct"], np.zeros(len(clean)))
    c = Controller.load(root)
    assert c.line_memory == sdae.line_memory_
    for t, row in enumerate(rows_of(clean)[:60]):
        c.act(row)
        assert c._memory == pytest.approx(expected[t], rel=1e-6)
    assert c._history[-1, -1] == pytest.approx(expected[59], rel=1e-6)
    # primed on the first 40 rows (memory only), then shown the next 20: the same memory at row 59
    names = c.channel_names
    values = clean[[n for n in names if n in clean.columns]].to_numpy(float)
    primed = Controller.load(root)
    primed.reset()
    primed.prime(values[:40])
    assert primed._memory == pytest.approx(expected[39], rel=1e-6) and primed._filled == 0
    for t in range(40, 60):
        primed.act_array(values[t], float(t))
    assert primed._memory == pytest.approx(expected[59], rel=1e-6)


# --------------------------------------------------------------------------- consistency with training
def test_on_clean_rows_it_acts_as_the_policy_on_the_encoded_window(results, clean):
    """The action equals policy_forward on the window of SDAE codes standardised as the learned env does."""
    from pplc.agents.networks import policy_forward
    from pplc.envs.action import ActionMap
    from pplc.sdae.estimator import SDAE

    policy = torch.load(results / "agents/td3/seed0/policy.pt", weights_only=True)
    codes = torch.from_numpy(
        SDAE.load(results / "sdae/model.pt").encode(clean[SDAE_CHANNELS]).astype(np.float32)
    )
    amap = ActionMap(0.0, 20.0, 2.0)
    c = Controller.load(results)
    previous = None
    acted = 0
    for t, row in enumerate(rows_of(clean)):
        speed, reason = c.act(row)
        if t < WINDOW - 1:
            assert reason == f"warm-up {t + 1}/{WINDOW}"
            assert speed == pytest.approx(
                clean["swing_m_min"].iloc[0]
            )  # the operator's lever, held (bumpless)
        else:
            assert reason == "ok", (t, reason)
            window = codes[t - WINDOW + 1 : t + 1]
            obs = ((window - policy["obs_mean"]) / policy["obs_std"]).reshape(-1)
            a = float(policy_forward(policy["actor"], obs)[0])
            assert c.last_action == pytest.approx(a, abs=1e-5)
            assert speed == pytest.approx(float(amap.to_setpoint(a, previous)), abs=1e-4)
            acted += 1
        previous = speed
    assert acted == len(clean) - WINDOW + 1


def test_a_policy_with_a_decision_interval_is_asked_every_d_seconds(results, clean, tmp_path):
    """decision_s = 3: the action of the plain controller at the last decision, held for 3 seconds."""
    import shutil

    root = tmp_path / "r"
    shutil.copytree(results, root)
    path = root / "agents/td3/seed0/policy.pt"
    torch.save({**torch.load(path, weights_only=True), "decision_s": 3}, path)
    plain, every3 = Controller.load(results), Controller.load(root)
    assert every3.decision_s == 3 and plain.decision_s == 1
    decided = []
    for t, row in enumerate(rows_of(clean.iloc[:40])):
        plain.act(row)
        _, reason = every3.act(row)
        if t >= WINDOW - 1:
            assert reason == "ok"
            if (t - WINDOW + 1) % 3 == 0:
                decided.append(plain.last_action)
            assert every3.last_action == decided[-1]
    assert len(set(decided)) > 1


def test_the_fast_path_gives_the_same_answers(results, clean):
    names = ["swing_m_min", *reversed(SDAE_CHANNELS), "unused"]
    a, b = Controller.load(results), Controller.load(results, channel_names=names)
    frame = clean.assign(unused=1.0)
    t = frame["timestamp"].to_numpy("datetime64[ns]").astype(np.int64) / 1e9
    X = frame[names].to_numpy(float)
    for i, row in enumerate(rows_of(clean.iloc[:60])):
        assert a.act(row) == b.act_array(X[i], t[i])


# --------------------------------------------------------------------------- guards
def _stream(c, rows, start=0):
    return [c.act(r) for r in rows[start:]]


def test_a_short_dropout_holds_a_long_one_slows_down(results, clean):
    rows = rows_of(clean)
    c = Controller.load(results, safe_speed_m_min=2.0)
    for r in rows[:20]:
        c.act(r)
    held, reason = c.act({**rows[20], "vacuum_kpa": float("nan")})
    assert reason == "hold: invalid vacuum_kpa" and held == c.actuator.previous
    speed, reason = c.act({k: v for k, v in rows[21].items() if k != "pump_a"})
    assert reason == "hold: missing pump_a" and speed == held
    out = [c.act({**r, "vacuum_kpa": "bad"}) for r in rows[22:80]]
    reasons = [r for _, r in out]
    assert reasons[0].startswith("hold: invalid vacuum_kpa")
    assert "slow: invalid vacuum_kpa" in reasons  # beyond max_interp_s (30 s) the hold ends
    speeds = np.array([s for s, _ in out])
    slowing = speeds[[r.startswith("slow") for r in reasons]]
    assert (np.diff(slowing) <= 1e-12).all() and slowing[-1] == pytest.approx(min(2.0, held))
    speed, reason = c.act(rows[80])
    assert reason == f"warm-up 1/{WINDOW}"  # the history restarted


def test_time_checks(results, clean):
    rows = rows_of(clean)
    c = Controller.load(results)
    for r in rows[:10]:
        c.act(r)
    last = c.actuator.previous
    assert c.act(rows[5]) == (last, "hold: non-increasing timestamp")
    assert c.act(rows[9]) == (last, "hold: non-increasing timestamp")
    assert c.act({**rows[10], "timestamp": "yesterday-ish"}) == (last, "hold: bad timestamp")
    assert c.act(rows[10])[1] == "ok"
    assert c.act(rows[12])[1] == "ok"  # a 2 s gap is bridged
    assert c.act(rows[60])[1] == f"warm-up 1/{WINDOW}"  # a 48 s gap cuts the series


def test_out_of_range_and_spikes(results, clean):
    rows = rows_of(clean)
    c = Controller.load(results)
    for r in rows[:30]:
        c.act(r)
    assert c.act({**rows[30], "cutter_a": 1e9})[1] == "hold: out of range cutter_a"
    lo, hi = c.guard.stats.lower[0], c.guard.stats.upper[0]
    now = rows[31]["cv_pct"]
    spike = lo + 0.01 * (hi - lo) if now - lo > hi - now else hi - 0.01 * (hi - lo)  # plausible, far off
    assert c.act({**rows[31], "cv_pct": spike})[1] == "hold: spike cv_pct"
    assert [c.act(r)[1] for r in rows[32:40]] == ["ok"] * 8


def test_a_stuck_sensor_slows_down(results, clean):
    rows = rows_of(clean)
    c = Controller.load(results)
    reasons = [c.act({**r, "cutter_a": 120.0})[1] for r in rows[:200]]
    assert reasons[-1] == "slow: stuck cutter_a"


def test_observe_and_take_over(results, clean):
    rows = rows_of(clean)
    a, b = Controller.load(results), Controller.load(results)
    for r in rows[:20]:
        a.act(r)
        b.observe(r)
    b.take_over(a.actuator.previous)
    assert b.actuator.previous == a.actuator.previous
    assert [a.act(r) for r in rows[20:40]] == [b.act(r) for r in rows[20:40]]


def test_guard_verdicts_directly(clean):
    g = RowGuard.fit(clean, ["cv_pct", "vacuum_kpa"])
    x = clean[["cv_pct", "vacuum_kpa"]].to_numpy(float)
    assert g.check(x[0], 0.0).verdict is Verdict.OK and g.check(x[1], 1.0).verdict is Verdict.OK
    assert g.check(x[2], 1.2).verdict is Verdict.SKIP  # the same second
    assert g.check(np.array([np.inf, x[2, 1]]), 2.0).verdict is Verdict.HOLD
    assert RowGuard.from_dict(g.to_dict()).to_dict() == g.to_dict()


# --------------------------------------------------------------------------- robustness (hypothesis)
junk = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e300, max_value=1e300),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.text(max_size=5),
    st.none(),
    st.booleans(),
    st.lists(st.floats(), max_size=2),
)
stamps = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**12), max_value=10**12),
    st.sampled_from(["2024-05-01T06:00:00", "", "nope", "1e99"]),
    st.none(),
    st.datetimes(),
)


def _row_strategy(channels):
    keys = st.sampled_from([*channels, "swing_m_min", "timestamp", "other"])
    return st.dictionaries(keys, st.one_of(junk, stamps), max_size=len(channels) + 3)


def _plausible_rows(channels, clean):
    """Rows near the training data (so the policy acts), with a few corrupted cells, and a drifting clock."""
    base = rows_of(clean)

    @st.composite
    def row(draw):
        r = dict(base[draw(st.integers(0, len(base) - 1))])
        for key in draw(st.lists(st.sampled_from([*channels, "timestamp"]), max_size=3)):
            if draw(st.booleans()):
                r.pop(key, None)
            else:
                r[key] = draw(st.one_of(junk, stamps))
        r["timestamp"] = r.get("timestamp") if draw(st.integers(0, 9)) == 0 else draw(st.integers(0, 10**5))
        return r

    return row()


def check_robust(controller, rows):
    low, high = controller.limits
    for row in rows:
        speed, reason = controller.act(row)
        assert isinstance(speed, float) and math.isfinite(speed) and low <= speed <= high, (row, speed)
        assert isinstance(reason, str) and reason


@pytest.fixture(scope="module")
def robust_controller(results):
    return Controller.load(results)


ROBUST = settings(max_examples=50, deadline=None, suppress_health_check=list(HealthCheck))


@ROBUST
@given(data=st.data())
def test_never_raises_nan_or_leaves_the_limits(robust_controller, clean, data):
    """About 10,000 rows in all: arbitrary junk, and plausible rows with corrupted cells and a jumpy clock."""
    c = robust_controller
    c.reset()
    rows = data.draw(st.lists(_row_strategy(SDAE_CHANNELS), min_size=50, max_size=80))
    rows += data.draw(st.lists(_plausible_rows(SDAE_CHANNELS, clean), min_size=100, max_size=140))
    check_robust(c, rows)
    for values in data.draw(st.lists(st.lists(junk, max_size=len(SDAE_CHANNELS) + 2), max_size=20)):
        speed, reason = c.act_array(values, data.draw(stamps))
        assert math.isfinite(speed) and 0.0 <= speed <= 20.0 and reason
    check_robust(c, [None, 3, "row", [1, 2], {"timestamp": 1.0}])
