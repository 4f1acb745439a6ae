"""Tests of the embedded dredger (pplc.plant): the invariants of docs/plant.md and the interfaces.

Simulations are short (minutes to an hour) except one 12 h run for the alarm
statistics. The first run on a fresh checkout compiles the numba kernels
(about 10 s, cached afterwards). Speed is measured by benchmarks/bench_plant.py,
never asserted here.
"""

from __future__ import annotations

import importlib
import io
import json
import math
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from pplc.channels import CHANNEL_TABLE_COLUMNS, SAFETY_CONCERNS
from pplc.plant import (
    ENV_ID,
    CSDPlantEnv,
    Operator,
    Plant,
    PlantParams,
    channel_table,
    drives,
    hydraulics,
    jitcache,
    physics,
    pumps,
    run_simulation,
    simulate_logs,
    summarize,
    transport,
    write_raw,
)
from pplc.plant.instruments import CHANNEL_INDEX, CHANNELS, SAFETY_CHANNELS
from pplc.plant.layout import P, Y, pack_params
from pplc.plant.params import schema_yaml

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "workflow" / "schemas" / "plant.schema.yaml"
UNIT_SUFFIXES = (
    "_m", "_m_s", "_m_min", "_m3_h", "_m3", "_kpa", "_bar", "_hpa", "_a", "_v", "_kw", "_kn", "_knm", "_pct",
    "_degc", "_deg", "_rpm", "_t_m3", "_hz", "_s", "_l_h", "_mm_s", "_mm_h", "_w_m2", "_flag", "_ratio",
)  # fmt: skip

#: A plant without soil variability, debris or stops: clean signals for physics tests.
UNIFORM = {
    "soil": {"layer_std_m": 0.0, "energy_std_kpa": 0.0, "lenses_per_100m": 0.0, "debris_per_hour": 0.0},
    "vessel": {"swing": {"arc_half_angle_deg": 80.0}},
    "environment": {"engine_setpoint_changes_per_hour": 0.0},
    "procedure": {"carriage_reset_min_s": 0.0, "carriage_reset_max_s": 0.0, "anchor_moves_per_12h": 0.0},
}
START = {"advance_m": 100.0, "angle_deg": -70.0, "direction": 1, "speed_m_min": 8.0}


def uniform_plant(**kw) -> Plant:
    return Plant(PlantParams.from_config(UNIFORM), seed=5, sensor_faults=False, start=START, **kw)


def run(plant: Plant, setpoints) -> np.ndarray:
    """Step through setpoints, return the ground-truth outputs (rows x len(Y))."""
    out = np.empty((len(setpoints), len(Y)))
    for k, sp in enumerate(setpoints):
        plant.step(sp)
        out[k] = plant.y
    return out


@pytest.fixture(scope="module")
def short_sim():
    return run_simulation(0.5, 3)


# ------------------------------------------------------------------ params
def test_from_config_defaults_nesting_and_errors():
    assert PlantParams.from_config(None) == PlantParams()
    assert PlantParams.from_config({}) == PlantParams()
    p = PlantParams.from_config(
        {"vessel": {"pipeline": {"discharge_length_m": 3000}}, "operator": {"target_cv_pct": 15}}
    )
    assert p.vessel.pipeline.discharge_length_m == 3000.0
    assert p.operator.target_cv_pct == 15.0
    assert p.vessel.cutter == PlantParams().vessel.cutter
    with pytest.raises(ValueError, match=r"plant\.vessel\.pipeline\.bogus"):
        PlantParams.from_config({"vessel": {"pipeline": {"bogus": 1}}})
    with pytest.raises(ValueError, match=r"plant\.nonsense"):
        PlantParams.from_config({"nonsense": {}})
    with pytest.raises(ValueError, match=r"plant\.operator\.aggressiveness"):
        PlantParams.from_config({"operator": {"aggressiveness": 2.0}})
    with pytest.raises(ValueError, match=r"plant\.sensors\.quantisation"):
        PlantParams.from_config({"sensors": {"quantisation": 1}})
    with pytest.raises(ValueError, match=r"plant\.vessel\.pipeline\.substeps"):
        PlantParams.from_config({"vessel": {"pipeline": {"substeps": 2.5}}})
    assert PlantParams.from_config(PlantParams().to_dict()) == PlantParams()
    assert 4.1 < PlantParams().velocity_alarm_m_s < 4.3  # 1.1 V_c, V_c about 3.8 m/s


def test_schema_file_matches_dataclasses():
    jsonschema = pytest.importorskip("jsonschema")
    assert SCHEMA.read_text() == schema_yaml(), "regenerate: python -m pplc.plant.params > " + str(SCHEMA)
    schema = yaml.safe_load(SCHEMA.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    assert not list(validator.iter_errors({}))
    assert not list(validator.iter_errors(PlantParams().to_dict()))
    assert list(validator.iter_errors({"vessel": {"cutter": {"bogus": 1}}}))
    assert list(validator.iter_errors({"soil": {"porosity": 5.0}}))

    def walk(node, value, path):
        assert node["type"] == "object" and node["additionalProperties"] is False, path
        assert set(node["properties"]) == set(value), path
        for key, sub in node["properties"].items():
            if sub["type"] == "object":
                walk(sub, value[key], f"{path}.{key}")
            else:
                assert sub["default"] == value[key], f"{path}.{key}"
                assert "minimum" in sub or sub["type"] == "boolean", f"{path}.{key}"

    walk(schema, PlantParams().to_dict(), "plant")
    assert set(schema["properties"]) == {"vessel", "soil", "operator", "procedure", "sensors", "environment"}


# ---------------------------------------------------------------- channels
def test_channel_table_roles_units_alarms():
    table = channel_table()
    assert tuple(table.columns) == CHANNEL_TABLE_COLUMNS
    assert len(table) > 100 and table["name"].is_unique
    for name in table["name"]:
        assert re.fullmatch(r"[a-z0-9_]+", name) and name.endswith(UNIT_SUFFIXES), name
    roles = table.set_index("name")["role"]
    assert roles["slurry_cv_pct"] == "target"
    assert roles["swing_speed_setpoint_m_min"] == "action"
    assert set(roles.unique()) <= {"target", "action", "safety", ""}
    safety = table[table["role"] == "safety"].set_index("concern")
    assert set(safety.index) == set(SAFETY_CONCERNS)
    assert set(table.loc[table["role"] != "safety", "concern"]) == {""}
    assert (
        safety.loc["density", "name"] == "mixture_density_t_m3"
        and safety.loc["density", "alarm_high"] == 1.45
    )
    assert (
        safety.loc["cutter_current", "alarm_high"] == 170 and safety.loc["pump_current", "alarm_high"] == 180
    )
    assert safety.loc["vacuum", "alarm_high"] == 65
    assert 4.1 < safety.loc["velocity", "alarm_low"] < 4.3 and math.isnan(
        safety.loc["velocity", "alarm_high"]
    )
    for concern, side in SAFETY_CONCERNS.items():
        other = "alarm_low" if side == "high" else "alarm_high"
        assert math.isnan(safety.loc[concern, other])
    assert table.loc[table["role"] != "safety", ["alarm_low", "alarm_high"]].isna().all().all()
    share = sum(c.excavation for c in CHANNELS) / len(CHANNELS)
    assert 0.2 < share < 0.4  # roughly a quarter depends on the excavation


# --------------------------------------------------------------------- logs
def test_logs_shape_timestamp_and_types():
    logs, channels = simulate_logs(0.1, 0)
    assert len(logs) == 360
    assert list(logs.columns) == ["timestamp", *channels["name"]]
    ts = logs["timestamp"]
    assert ts.dtype.kind == "M" and ts.dt.tz is None
    assert ts.iloc[0] == pd.Timestamp("2024-01-01 00:00:00")
    assert (ts.diff().dropna() == pd.Timedelta(seconds=1)).all()
    assert all(logs[c].dtype == np.float64 for c in channels["name"])


def _parquet_bytes(df: pd.DataFrame) -> bytes:
    buf = io.BytesIO()
    df.to_parquet(buf, index=False, engine="pyarrow")
    return buf.getvalue()


def test_same_seed_byte_identical_different_seed_differs():
    a, _ = simulate_logs(0.05, 11)
    b, _ = simulate_logs(0.05, 11)
    c, _ = simulate_logs(0.05, 12)
    assert _parquet_bytes(a) == _parquet_bytes(b)
    assert _parquet_bytes(a) != _parquet_bytes(c)
    # a longer log starts with the shorter one (tapes are made per chunk)
    long, _ = simulate_logs(0.1, 11)
    pd.testing.assert_frame_equal(long.iloc[: len(a)], a)


def test_mass_balance_with_operator_and_random_setpoints(short_sim):
    tr = short_sim.truth
    solids_in = tr[-1, Y.SOLIDS_IN_M3] - tr[0, Y.SOLIDS_IN_M3]
    solids_out = tr[-1, Y.SOLIDS_OUT_M3] - tr[0, Y.SOLIDS_OUT_M3]
    d_inv = tr[-1, Y.INVENTORY_M3] - tr[0, Y.INVENTORY_M3]
    assert solids_in > 100.0
    assert abs(solids_in - solids_out - d_inv) < 0.01 * solids_in
    plant = Plant(seed=2, sensor_faults=False)
    inv0, in0, out0 = plant.y[Y.INVENTORY_M3], plant.y[Y.SOLIDS_IN_M3], plant.y[Y.SOLIDS_OUT_M3]
    rng = np.random.default_rng(0)
    tr = run(plant, np.repeat(rng.uniform(0, 25, 40), 30))
    solids_in = tr[-1, Y.SOLIDS_IN_M3] - in0
    balance = solids_in - (tr[-1, Y.SOLIDS_OUT_M3] - out0) - (tr[-1, Y.INVENTORY_M3] - inv0)
    assert abs(balance) < 0.01 * solids_in


def test_flow_falls_when_concentration_rises():
    pv = pack_params(PlantParams())
    v = [
        hydraulics.equilibrium_velocity_m_s(pv, cv, 14.0, 1.0, 1.0, 0.0)
        for cv in (0.0, 0.05, 0.1, 0.15, 0.2, 0.25)
    ]
    assert all(b < a for a, b in zip(v, v[1:], strict=False))
    assert 5.0 < v[0] < 6.2 and 4.3 < v[3] < 5.3  # water vs Cv 15 %: normal range 4.5-5.8 m/s
    plant = uniform_plant()
    low = run(plant, [5.0] * 900)
    high = run(plant, [16.0] * 900)
    assert high[-1, Y.CV_LINE] > low[-1, Y.CV_LINE] + 0.05
    assert high[-1, Y.VELOCITY_M_S] < low[-1, Y.VELOCITY_M_S] - 0.2
    both = np.vstack([low, high])
    assert np.corrcoef(both[:, Y.CV_LINE], both[:, Y.VELOCITY_M_S])[0, 1] < -0.8


@settings(max_examples=60, deadline=None)
@given(
    rho=st.floats(1.025, 1.6),
    drho=st.floats(0.01, 0.3),
    v=st.floats(0.5, 7.0),
    dv=st.floats(0.05, 2.0),
)
def test_vacuum_rises_with_density_and_flow(rho, drho, v, dv):
    g = 9.81

    def vac(r, vs):
        return pumps.suction_vacuum_kpa(r, 1.025, 8.0, 0.8, 0.011, 25.0, 0.7, vs, g)

    assert vac(rho + drho, v) > vac(rho, v)
    assert vac(rho, v + dv) > vac(rho, v)


@settings(max_examples=60, deadline=None)
@given(p=st.floats(0.0, 3000.0), dp=st.floats(1.0, 500.0), kv=st.floats(0.4, 11.0))
def test_current_rises_with_power(p, dp, kv):
    assert drives.motor_current_a(p + dp, kv, 0.86, 0.95) > drives.motor_current_a(p, kv, 0.86, 0.95)


@settings(max_examples=40, deadline=None)
@given(cv=st.floats(0.0, 0.3), dcv=st.floats(0.01, 0.1), v=st.floats(3.0, 7.0))
def test_line_resistance_and_pump_head(cv, dcv, v):
    g = 9.81
    term = [hydraulics.durand_solids_term(c, v, 0.65, 2.585, 8.2, 81.0, 6.0, g) for c in (cv, cv + dcv)]
    assert term[1] >= term[0]
    assert hydraulics.water_gradient(v + 0.1, 0.65, 0.011, g) > hydraulics.water_gradient(v, 0.65, 0.011, g)
    assert pumps.pump_water_head_m(v, 1.0, 90.0, 10.0) > pumps.pump_water_head_m(v + 0.1, 1.0, 90.0, 10.0)
    rho = transport.mixture_density_t_m3
    assert rho(cv + dcv, 1.025, 2.65) > rho(cv, 1.025, 2.65)


def test_currents_rise_with_power_in_the_logs(short_sim):
    truth = short_sim.truth
    assert np.corrcoef(truth[:, Y.CUTTER_POWER_KW], truth[:, Y.CUTTER_CURRENT_A])[0, 1] > 0.999
    assert np.corrcoef(truth[:, Y.LP_POWER_KW], truth[:, Y.LP_CURRENT_A])[0, 1] > 0.999
    logs = short_sim.logs.dropna()
    assert logs["cutter_power_kw"].corr(logs["cutter_motor_current_a"]) > 0.9
    assert logs["ladder_pump_power_kw"].corr(logs["ladder_pump_motor_current_a"]) > 0.9
    # vacuum rises with density in the logs too (suction density leads the densitometer)
    assert logs["suction_vacuum_kpa"].corr(logs["mixture_density_t_m3"]) > 0.5


def test_swing_stop_reaches_density_after_transport_delay():
    plant = uniform_plant()
    steady = run(plant, [12.0] * 300)
    stop = run(plant, [0.0] * 150)
    pv = plant.pv
    q = steady[-1, Y.VELOCITY_M_S] * pv[P.A_DIS]
    delay_s = pv[P.VOL1] * pv[P.N1] / q  # suction mouth -> densitometer, L / V
    assert 10.0 < delay_s < 25.0
    rho0, rho_end = steady[-1, Y.DENSITY_T_M3], stop[-1, Y.DENSITY_T_M3]
    assert rho0 - rho_end > 0.1  # the stop shows up clearly ...
    drop = (rho0 - stop[:, Y.DENSITY_T_M3]) / (rho0 - rho_end)
    mouth = (steady[-1, Y.CV_MOUTH] - stop[:, Y.CV_MOUTH]) / steady[-1, Y.CV_MOUTH]
    t_half_density = int(np.argmax(drop > 0.5))
    t_half_mouth = int(np.argmax(mouth > 0.5))
    assert drop[int(delay_s * 0.5)] < 0.1  # ... but not before the mixture gets there
    assert t_half_density - t_half_mouth > 0.7 * delay_s
    assert delay_s < t_half_density < 90


def test_blockage_and_flushing_terminates_env():
    env = CSDPlantEnv(horizon=4000)
    obs, info = env.reset(seed=0)
    for _ in range(4000):
        obs, reward, terminated, truncated, info = env.step(np.array([25.0], np.float32))
        if terminated or truncated:
            break
    assert terminated and not truncated and info["blockage"]
    assert info["alarms"]["velocity"]
    # after the blockage: no swinging, pumps on water, the plug clears and the flow comes back
    plant = env.plant
    snap = plant.snapshot()
    tr = run(plant, [0.0] * 2500)
    assert (tr[:, Y.BLOCKED] == 0).any()
    assert tr[-1, Y.VELOCITY_M_S] > plant.params.critical_velocity_m_s
    assert np.isfinite(tr).all()
    plant.restore(snap)
    assert plant.blocked


# ---------------------------------------------------------- imperfections
def test_sensor_imperfections_are_there():
    sim = run_simulation(1.0, 21, PlantParams.from_config({"sensors": {"stuck_per_hour": 12.0}}))
    logs = sim.logs.drop(columns="timestamp")
    truth = sim.truth
    nan = logs.isna().to_numpy()
    assert 0 < nan.mean() < 0.01
    lengths = []
    for j in range(nan.shape[1]):
        d = np.diff(np.concatenate([[0], nan[:, j].astype(int), [0]]))
        lengths += list(np.flatnonzero(d == -1) - np.flatnonzero(d == 1))
    assert min(lengths) >= 1 and max(lengths) <= 2 * 30  # 1-30 s, two may touch
    assert sim.fault_rows["spike_samples"] > 0 and sim.fault_rows["stuck_samples"] > 0
    # densitometer: about 0.01 t/m3 of noise around the (lagged) density
    res = (logs["mixture_density_t_m3"] - truth[:, Y.DENSITY_T_M3]).dropna()
    res = res[res.abs() < 0.05]  # without spikes
    assert 0.006 < res.std() < 0.014
    # quantisation: the flow meter reads whole m3/h
    flow = logs["flow_rate_m3_h"].dropna()
    assert np.allclose(flow, np.round(flow))
    # a stuck sensor: a noisy analog channel constant for minutes
    stuck_found = False
    for c in CHANNELS:
        if c.sigma > 0 and c.kind == 0:
            x = logs[c.name].to_numpy()
            same = np.concatenate([[False], x[1:] == x[:-1]])
            d = np.diff(np.concatenate([[0], same.astype(int), [0]]))
            runs = np.flatnonzero(d == -1) - np.flatnonzero(d == 1)
            stuck_found |= bool(len(runs) and runs.max() >= 100)
    assert stuck_found


def test_shared_hull_vibration_correlates_noise():
    cfg = {"sensors": {"quantisation": False}}
    noisy = Plant(PlantParams.from_config(cfg), seed=4, sensor_faults=False)
    clean = Plant(PlantParams.from_config({"sensors": {"quantisation": False, "noise_scale": 0.0}}), 4, False)
    # densitometer noise is its own parameter: look at two other channels
    i, j = CHANNEL_INDEX["flow_rate_m3_h"], CHANNEL_INDEX["main_engine_coolant_temp_degc"]
    e = []
    for _ in range(1500):
        a, b = noisy.step(10.0), clean.step(10.0)
        e.append((a[i] - b[i], a[j] - b[j]))
    e = np.array(e)
    w = PlantParams().sensors.vibration_share
    assert np.corrcoef(e.T)[0, 1] == pytest.approx(w * w, abs=0.07)


def test_background_channels_do_not_depend_on_the_controls():
    """Exogenous channels are the same whatever the operator does; excavation channels are not."""
    a = Plant(seed=8, sensor_faults=False)
    b = Plant(seed=8, sensor_faults=False)
    ra = np.array([a.step(5.0).copy() for _ in range(400)])
    rb = np.array([b.step(18.0).copy() for _ in range(400)])
    for k, c in enumerate(CHANNELS):
        if c.proc:
            np.testing.assert_array_equal(ra[:, k], rb[:, k], err_msg=c.name)
    exc = [k for k, c in enumerate(CHANNELS) if c.excavation]
    differs = [not np.array_equal(ra[:, k], rb[:, k]) for k in exc]
    assert all(differs)


# -------------------------------------------------------------- environment
def test_env_passes_check_env_and_is_registered():
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make(ENV_ID, horizon=50)
        check_env(env.unwrapped)
    env = env.unwrapped
    obs, info = env.reset(seed=1)
    assert obs.dtype == np.float32 and obs.shape == (len(env.channel_names),)
    assert env.channel_names == list(env.channel_table["name"])
    assert env.action_space.shape == (1,) and env.action_space.high[0] == 25.0
    assert set(info) >= {"production_m3_h", "cv_pct", "alarms", "blockage"}
    assert set(info["alarms"]) == set(SAFETY_CONCERNS)
    n = 0
    while True:
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        n += 1
        if term or trunc:
            break
    assert trunc and n == 50
    assert np.isfinite(obs).all()


def test_env_deterministic_for_a_seed():
    def rollout(seed):
        env = CSDPlantEnv(horizon=200)
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for k in range(200):
            obs, *_ = env.step(np.array([5.0 + (k % 40) / 4.0], np.float32))
            out.append(obs)
        return np.array(out)

    a, b, c = rollout(3), rollout(3), rollout(4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_operator_replays_the_logs_in_the_env():
    seed, t0, n = 7, 200, 120
    logs, channels = simulate_logs((t0 + n) / 3600.0, seed)
    env = CSDPlantEnv(sensor_faults=True, horizon=n)
    obs, _ = env.reset(options={"log_seed": seed, "start_s": t0})
    op = env.operator
    got = []
    for _ in range(n):
        a = op.act(obs, env.shift_time)
        assert a.shape == (1,) and a.dtype == np.float32 and env.action_space.contains(a)
        obs, *_ = env.step(a)
        got.append(obs)
    want = logs[channels["name"]].to_numpy()[t0 : t0 + n].astype(np.float32)
    np.testing.assert_array_equal(np.array(got), want)


def test_snapshot_restore_replays_identically():
    env = CSDPlantEnv(horizon=10_000)
    env.reset(seed=2)
    for _ in range(50):
        env.step(np.array([12.0], np.float32))
    snap = env.plant.snapshot()
    first = [
        env.step(np.array([8.0 + k % 9], np.float32))[0] for k in range(3700)
    ]  # into the next tape chunk
    env.plant.restore(snap)
    again = [env.step(np.array([8.0 + k % 9], np.float32))[0] for k in range(3700)]
    np.testing.assert_array_equal(np.array(first), np.array(again))


def test_operator_personality_and_reaction():
    params = PlantParams()
    ops = [Operator(params, s) for s in range(20)]
    agg = [o.aggressiveness for o in ops]
    assert 0.3 < np.mean(agg) < 0.7 and np.std(agg) > 0.02
    assert Operator(params, 3).aggressiveness == Operator(params, 3).aggressiveness
    # a careful operator slows down more than an aggressive one
    careful = Operator(
        PlantParams.from_config({"operator": {"aggressiveness": 0.0, "personality_spread": 0.0}}), 1
    )
    bold = Operator(
        PlantParams.from_config({"operator": {"aggressiveness": 1.0, "personality_spread": 0.0}}), 1
    )
    assert careful.slow_frac > bold.slow_frac and careful.max_speed < bold.max_speed
    # shown a density near its alarm, the operator slows down within 3-10 s (+ look, fatigue)
    plant = Plant(seed=1, sensor_faults=False)
    obs = plant.observation.copy()
    op = Operator(params, 1)
    sp0 = op.act(obs, 0)[0]
    obs[CHANNEL_INDEX[SAFETY_CHANNELS["density"]]] = 1.44
    sps = [op.act(obs, t)[0] for t in range(1, 25)]
    assert min(sps) < 0.85 * sp0
    assert sps[1] == sp0  # not at once: reaction time


def test_operator_drives_the_plant_within_normal_ranges(short_sim):
    s = summarize(short_sim)
    # the procedure's stops show in any half hour; the operator's own (a chance per arc end) are
    # checked over 12 h in test_twelve_hours_alarm_statistics (>= 15): in this half hour of seed 3
    # there was one at a ride-out chance of 15 %, none at 30 %
    assert s["forced_stops_carriage_reset"] >= 1
    assert s["share_normal_velocity"] > 0.8
    assert s["share_normal_density_dredging"] > 0.8
    assert s["share_normal_vacuum_dredging"] > 0.8
    assert s["mass_balance_rel_error"] < 0.01
    json.dumps(s)


# --------------------------------------------------------------- 12 h stats
def test_twelve_hours_alarm_statistics():
    """12 h with the default operator (seed 0): normal ranges, each alarm occasionally, stops visible."""
    sim = run_simulation(12.0, 0)
    s = summarize(sim)
    assert s["rows"] == 43_200 and s["n_channels"] > 100
    assert "seconds_simulate" in s  # reported; how long it may take is for benchmarks/bench_plant.py
    assert s["mass_balance_rel_error"] < 0.01
    for concern in SAFETY_CONCERNS:
        assert s[f"alarm_episodes_{concern}"] >= 1, concern
    assert 5 <= s["alarm_episodes_total"] <= 60
    assert s["blockages"] <= 1
    assert s["stepping_stops"] >= 15 and 1 <= s["anchor_moves"] <= 3  # by chance; anchor moves forced
    assert s["forced_stops_carriage_reset"] == s["carriage_resets"] >= 30
    assert 0.75 < s["share_dredging"] < 0.9  # about as before the procedure was the plant's (0.83)
    assert s["share_normal_velocity"] > 0.85
    assert s["share_normal_density_dredging"] > 0.85 and s["share_normal_vacuum_dredging"] > 0.85
    assert s["share_normal_swing_speed_dredging"] > 0.5
    assert s["share_cv_10_20"] > 0.5
    assert 12.0 < s["cv_p50_pct"] < 20.0


# ------------------------------------------------------------- numba cache
def test_compiled_plant_functions_share_one_cache_stamp():
    """Every cached function of the compiled plant carries the hash of all its modules (jitcache)."""
    names = [f"pplc.plant.{m}" for m in jitcache.PLANT_MODULES]
    for name in names:
        importlib.import_module(name)
    funcs = jitcache.compiled_functions(names)
    assert len(funcs) > 40 and physics.plant_step in funcs
    for f in funcs:  # numba internals: this fails loudly should a numba version move them
        assert f._cache._cache_file._source_stamp == jitcache.source_stamp(), f.py_func.__qualname__


def test_cache_stamp_recompiles_a_caller_after_an_edit_to_its_callee(tmp_path):
    """numba alone keeps a caller's cache when only its callee's file changed; the shared stamp does not."""
    callee = "from numba import njit\n\n\n@njit(cache=True)\ndef f(x):\n    return x + {}\n"
    (tmp_path / "callee.py").write_text(callee.format(1.0))
    (tmp_path / "caller.py").write_text(
        "from numba import njit\n\nfrom callee import f\n"
        "from pplc.plant.jitcache import stamp_module\n\n\n"
        "@njit(cache=True)\ndef g(x):\n    return 2.0 * f(x)\n\n\n"
        "stamp_module('caller', ('callee', 'caller'), __file__.rsplit('/', 1)[0])\n"
    )
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(tmp_path), os.environ.get("PYTHONPATH")]))
    )

    def g_of_1():
        code = "import caller; print(caller.g(1.0))"
        out = subprocess.run(
            [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True
        )
        assert out.returncode == 0, out.stderr
        return float(out.stdout)

    assert g_of_1() == 4.0  # compiled and cached
    (tmp_path / "callee.py").write_text(callee.format(100.0))
    assert g_of_1() == 202.0  # not the stale 4.0 from the cache


# -------------------------------------------------------------- write_raw
def test_write_raw_outputs(tmp_path):
    params = PlantParams.from_config({"operator": {"target_cv_pct": 16.0}})
    summary, artifacts = write_raw(tmp_path, 0.05, 1, params)
    assert json.loads((tmp_path / "summary.json").read_text()) == json.loads(json.dumps(summary))
    assert all(p.is_file() for p in artifacts) and tmp_path / "summary.json" in artifacts
    assert summary["rows"] == 180 and summary["n_channels"] == len(CHANNELS)
    for key in (
        "alarm_episodes_total",
        "blockages",
        "stepping_stops",
        "anchor_moves",
        "forced_stops_carriage_reset",
        "forced_stop_seconds_anchor_move",
        "seconds_total",
    ):
        assert key in summary
    logs = pd.read_parquet(tmp_path / "logs.parquet")
    channels = pd.read_csv(tmp_path / "channels.csv", keep_default_na=False, na_values=[""])
    assert len(logs) == 180 and list(logs.columns) == ["timestamp", *channels["name"]]
    assert tuple(channels.columns) == CHANNEL_TABLE_COLUMNS
    assert channels["alarm_high"].isna().sum() == len(channels) - 4
    for png in [tmp_path / "fig9.png", *sorted((tmp_path / "subsystems").glob("*.png"))]:
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    subs = {p.stem for p in (tmp_path / "subsystems").glob("*.png")}
    assert subs == set(channels["subsystem"])
    leftovers = [p for p in tmp_path.rglob("*") if p.name.startswith(".") or p.suffix == ".tmp"]
    assert not leftovers
