"""The evaluation's measurements, intervals, step-response table and plant replay, on small cases."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pplc.evaluate.trajectory import (
    Trajectory,
    episodes,
    interval,
    measure,
    seeds_interval,
    worse_when_higher,
)
from pplc.evaluate.validity import validity_table
from pplc.reward.spec import RewardSpec


def _spec() -> RewardSpec:
    return RewardSpec(
        channels=("rho", "ic", "ip", "vac", "vel"),
        concerns=("density", "cutter_current", "pump_current", "vacuum", "velocity"),
        sides=("high", "high", "high", "high", "low"),
        minimum=np.array([1.0, 0.0, 0.0, 0.0, 3.0]),
        maximum=np.array([1.5, 200.0, 200.0, 100.0, 6.0]),
        goal=np.array([1.3, 100.0, 150.0, 50.0, 4.8]),
        threshold=np.array([1.45, 160.0, 180.0, 65.0, 4.4]),
        alarm=np.array([1.5, 170.0, np.nan, 70.0, 4.2]),
        safety_weight=1.0,
    )


def _traj(n=10, **over) -> Trajectory:
    h = np.tile([1.2, 100.0, 150.0, 40.0, 5.0], (n, 1))
    d = dict(
        setpoint_m_min=np.full(n, 10.0),
        h=h,
        concentration_pct=np.full(n, 12.0),
        production_m3_h=np.full(n, 900.0),
        insitu_production_m3_h=np.full(n, 1000.0),
        swinging=np.ones(n, dtype=bool),
        forced_stop=np.zeros(n, dtype=bool),
        blocked=np.zeros(n, dtype=bool),
        h0=h[0].copy(),
    )
    d.update(over)
    return Trajectory(**d)


def test_episodes_counts_stretches_including_one_at_the_start():
    assert episodes([]) == 0
    assert episodes([0, 0, 0]) == 0
    assert episodes([1, 1, 0, 1, 0, 0, 1]) == 3
    assert episodes([0, 1, 1, 1]) == 1


def test_production_per_hour_of_swinging_tells_time_from_control():
    """Half the time stopped: the mean production halves, the production per swinging hour does not."""
    spec = _spec()
    full = measure(_traj(), spec)
    swinging = np.r_[np.ones(5), np.zeros(5)].astype(bool)
    half = measure(_traj(production_m3_h=np.r_[np.full(5, 900.0), np.zeros(5)], swinging=swinging), spec)
    assert full["production_m3_h"] == pytest.approx(900.0)
    assert half["production_m3_h"] == pytest.approx(450.0)
    assert half["production_per_swing_h_m3_h"] == pytest.approx(full["production_per_swing_h_m3_h"]) == 900.0
    assert half["swinging_share"] == 0.5


def test_violations_by_concern_side_threshold_and_alarm():
    spec = _spec()
    h = np.tile([1.2, 100.0, 150.0, 40.0, 5.0], (10, 1))
    h[2:5, 1] = 165.0  # beyond the cutter threshold (160), not its alarm (170)
    h[7, 1] = 175.0  # beyond both
    h[3:6, 4] = 4.3  # velocity below its low threshold (4.4), above its alarm (4.2)
    m = measure(_traj(h=h), spec)
    assert m["violation_s_cutter_current"] == 4
    assert m["violation_episodes_cutter_current"] == 2
    assert m["alarm_s_cutter_current"] == 1 and m["alarm_episodes_cutter_current"] == 1
    assert m["violation_s_velocity"] == 3 and m["alarm_s_velocity"] == 0
    assert m["violation_s_any"] == 5  # rows 2, 3, 4, 7 (cutter) and 3, 4, 5 (velocity)
    assert m["reward"] < 0
    safe = measure(_traj(), spec)
    assert safe["violation_s_any"] == 0 and safe["reward"] == 0.0


def test_interval_is_a_seeded_bootstrap_inside_the_data_and_ignores_non_finite():
    values = [0.0, 0.0, 0.0, 0.0, 40.0, 0.0, 3.0, np.nan]
    mean, lo, hi, n = interval(values)
    assert n == 7 and mean == pytest.approx(43 / 7)
    assert 0.0 <= lo < mean < hi <= 40.0  # a t interval would reach below zero here
    assert interval(values) == (mean, lo, hi, n)
    wide = interval(np.r_[values[:7], values[:7]])  # twice the starts: a narrower interval
    assert wide[2] - wide[1] < hi - lo
    assert np.isnan(interval([np.nan])[0]) and interval([5.0])[1:3] == (5.0, 5.0)


def _seed_values(levels, starts=20, spread=0.5):
    """One row of skewed values per seed, the same shape of starts scaled to each seed's level."""
    shape = np.random.default_rng(3).exponential(1.0, starts)
    return [level * (1 - spread + spread * shape / shape.mean()) for level in levels]


def _width(mean_lo_hi_n) -> float:
    return mean_lo_hi_n[2] - mean_lo_hi_n[1]


def test_seeds_interval_carries_the_spread_between_seeds_and_matches_the_flat_one_when_they_agree():
    """TD3's three seeds on the plant hour (35, 670, 2,509 s): the (seed, start) pairs as independent
    draws give a narrow interval around a mean no seed has; drawing the seeds first does not."""
    disagree = _seed_values([35.0, 670.0, 2509.0])
    flat, nested = interval(np.concatenate(disagree)), seeds_interval(disagree)
    assert nested[0] == pytest.approx(flat[0]) and nested[3] == flat[3] == 60
    assert _width(nested) > 2 * _width(flat)
    assert nested[1] < 670.0 < flat[1] and flat[2] < 2000.0 < nested[2]  # flat excludes seed 1 and 2
    agree = [
        values + np.random.default_rng(i).normal(0, 1, 20)
        for i, values in enumerate(_seed_values([700.0] * 3))
    ]
    flat, nested = interval(np.concatenate(agree)), seeds_interval(agree)
    assert _width(nested) == pytest.approx(_width(flat), rel=0.25)
    assert seeds_interval(disagree) == seeds_interval([list(v) for v in disagree])  # seeded
    assert seeds_interval(disagree, resamples=500) != seeds_interval(disagree)


def test_seeds_interval_of_one_seed_is_the_plain_bootstrap_and_ignores_non_finite():
    values = _seed_values([100.0])[0]
    with_nan = np.r_[values, np.nan]
    assert seeds_interval([values]) == interval(values)
    assert seeds_interval([with_nan, [np.nan, np.inf]]) == interval(values)  # a seed without a value is out
    assert seeds_interval([[5.0]]) == (5.0, 5.0, 5.0, 1)
    mean, lo, hi, n = seeds_interval([[]])
    assert n == 0 and np.isnan([mean, lo, hi]).all()
    mean, lo, hi, n = seeds_interval([[1.0, np.nan, 3.0], [10.0, 20.0]])  # a NaN is out within its seed
    assert n == 4 and mean == pytest.approx(8.5) and 1.0 <= lo < mean < hi <= 20.0


def test_worse_is_more_safety_trouble_or_less_production():
    assert worse_when_higher("violation_s_any") and worse_when_higher("alarm_episodes_vacuum")
    assert worse_when_higher("blockages")
    assert worse_when_higher("production_m3_h") is False and worse_when_higher("reward") is False
    assert worse_when_higher("production_per_swing_h_m3_h") is False
    assert worse_when_higher("mean_setpoint_m_min") is None and worse_when_higher("swinging_share") is None


def test_validity_table_leaves_out_forced_stops_and_scores_sign_and_ratio():
    plant = np.array([[1.0, 2.0], [2.0, -1.0], [3.0, 1.0], [9.0, 9.0]])
    learned = np.array([[0.5, 1.0], [1.0, 1.0], [1.5, 1.0], [-9.0, -9.0]])
    forced = np.array([False, False, False, True])
    table = validity_table({(1.3, 60): (plant, forced)}, {(1.3, 60): learned}, ["cv", "vacuum"])
    cv = table[table["channel"] == "cv"].iloc[0]
    assert cv["n"] == 3 and cv["left_out_forced_stop"] == 1
    assert cv["sign_agreement"] == 1.0 and cv["ratio"] == pytest.approx(0.5)
    assert cv["correlation"] == pytest.approx(1.0)
    vac = table[table["channel"] == "vacuum"].iloc[0]
    assert vac["sign_agreement"] == pytest.approx(2 / 3)


def test_validity_responses_are_measured_from_the_held_setpoint_of_the_same_start():
    """The response is the stepped run minus the baseline (factor 1) from the same start: a drift both
    runs share cancels, a start forced to stop in either run is left out, and only a response above
    the channel's noise moves."""
    drift = np.array([[5.0, 3.0], [-5.0, -3.0], [4.0, 2.0], [1.0, 1.0]])  # what happens anyway
    effect = np.array([[1.0, 0.01], [2.0, -0.01], [3.0, 0.01], [9.0, 9.0]])  # what the step does
    no_stop = np.zeros(4, dtype=bool)
    plant = {(1.0, 60): (drift, np.array([False, False, False, True])), (1.3, 60): (drift + effect, no_stop)}
    learned = {(1.0, 60): np.zeros((4, 2)), (1.3, 60): 0.5 * effect}  # half the effect, none of the drift
    table = validity_table(plant, learned, ["cv", "vacuum"], noise_std=[0.5, 0.5])
    assert set(table["factor"]) == {1.3}  # the baseline itself is not a row
    cv = table[table["channel"] == "cv"].iloc[0]
    assert cv["n"] == 3 and cv["left_out_forced_stop"] == 1  # the baseline's forced stop counts
    assert cv["plant_response_mean"] == pytest.approx(2.0) and cv["response_ratio"] == pytest.approx(0.5)
    assert cv["response_sign_agreement"] == 1.0 and cv["response_correlation"] == pytest.approx(1.0)
    assert cv["sign_agreement"] == pytest.approx(2 / 3)  # the change from the start carries the drift
    assert cv["moves"] and not table[table["channel"] == "vacuum"].iloc[0]["moves"]
    # a start whose setpoint in force is zero has no step to respond to
    idle = validity_table(plant, learned, ["cv", "vacuum"], [0.5, 0.5], no_step=[False, True, False, False])
    assert idle.iloc[0]["n"] == 2 and idle.iloc[0]["left_out_no_step"] == 1
    # without the baseline, there is no response to report
    alone = validity_table({(1.3, 60): plant[(1.3, 60)]}, {(1.3, 60): learned[(1.3, 60)]}, ["cv", "vacuum"])
    assert alone["response_ratio"].isna().all() and not alone["moves"].any()


def test_measurement_noise_is_the_plant_instruments_and_the_densitometer_through_cv():
    from pplc.evaluate.validity import measurement_noise
    from pplc.plant.params import PlantParams

    p = PlantParams()
    noise = measurement_noise(p, ["concentration", "flow_velocity_m_s", "mixture_density_t_m3"])
    rho = p.sensors.densitometer_noise_t_m3
    assert noise[2] == pytest.approx(rho) and noise[1] > 0
    assert noise[0] == pytest.approx(100 * rho / (p.soil.solids_density_t_m3 - p.soil.water_density_t_m3))


def test_summary_pools_seeds_and_keeps_each(monkeypatch):
    from pplc.evaluate.stage import summarise

    spec = _spec()
    trajs = []
    for seed, level in ((0, 800.0), (1, 1000.0)):
        for start in range(3):
            tr = _traj(production_m3_h=np.full(10, level + start))
            tr.meta = {"controller": "td3", "seed": seed, "env": "plant", "start": start}
            trajs.append(tr)
    s = summarise(trajs, spec, {"plant": [5, 10]})
    prod = s[(s["metric"] == "production_m3_h") & (s["horizon_s"] == 10)].set_index("seed")
    assert prod.loc[-1, "n"] == 6 and prod.loc[-1, "mean"] == pytest.approx(901.0)
    assert prod.loc[0, "mean"] == pytest.approx(801.0) and prod.loc[1, "n"] == 3
    flat = interval([800.0, 801.0, 802.0, 1000.0, 1001.0, 1002.0])
    assert prod.loc[-1, "lo"] < flat[1] and prod.loc[-1, "hi"] > flat[2]  # the seeds, then their starts
    assert prod.loc[-1, "lo"] == pytest.approx(801.0, abs=1) and prod.loc[-1, "hi"] == pytest.approx(
        1001.0, abs=1
    )
    assert set(s["horizon_s"]) == {5, 10}
    assert isinstance(s, pd.DataFrame)


def test_summary_names_the_worst_seed_on_a_learned_controllers_pooled_rows():
    """The most seconds beyond a threshold for a violation metric, the least production for production."""
    from pplc.evaluate.stage import summarise

    spec = _spec()
    trajs = []
    # seed 0 produces least, seed 2 violates most (the cutter current beyond its threshold for 2 s of 10)
    for seed, level, over in ((0, 700.0, 0), (1, 900.0, 1), (2, 800.0, 2)):
        for start in range(3):
            h = np.tile([1.2, 100.0, 150.0, 40.0, 5.0], (10, 1))
            h[:over, 1] = 165.0
            tr = _traj(production_m3_h=np.full(10, level + start), h=h)
            tr.meta = {"controller": "td3", "seed": seed, "env": "plant", "start": start}
            trajs.append(tr)
    operator = _traj()
    operator.meta = {"controller": "operator", "seed": -1, "env": "plant", "start": 0}
    s = summarise([operator, *trajs], spec, {"plant": [10]})
    pooled = s[(s["controller"] == "td3") & (s["seed"] == -1)].set_index("metric")
    assert pooled.loc["production_m3_h", "worst_seed"] == 0
    assert pooled.loc["production_m3_h", "worst"] == pytest.approx(701.0)
    assert pooled.loc["violation_s_any", "worst_seed"] == 2 and pooled.loc["violation_s_any", "worst"] == 2.0
    assert pooled.loc["violation_s_cutter_current", "worst_seed"] == 2
    assert pd.isna(pooled.loc["mean_setpoint_m_min", "worst_seed"])  # no direction: no worst
    assert pooled.loc["blockages", "worst_seed"] == 0  # a tie: the lowest seed
    others = s[(s["controller"] == "operator") | (s["seed"] >= 0)]
    assert others["worst_seed"].isna().all() and others["worst"].isna().all()
    assert list(s.columns[-2:]) == ["worst_seed", "worst"] and s["worst_seed"].dtype == "Int64"


def test_plant_replay_restores_the_log_state_and_every_controller_meets_the_same_plant():
    """A start's snapshot reproduces the log's next rows under the operator; restoring gives the same run."""
    from pplc.evaluate.plant import operator_controller, replay, run_controller
    from pplc.plant.params import PlantParams
    from pplc.plant.simulate import run_simulation

    params = PlantParams()
    sim = run_simulation(0.1, 3, params)  # 360 rows
    plant, starts = replay(params, 3, [100, 250], warmup=5)
    assert [s.row for s in starts] == [100, 250]
    np.testing.assert_array_equal(starts[0].history[-1], sim.logs.iloc[100, 1:].to_numpy(dtype=float))
    a = run_controller(plant, starts[0], operator_controller(starts[0]), 50, 25.0, {"controller": "op"})
    b = run_controller(plant, starts[0], operator_controller(starts[0]), 50, 25.0, {"controller": "op"})
    np.testing.assert_array_equal(a.h, b.h)
    cv_col = list(sim.logs.columns).index("swing_speed_setpoint_m_min")
    np.testing.assert_allclose(a.setpoint_m_min, sim.logs.iloc[101:151, cv_col].to_numpy(), atol=1e-4)
    c = run_controller(plant, starts[0], lambda obs, t: 14.0, 50, 25.0, {"controller": "const"})
    assert not np.array_equal(a.h, c.h)


def test_plant_rollouts_in_forked_workers_equal_those_in_process():
    """map_forked: results in task order, the same trajectories whatever ran before in the worker."""
    from pplc.evaluate.plant import operator_controller, replay, run_controller
    from pplc.evaluate.rollouts import map_forked
    from pplc.plant.params import PlantParams

    plant, starts = replay(PlantParams(), 3, [60, 120, 200], warmup=5)
    ctrls = [operator_controller, lambda st: lambda obs, t: 14.0, lambda st: lambda obs, t: 6.0 + t % 7]

    def task(i):
        return [run_controller(plant, st, ctrls[i](st), 40, 25.0, {"i": i}) for st in starts]

    serial = map_forked(task, len(ctrls), workers=1)
    forked = map_forked(task, len(ctrls), workers=2)
    assert [[tr.meta["i"] for tr in trs] for trs in forked] == [[0] * 3, [1] * 3, [2] * 3]
    for a_trs, b_trs in zip(serial, forked, strict=True):
        for a, b in zip(a_trs, b_trs, strict=True):
            np.testing.assert_array_equal(a.h, b.h)
            np.testing.assert_array_equal(a.setpoint_m_min, b.setpoint_m_min)
            np.testing.assert_array_equal(a.production_m3_h, b.production_m3_h)
    assert not np.array_equal(forked[1][0].h, forked[2][0].h)  # the controllers do differ


def _parts(tmp_path, spec, starts=(5, 9)):
    """Two evaluate-rollouts parts (td3 with two seeds, then the operator), learned and plant envs."""
    from pplc.evaluate.rollouts import part_frame

    rng = np.random.default_rng(0)
    paths, originals = [], []
    for name, seeds in (("td3", (1, 0)), ("operator", (-1,))):
        trs = []
        for env, n in (("plant", 12), ("learned", 8)):
            for seed in seeds:
                for start in starts:
                    tr = _traj(n, h=rng.normal(100.0, 30.0, (n, 5)), production_m3_h=rng.uniform(0, 900, n),
                               h0=rng.normal(100.0, 30.0, 5))  # fmt: skip
                    tr.meta = {"controller": name, "seed": seed, "env": env, "start": start}
                    trs.append(tr)
        path = tmp_path / f"{name}.parquet"
        part_frame(trs, list(spec.concerns)).to_parquet(path, index=False)
        paths.append(path)
        originals += trs
    return paths, originals


def test_parts_merge_back_to_the_same_trajectories_in_the_controllers_order(tmp_path):
    """The parts are read exactly (float64, h0 kept): the operator first, the learned env first."""
    from pplc.evaluate.stage import read_parts, summarise

    spec = _spec()
    paths, originals = _parts(tmp_path, spec)
    merged = read_parts(paths, list(spec.concerns))
    keys = [(t.meta["env"], t.meta["controller"], t.meta["seed"], t.meta["start"]) for t in merged]
    assert keys[0] == ("learned", "operator", -1, 5) and keys[2] == ("learned", "td3", 0, 5)
    assert keys[6][:2] == ("plant", "operator") and len(keys) == len(originals) == 12
    by_key = {(t.meta["env"], t.meta["controller"], t.meta["seed"], t.meta["start"]): t for t in originals}
    for tr in merged:
        ref = by_key[(tr.meta["env"], tr.meta["controller"], tr.meta["seed"], tr.meta["start"])]
        np.testing.assert_array_equal(tr.h, ref.h)
        np.testing.assert_array_equal(tr.h0, ref.h0)
        np.testing.assert_array_equal(tr.production_m3_h, ref.production_m3_h)
        assert tr.swinging.dtype == bool and len(tr) == len(ref)
    horizons = {"learned": [8], "plant": [6, 12]}
    pd.testing.assert_frame_equal(
        summarise(merged, spec, horizons).sort_values(["controller", "seed", "env", "horizon_s", "metric"],
                                                      ignore_index=True),
        summarise(originals, spec, horizons).sort_values(["controller", "seed", "env", "horizon_s", "metric"],
                                                         ignore_index=True),
    )  # fmt: skip


def test_parts_of_different_evaluations_or_files_are_refused(tmp_path):
    from pplc.evaluate.stage import read_parts
    from pplc.io import UserInputError

    spec = _spec()
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    paths, _ = _parts(tmp_path / "a", spec)
    other, _ = _parts(tmp_path / "b", spec, starts=(5, 11))
    with pytest.raises(UserInputError, match="different starts on the learned env"):
        read_parts([paths[0], other[1]], list(spec.concerns))
    pd.read_parquet(paths[1]).drop(columns=["h0_vacuum"]).to_parquet(tmp_path / "bad.parquet")
    with pytest.raises(UserInputError, match=r"bad.parquet: missing column\(s\) h0_vacuum"):
        read_parts([paths[0], tmp_path / "bad.parquet"], list(spec.concerns))
