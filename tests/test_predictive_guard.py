"""The predictive guard: the line model's memory features, its fit and calibration, and the guard itself."""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest
from conftest import run_pplc, toy_reward_spec, write_clean
from test_pi import TRUE, _pi, step_input

from pplc.controller.forecast import LineForecast, LineState
from pplc.controller.predictive import PredictiveGuard
from pplc.io import read_json
from pplc.runs import leading_mean, trailing_mean

SAFETY = {
    "density": "density_t_m3",
    "cutter_current": "cutter_a",
    "pump_current": "pump_a",
    "vacuum": "vacuum_kpa",
    "velocity": "velocity_m_s",
}
LINE_S = 300  # the synthetic line's transit time


def line_logs(n: int = 12_000, seed: int = 0) -> pd.DataFrame:
    """A dredger whose velocity falls with the mean concentration of the last LINE_S seconds."""
    rng = np.random.default_rng(seed)
    u = step_input(n, seed, hold=(60, 400))
    cv = TRUE.simulate(u, TRUE.offset + TRUE.gain * u[0]) + rng.normal(0, 0.2, n)
    line = pd.Series(cv).rolling(LINE_S, min_periods=1).mean().to_numpy()
    return pd.DataFrame(
        {
            "timestamp": pd.Timestamp("2024-05-01") + pd.to_timedelta(np.arange(n), unit="s"),
            "segment": 0,
            "cv_pct": cv,
            "swing_m_min": u,
            "density_t_m3": 1.025 + cv / 100 * 1.625 + rng.normal(0, 0.003, n),
            "cutter_a": 90 + 4 * u + rng.normal(0, 2, n),
            "pump_a": 140 + 0.8 * line + rng.normal(0, 1, n),
            "vacuum_kpa": 30 + 1.5 * cv + rng.normal(0, 0.5, n),
            "velocity_m_s": 5.4 - 0.05 * line + rng.normal(0, 0.01, n),
        }
    )


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    folder = tmp_path_factory.mktemp("line")
    paths = write_clean(folder, line_logs(), target="cv_pct", action="swing_m_min", safety=SAFETY)
    frame = pd.read_parquet(paths["logs"])
    train = frame[frame["split"] == "train"]
    spec = toy_reward_spec(train, SAFETY)
    cut = int(0.75 * len(train))
    model = LineForecast.fit(
        train.iloc[:cut], spec.channels, spec.concerns, spec.sides, "cv_pct", "swing_m_min"
    ).calibrate(train.iloc[cut:])
    return model, frame, spec, paths


# --------------------------------------------------------------------------- the memory features
def test_trailing_and_leading_means_are_the_hand_computed_ones():
    x = np.arange(10, dtype=float) ** 2
    run = np.array([0] * 6 + [1] * 4)
    trail = trailing_mean(x, run, 3)
    assert np.isnan(trail[:2]).all() and np.isnan(trail[6:8]).all()  # the window leaves the run
    assert trail[2] == pytest.approx((0 + 1 + 4) / 3) and trail[5] == pytest.approx((9 + 16 + 25) / 3)
    assert trail[9] == pytest.approx((49 + 64 + 81) / 3)
    lead = leading_mean(x, run, 2)
    assert (
        lead[0] == pytest.approx((1 + 4) / 2)
        and np.isnan(lead[4])
        and lead[6] == pytest.approx((49 + 64) / 2)
    )
    x[4] = np.nan  # a NaN spoils the windows that hold it, and only those
    trail = trailing_mean(x, run, 3)
    assert np.isnan(trail[4:6]).all() and trail[3] == pytest.approx((1 + 4 + 9) / 3)


def test_the_online_state_holds_the_line_as_a_hand_computation(fitted):
    model = fitted[0]
    rng = np.random.default_rng(1)
    state = LineState(model, min_rows=1)
    cv, sp = rng.uniform(5, 25, 2000), rng.uniform(0, 15, 2000)
    y = rng.normal(size=(2000, 5))
    for i in range(2000):
        state.push(cv[i], sp[i], y[i])
    now = state.now()
    W = model.memory_s
    window = cv[-W:]
    assert now["cv"] == cv[-1]
    assert now["cv_w"] == pytest.approx(window.mean())
    for j, lead in enumerate(model.leads_s):
        assert now["oldest"][j] == pytest.approx(window[:lead].mean())
    ym, sm = cv[-model.yield_window_s :].mean(), sp[-model.yield_window_s :].mean()
    assert now["kappa"] == pytest.approx(np.clip(ym / sm, *model.yield_range))
    # F4: the mean residual of F1 over the last bias_window_s seconds, each with its own W-s window
    b = model.bias_window_s
    cvw = np.array([cv[len(cv) - b + i - W + 1 : len(cv) - b + i + 1].mean() for i in range(b)])
    X = np.stack([np.ones(b), cv[-b:], cvw, sp[-b:]], axis=1)
    assert now["bias"] == pytest.approx((y[-b:] - X @ model.coef.T).mean(axis=0))


def test_a_non_finite_reading_repeats_the_last_one(fitted):
    state = LineState(fitted[0], min_rows=1)
    state.push(10.0, 5.0, np.ones(5))
    state.push(math.nan, 6.0, [np.nan, 2, 2, 2, 2])
    assert state.n == 2 and state.now()["cv"] == 10.0
    empty = LineState(fitted[0], min_rows=1)
    empty.push(math.nan, 5.0, np.ones(5))  # nothing to repeat yet: not taken in
    assert empty.n == 0 and not empty.ready


# --------------------------------------------------------------------------- fit and calibration
def test_the_fit_finds_the_lines_memory_and_the_velocity_falls_with_the_setpoint(fitted):
    model, frame, spec, _ = fitted
    assert model.memory_s in (240, 360)  # the candidates around the true 300 s
    now = {
        "cv": 10.0,
        "cv_w": 10.0,
        "kappa": model.yield_default,
        "oldest": np.full(5, 10.0),
        "bias": np.zeros(5),
    }
    v = model.predict(now, [2.0, 8.0, 14.0])[list(spec.concerns).index("velocity")]
    assert (np.diff(v[-1]) < 0).all()  # at the longest lead, a faster swing leaves a slower flow


def test_the_margins_cover_the_held_out_rows_as_calibrated(fitted):
    model, frame, _, _ = fitted
    test = frame[frame["split"] == "test"]
    score = model.score(test, every=1)
    checked = model.checked
    assert checked[list(model.concerns).index("velocity")].any()
    for k, concern in enumerate(model.concerns):
        for j, lead in enumerate(model.leads_s):
            if checked[k, j]:
                assert score[f"covered_{concern}_{lead}s"] >= model.coverage - 0.05
    assert (model.margin >= 0).all()


def test_the_file_round_trip(fitted, tmp_path):
    model = fitted[0]
    again = LineForecast.from_dict(model.to_dict())
    assert again.to_dict() == model.to_dict()
    assert np.array_equal(again.coef, model.coef) and np.array_equal(again.checked, model.checked)
    with pytest.raises(ValueError, match="not a line forecast"):
        LineForecast.from_dict({"format": "other"})


def test_the_stage_writes_the_model_and_its_held_out_figures(fitted, tmp_path):
    _, frame, spec, paths = fitted
    spec_path = tmp_path / "spec.json"
    spec.save(spec_path)
    out = tmp_path / "forecast"
    res = run_pplc("forecast", paths["logs"], paths["channels"], spec_path, out, "--min-r2", "0.3")
    assert res.returncode == 0, res.stderr
    assert "the line's memory" in res.stderr
    metrics = read_json(out / "metrics.json")
    assert metrics["memory_s"] in (240, 360) and any(c.startswith("velocity") for c in metrics["checked"])
    assert LineForecast.from_dict(read_json(out / "model.json")).memory_s == metrics["memory_s"]


def test_calibration_runs_too_short_for_the_memory_and_lead_are_one_clear_line(fitted, tmp_path):
    _, _, spec, paths = fitted
    spec_path = tmp_path / "spec.json"
    spec.save(spec_path)
    out = tmp_path / "forecast"
    # 2 % of the training rows: a few hundred seconds, less than the memory and the 300 s lead
    res = run_pplc(
        "forecast", paths["logs"], paths["channels"], spec_path, out, "--calibration-share", "0.02"
    )
    assert res.returncode == 2 and "Traceback" not in res.stderr
    line = res.stderr.strip().splitlines()[-1]
    assert str(paths["logs"]) in line and "forecast.calibration_share" in line
    assert re.search(r"the longest run of the \d+ calibration rows is \d+ s, .* need \d+ s", line)
    assert not (out / "model.json").exists()


# --------------------------------------------------------------------------- the guard
def _guarded(model, spec, velocity_threshold=None):
    thresholds = np.array(spec.threshold, dtype=float)
    if velocity_threshold is not None:  # only the line's velocity can stop it
        thresholds[:] = np.inf
        thresholds[list(spec.concerns).index("velocity")] = velocity_threshold
    inner = _pi(goal=30.0)  # a PI pushing for a concentration the line cannot carry
    return PredictiveGuard(inner, model, thresholds, min_rows=60)


_JITTER = np.random.default_rng(3)


def _row(cv, u, vel, t):
    j = _JITTER.normal(0, 1e-4, 4)  # live sensors: never stuck
    return {"cv_pct": cv, "swing_m_min": u, "density_t_m3": 1.2 + j[0], "cutter_a": 120.0 + j[1],
            "pump_a": 150.0 + j[2], "vacuum_kpa": 40.0 + j[3], "velocity_m_s": vel,
            "timestamp": float(t)}  # fmt: skip


def test_it_caps_where_the_line_will_fill_and_never_raises(fitted):
    model, _, spec, _ = fitted
    guard = _guarded(model, spec, velocity_threshold=4.6)
    guard.reset(10.0)
    bare = _pi(goal=30.0)
    bare.reset(10.0)
    line, reasons, out_guard, out_bare = [], [], [], []
    cv = 12.0
    for t in range(900):
        line.append(cv)
        vel = 5.4 - 0.05 * np.mean(line[-LINE_S:])
        row = _row(cv, guard.inner.actuator.previous or 10.0, vel, t)
        g, reason = guard.act(row)
        b, _ = bare.act(row)
        assert g <= guard.proposed  # never above what the PI asked for
        out_guard.append(g)
        out_bare.append(b)
        reasons.append(reason)
        cv = cv + (TRUE.offset + TRUE.gain * g - cv) / TRUE.tau_s
    acted = [r for r in reasons if r.startswith("guard:")]
    assert acted and guard.seconds_acted == len(acted) and guard.interventions >= 1
    # the history holds the setpoint in force at each row: the output for the row before, capped
    assert guard.state._recent(guard.state._s, 300).tolist() == out_guard[-301:-1]
    assert "velocity" in acted[0]
    assert max(out_guard[600:]) < max(out_bare[600:])


def test_it_never_raises_the_setpoint_nor_returns_nan_on_fuzzed_rows(fitted):
    model, _, spec, _ = fitted
    guard = _guarded(model, spec, velocity_threshold=4.9)
    guard.reset(8.0)
    rng = np.random.default_rng(7)
    low, high = guard.limits
    names = ["cv_pct", "swing_m_min", *SAFETY.values()]
    acted = 0
    for t in range(10_000):
        row = {
            n: float(v)
            for n, v in zip(names, rng.normal([15, 8, 1.2, 120, 150, 40, 4.9], [8, 6, 0.1, 30, 20, 10, 0.4]))
        }
        k = rng.integers(0, 12)
        if k == 0:
            row[names[rng.integers(len(names))]] = rng.choice(
                [math.nan, math.inf, -math.inf, "x", None, 1e300]
            )
        elif k == 1:
            row.pop(names[rng.integers(len(names))])
        row["timestamp"] = float(t) if rng.integers(0, 20) else rng.choice([math.nan, "later", t - 5.0])
        speed, reason = guard.act(row)
        assert isinstance(speed, float) and math.isfinite(speed) and low <= speed <= high and reason
        assert speed <= guard.proposed  # never above what the wrapped controller asked for
        acted += reason.startswith("guard:")
    assert acted > 0  # the fuzzed rows did reach the guard's cap
    for junk in (None, "x", {}, {"cv_pct": "nan"}):
        speed, _ = guard.act(junk)
        assert math.isfinite(speed)
