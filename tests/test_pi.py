"""The PI baseline: FOPDT identification, SIMC tuning, tracking, overrides, anti-windup, files, robustness."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from conftest import toy_reward_spec, write_clean
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_controller import SAFETY, junk, stamps

from pplc.channels import read_channel_table
from pplc.controller import FOPDT, PIController, RowGuard, identify_fopdt
from pplc.controller.pi import Limit, simc
from pplc.envs.action import ActionMap
from pplc.reward.spec import RewardSpec

TRUE = FOPDT(gain=1.3, tau_s=25.0, theta_s=8.0, offset=2.0)


def step_input(n: int, seed: int = 0, hold=(30, 120)) -> np.ndarray:
    """Operator-like setpoints: a random level held for a random while."""
    rng = np.random.default_rng(seed)
    u = []
    while len(u) < n:
        u += [rng.uniform(4, 16)] * int(rng.integers(*hold))
    return np.array(u[:n])


def fopdt_logs(n: int = 4000, seed: int = 0) -> pd.DataFrame:
    """A clean log whose concentration is TRUE driven by step-like setpoints, with the safety channels."""
    rng = np.random.default_rng(seed)
    u = step_input(n, seed)
    cv = TRUE.simulate(u, TRUE.offset + TRUE.gain * u[0]) + rng.normal(0, 0.3, n)
    return pd.DataFrame(
        {
            "timestamp": pd.Timestamp("2024-05-01") + pd.to_timedelta(np.arange(n), unit="s"),
            "segment": 0,
            "cv_pct": cv,
            "swing_m_min": u,
            "density_t_m3": 1.025 + cv / 100 * 1.625 + rng.normal(0, 0.003, n),
            "cutter_a": 90 + 4 * u + rng.normal(0, 2, n),
            "pump_a": 140 + 0.8 * cv + rng.normal(0, 1, n),
            "vacuum_kpa": 30 + 1.5 * cv + rng.normal(0, 0.5, n),
            "velocity_m_s": 5.4 - 0.02 * cv + rng.normal(0, 0.02, n),
        }
    )


def spec_of(train: pd.DataFrame) -> RewardSpec:
    return toy_reward_spec(train, SAFETY)


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    folder = tmp_path_factory.mktemp("clean")
    paths = write_clean(folder, fopdt_logs(), target="cv_pct", action="swing_m_min", safety=SAFETY)
    frame = pd.read_parquet(paths["logs"])
    spec = spec_of(frame[frame["split"] == "train"])
    return PIController.fit(frame, spec, read_channel_table(paths["channels"]), max_delay_s=20), frame, spec


# --------------------------------------------------------------------------- identification and tuning
def test_identification_recovers_a_fopdt_system():
    u = step_input(6000, seed=1)
    rng = np.random.default_rng(1)
    y = TRUE.simulate(u, TRUE.offset + TRUE.gain * u[0]) + rng.normal(0, 0.3, len(u))
    run = np.repeat([0, 1, 2], 2000)  # three runs: no window crosses a cut
    model, info = identify_fopdt(u, y, run, max_delay_s=30)
    assert model.gain == pytest.approx(TRUE.gain, rel=0.05)
    assert model.tau_s == pytest.approx(TRUE.tau_s, rel=0.1)
    assert abs(model.theta_s - TRUE.theta_s) <= 1
    assert model.offset == pytest.approx(TRUE.offset, abs=0.5)
    assert info["output_error_r2"] > 0.9 and info["arx_delay_s"] in range(5, 12)


def test_simc_rules():
    t = simc(FOPDT(2.0, 30.0, 10.0), filter_s=0.0)
    assert t.tau_c_s == 10.0 and t.gain == pytest.approx(30.0 / (2.0 * 20.0)) and t.integral_s == 30.0
    t = simc(FOPDT(2.0, 300.0, 10.0), tau_c_s=5.0, filter_s=4.0)  # the filter adds half itself to theta
    assert t.theta_eff_s == 12.0 and t.gain == pytest.approx(300.0 / (2.0 * 17.0)) and t.integral_s == 68.0


def test_fit_on_the_training_split(fitted):
    pi, frame, spec = fitted
    assert pi.model.gain == pytest.approx(TRUE.gain, rel=0.1) and abs(pi.model.theta_s - TRUE.theta_s) <= 1
    train = frame[frame["split"] == "train"]
    assert train["cv_pct"].quantile(0.8) < pi.goal < train["cv_pct"].max()
    assert [lim.channel for lim in pi.overrides] == list(spec.channels)
    assert pi.overrides[4].side == "low" and pi.overrides[4].start > spec.threshold[4]
    assert pi.limits == (train["swing_m_min"].min(), train["swing_m_min"].max())
    assert pi.meta["train_rows"] == len(train)


def test_save_load_round_trip(fitted, tmp_path):
    pi, frame, _ = fitted
    path = pi.save(tmp_path / "pi.json")
    again = PIController.load(path)
    assert again.to_dict() == pi.to_dict()
    rows = frame.drop(columns=["segment", "split", "run"]).iloc[:200].to_dict("records")
    pi.reset()
    assert [pi.act(r) for r in rows] == [again.act(r) for r in rows]


# --------------------------------------------------------------------------- closed loop
class Plant:
    """TRUE as a plant, with a vacuum that rises with the swing speed (the threshold's side)."""

    def __init__(self, u0: float, vacuum_per_m_min: float = 0.0):
        self.a = math.exp(-1.0 / TRUE.tau_s)
        self.queue = [u0] * int(TRUE.theta_s)
        self.y = TRUE.offset + TRUE.gain * u0
        self.k_vac = vacuum_per_m_min
        self.rng = np.random.default_rng(0)

    def step(self, u: float) -> dict:
        self.queue.append(u)
        self.y = self.a * self.y + (1 - self.a) * (TRUE.gain * self.queue.pop(0) + TRUE.offset)
        jitter = self.rng.normal(0, 1e-4, 6)  # live sensors: never stuck
        return {
            "cv_pct": self.y + jitter[0],
            "density_t_m3": 1.2 + jitter[1],
            "cutter_a": 120.0 + jitter[2],
            "pump_a": 150.0 + jitter[3],
            "vacuum_kpa": 40.0 + self.k_vac * u + jitter[4],
            "velocity_m_s": 5.2 + jitter[5],
        }


def _pi(goal: float, vacuum_threshold: float = 1e3) -> PIController:
    channels = ["cv_pct", *SAFETY.values()]
    frame = pd.DataFrame(
        {
            "cv_pct": np.linspace(0, 40, 50),
            "density_t_m3": np.linspace(1.0, 1.6, 50),
            "cutter_a": np.linspace(0, 300, 50),
            "pump_a": np.linspace(0, 300, 50),
            "vacuum_kpa": np.linspace(0, 100, 50),
            "velocity_m_s": np.linspace(3, 7, 50),
        }
    )
    limits = [
        Limit("density_t_m3", "density", "high", 1.5, 0.02),
        Limit("cutter_a", "cutter_current", "high", 250.0, 10.0),
        Limit("pump_a", "pump_current", "high", 250.0, 10.0),
        Limit("vacuum_kpa", "vacuum", "high", vacuum_threshold, 5.0),
        Limit("velocity_m_s", "velocity", "low", 4.0, 0.1),
    ]
    guard = RowGuard.fit(frame, channels)
    return PIController(
        TRUE, "cv_pct", goal, limits, ActionMap(0.0, 20.0, 1.0), guard, action_channel="swing_m_min"
    )


def _closed_loop(pi, plant, seconds: int, u0: float, goal_at=None):
    row, speeds, reasons, ys = plant.step(u0), [], [], []
    for t in range(seconds):
        if goal_at and t in goal_at:
            pi.goal = goal_at[t]
        u, reason = pi.act({**row, "swing_m_min": u0, "timestamp": float(t)})
        speeds.append(u)
        reasons.append(reason)
        row = plant.step(u)
        ys.append(row["cv_pct"])
    return np.array(speeds), reasons, np.array(ys)


def test_it_tracks_the_goal_on_a_first_order_plant():
    pi = _pi(goal=17.0)
    speeds, reasons, ys = _closed_loop(pi, Plant(5.0), 600, 5.0)
    assert set(reasons) == {"ok"}
    assert abs(ys[-100:].mean() - 17.0) < 0.1 and ys.max() < 17.0 * 1.15  # settled, no large overshoot
    assert speeds[-1] == pytest.approx((17.0 - TRUE.offset) / TRUE.gain, rel=0.02)
    assert np.abs(np.diff(speeds)).max() <= 1.0 + 1e-9  # the rate limit


def test_the_overrides_slow_it_near_a_threshold():
    pi = _pi(goal=30.0, vacuum_threshold=60.0)  # the goal needs 21.5 m/min: beyond the vacuum limit
    plant = Plant(5.0, vacuum_per_m_min=2.0)
    speeds, reasons, _ = _closed_loop(pi, plant, 600, 5.0)
    vacuum = 40.0 + 2.0 * speeds
    assert "override: vacuum_kpa" in reasons
    assert vacuum.max() <= 60.0 and vacuum[-50:].mean() == pytest.approx(55.0, abs=0.5)  # held at its start
    free = _pi(goal=30.0)
    assert _closed_loop(free, Plant(5.0, 2.0), 600, 5.0)[0][-1] == 20.0  # without the limit: flat out


def test_no_windup_after_saturation():
    pi = _pi(goal=40.0)  # unreachable: the setpoint sits at 20 m/min for minutes
    speeds, _, _ = _closed_loop(pi, Plant(5.0), 900, 5.0, goal_at={600: 10.0})
    assert (speeds[500:600] == 20.0).all()
    assert speeds[601] < 20.0 and speeds[620] < speeds[601]  # it leaves the limit at once


# --------------------------------------------------------------------------- robustness (hypothesis)
@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_never_raises_nan_or_leaves_the_limits(fitted, data):
    pi = fitted[0]
    pi.reset()
    channels = pi.channels
    keys = st.sampled_from([*channels, "swing_m_min", "timestamp", "other"])
    junk_rows = st.dictionaries(keys, st.one_of(junk, stamps), max_size=len(channels) + 3)

    @st.composite
    def near(draw):
        row = {c: draw(st.floats(-1e3, 1e3)) if draw(st.integers(0, 5)) == 0 else 20.0 for c in channels}
        row["cv_pct"] = draw(st.floats(0, 30))
        row["timestamp"] = draw(st.integers(0, 10**4)) if draw(st.integers(0, 5)) else draw(stamps)
        return row

    rows = data.draw(st.lists(junk_rows, min_size=50, max_size=80)) + data.draw(
        st.lists(near(), min_size=100, max_size=140)
    )
    low, high = pi.limits
    for row in [*rows, None, "x", {}]:
        speed, reason = pi.act(row)
        assert isinstance(speed, float) and math.isfinite(speed) and low <= speed <= high and reason
