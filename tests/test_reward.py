"""Safety-aware reward (source §4.3.2, eq. 14-19): hand-computed branches, vectorisation, spec, stage."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from test_som import ALARMS, FAST, SAFETY, TARGET, dredger_logs, run_som, write_clean_dir

from pplc.channels import SAFETY_CONCERNS
from pplc.params import parse
from pplc.reward import RewardSpec, gaussian_thresholds, gaussian_z, reward, reward_components
from pplc.reward import stage as reward_stage


def run_reward(inputs, som_dir, outdir, params=None, log=lambda _: None):
    if som_dir is not None:
        inputs = {**inputs, "contributions": som_dir / "contributions.csv"}
    return reward_stage.run(inputs, outdir, parse(reward_stage.Params, params or {}, "reward"), log=log)


def _goal_plus(**kw) -> np.ndarray:
    h = np.full(5, 5.0)
    for i, name in enumerate(("rho", "i_cut", "i_pump", "vac", "vel")):
        h[i] += kw.get(name, 0.0)
    return h


def test_tendency_closer_is_zero_farther_is_minus_the_increase(spec):
    closer = reward_components(_goal_plus(rho=2), _goal_plus(rho=1), spec)
    assert closer["distance_prev"] == pytest.approx(0.2)
    assert closer["distance_next"] == pytest.approx(0.1)
    assert closer["tendency"] == 0.0 and closer["safety"] == 0.0 and closer["reward"] == 0.0
    farther = reward_components(_goal_plus(rho=1), _goal_plus(rho=2), spec)
    assert farther["tendency"] == pytest.approx(-0.1)
    assert farther["reward"] == pytest.approx(-0.1)
    # two channels: d goes from 0.1 to sqrt(0.1² + 0.2²)
    two = reward(_goal_plus(vac=-1), _goal_plus(vac=-1, i_cut=2), spec)
    assert two == pytest.approx(-(np.sqrt(0.05) - 0.1))
    # standing still (same distance) is not penalised
    assert reward(_goal_plus(vel=2.5), _goal_plus(vel=-2.5), spec) == 0.0


def test_signed_tendency_earns_what_moving_away_costs(spec):
    signed = RewardSpec(**{**_fields(spec), "tendency": "signed"})
    closer = reward_components(_goal_plus(rho=2), _goal_plus(rho=1), signed)
    assert closer["tendency"] == pytest.approx(0.1) and closer["reward"] == pytest.approx(0.1)
    farther = reward_components(_goal_plus(rho=1), _goal_plus(rho=2), signed)
    assert farther["tendency"] == pytest.approx(-0.1)
    # the safety term is the same in both forms
    beyond = _goal_plus(rho=4)
    assert signed.evaluate(_goal_plus(), beyond)["safety"] == spec.evaluate(_goal_plus(), beyond)["safety"]
    with pytest.raises(ValueError, match="tendency"):
        RewardSpec(**{**_fields(spec), "tendency": "both"})


def test_the_one_sided_tendency_pays_most_for_giving_up_and_the_signed_one_does_not(spec):
    """The loophole of eq. 17: a trajectory that leaves the goal once and stays away returns more
    than one that keeps near the goal with small fluctuations; the signed form ranks them the
    other way round, with the discounted returns an agent maximises."""
    t = np.arange(500)
    gamma = 0.99
    near = np.tile(_goal_plus(), (500, 1))
    near[:, 0] += 0.5 * np.sin(t)  # on the goal, fluctuating by 0.05 in normalised units
    idle = np.tile(_goal_plus(rho=-3), (500, 1))  # low density (far from the goal), still
    idle[:10, 0] = np.linspace(5, 2, 10)  # it gets there in 10 s
    signed = RewardSpec(**{**_fields(spec), "tendency": "signed"})

    def ret(h, s):
        return float(np.sum(gamma ** t[:-1] * s.reward(h[:-1], h[1:])))

    assert ret(idle, spec) > ret(near, spec)  # the loophole
    assert ret(idle, signed) < ret(near, signed)  # closed


def test_upper_limit_violation_counts_the_distance_beyond_the_threshold(spec):
    c = reward_components(_goal_plus(), _goal_plus(rho=4), spec)  # density 9 > 8
    assert c["violations"].tolist() == [True, False, False, False, False]
    assert c["safety_distance"] == pytest.approx(0.1)
    assert c["safety"] == pytest.approx(-0.1)
    assert c["tendency"] == pytest.approx(-0.4)
    assert c["reward"] == pytest.approx(-0.5)
    for name in ("i_cut", "i_pump", "vac"):
        assert reward_components(_goal_plus(), _goal_plus(**{name: 3.5}), spec)["safety"] == pytest.approx(
            -0.05
        )
    # a large value on the safe side of a lower limit is no violation
    assert reward_components(_goal_plus(), _goal_plus(rho=-4.5), spec)["safety"] == 0.0


def test_lower_limit_violation_of_flow_velocity(spec):
    c = reward_components(_goal_plus(vel=-2.5), _goal_plus(vel=-4), spec)  # velocity 1 < 2
    assert c["violations"].tolist() == [False, False, False, False, True]
    assert c["safety"] == pytest.approx(-0.1)
    assert c["tendency"] == pytest.approx(-0.15)
    # velocity far above its lower threshold: safe, however far
    high = reward_components(_goal_plus(), _goal_plus(vel=4.9), spec)
    assert not high["violations"].any() and high["safety"] == 0.0
    assert high["reward"] == pytest.approx(-0.49)


def test_only_violated_concerns_enter_the_safety_distance(spec):
    # density 9 (violated by 0.1), velocity 9 (upper side of a lower limit: safe, 0.7 from its threshold),
    # vacuum 7 (below its threshold: safe, 0.1 from it)
    c = reward_components(_goal_plus(), _goal_plus(rho=4, vel=4, vac=2), spec)
    assert c["violations"].tolist() == [True, False, False, False, False]
    assert c["safety_distance"] == pytest.approx(0.1)
    # two violated concerns: the Euclidean norm of their gaps
    c = reward_components(_goal_plus(), _goal_plus(rho=4, i_cut=4.5, vel=-4), spec)
    assert c["violations"].tolist() == [True, True, False, False, True]
    assert c["safety_distance"] == pytest.approx(np.sqrt(0.1**2 + 0.15**2 + 0.1**2))
    # the safety weight scales only the safety term
    heavy = RewardSpec(**{**_fields(spec), "safety_weight": 3.0})
    h = reward_components(_goal_plus(), _goal_plus(rho=4), heavy)
    assert h["reward"] == pytest.approx(-0.4 - 3 * 0.1)


def _fields(spec: RewardSpec) -> dict:
    return {
        k: getattr(spec, k)
        for k in (
            "channels",
            "concerns",
            "sides",
            "minimum",
            "maximum",
            "goal",
            "threshold",
            "alarm",
            "safety_weight",
            "tendency",
        )
    }


def test_vectorised_equals_row_by_row(spec):
    rng = np.random.default_rng(0)
    a, b = rng.uniform(0, 10, size=(2, 300, 5))
    batch = reward_components(a, b, spec)
    assert batch["reward"].shape == (300,) and batch["violations"].shape == (300, 5)
    for i in range(300):
        row = reward_components(a[i], b[i], spec)
        for key, v in row.items():
            np.testing.assert_allclose(batch[key][i], v, rtol=0, atol=1e-15)
    # any leading shape: (B, T, 5)
    np.testing.assert_allclose(
        spec.reward(a.reshape(30, 10, 5), b.reshape(30, 10, 5)), batch["reward"].reshape(30, 10)
    )
    assert spec.violations(b).shape == (300, 5)
    assert (batch["reward"] <= 0).all()
    with pytest.raises(ValueError):
        spec.reward(a[:, :4], b[:, :4])


def test_alarms_are_directional_and_skip_missing_limits(spec):
    h = np.array([[9.6, 5, 5, 9.6, 0.1], [5, 9.6, 5, 5, 5]])
    assert spec.alarms(h).tolist() == [[True, False, False, True, False], [False, True, False, False, False]]


def test_gaussian_thresholds_never_beyond_the_alarm():
    z = gaussian_z(0.95)
    assert z == pytest.approx(1.959964, abs=1e-6)
    mean = np.array([160.0, 40.0, 4.5, 4.5])
    std = np.array([10.0, 5.0, 0.3, 0.1])
    sides = ["high", "high", "low", "low"]
    alarm = np.array([170.0, 65.0, 4.2, 4.2])
    thr, clamped = gaussian_thresholds(mean, std, sides, 0.95, alarm)
    assert thr[0] == 170.0 and clamped[0]  # 160 + 19.6 would exceed the alarm
    assert thr[1] == pytest.approx(40 + 5 * z) and not clamped[1]
    assert thr[2] == 4.2 and clamped[2]  # 4.5 − 0.59 would fall below the low alarm
    assert thr[3] == pytest.approx(4.5 - 0.1 * z) and not clamped[3]
    free, _ = gaussian_thresholds(mean, std, sides, 0.95, np.full(4, np.nan))
    assert free[0] == pytest.approx(160 + 10 * z)


@pytest.fixture(scope="module")
def stage(tmp_path_factory):
    root = tmp_path_factory.mktemp("reward")
    # a tight cutter-current alarm (130 A): its Gaussian threshold (~150 A) would lie beyond it
    alarms = {**ALARMS, "cutter_motor_current_a": (np.nan, 130.0)}
    inputs = write_clean_dir(root, dredger_logs(n=4000, seed=0), alarms=alarms)
    run_som(inputs, root / "som", params=FAST, seed=0)
    lines = []
    res = run_reward(inputs, root / "som", root / "reward", {}, log=lines.append)
    return root, res, lines


def test_run_reward_writes_spec_and_baseline(stage):
    root, res, _ = stage
    assert [p.name for p in res.artifacts] == [
        "spec.json",
        "operator_baseline.json",
        "operator_reward.png",
    ]
    for p in res.artifacts:
        assert p.exists() and p.stat().st_size > 0
    spec_json = json.loads((root / "reward" / "spec.json").read_text())
    assert spec_json["channels"] == [SAFETY[c] for c in SAFETY_CONCERNS]
    assert spec_json["sides"] == list(SAFETY_CONCERNS.values())
    for e in spec_json["per_concern"]:
        assert e["role"] == "safety" and e["som_rank"] >= 1 and 0 <= e["som_contribution"] <= 1
        assert "SOM rank" in e["why"]
    assert spec_json["target"] == TARGET and "goal" in spec_json["concentration"]
    base = json.loads((root / "reward" / "operator_baseline.json").read_text())
    for split in ("train", "test", "all"):
        s = base[split]
        for key in ("reward_mean_per_step", "reward_per_hour", "violation_s_per_hour", "alarm_s_per_hour"):
            assert key in s
        assert set(s["violation_s_per_hour"]) == set(SAFETY_CONCERNS)
    assert base["train"]["rows"] + base["test"]["rows"] == base["all"]["rows"] == 4000
    # no transition across the 60-s gap between the segments nor across the split (runs never cross it)
    assert base["all"]["transitions"] == 4000 - 3
    assert base["all"]["alarm_episodes_per_hour"]["density"] > 0  # the aggressive stretch
    assert len(base["hourly"]) >= 1
    assert "operator_reward_per_hour_test" in res.metrics


def test_thresholds_in_the_stage_never_beyond_the_alarms(stage):
    root, _, _ = stage
    spec = RewardSpec.load(root / "reward" / "spec.json")
    table = pd.read_csv(root / "clean" / "channels.csv").set_index("name")
    for ch, side, thr in zip(spec.channels, spec.sides, spec.threshold):
        limit = table.loc[ch, "alarm_high" if side == "high" else "alarm_low"]
        assert (thr <= limit) if side == "high" else (thr >= limit)
    cutter = next(e for e in spec.meta["per_concern"] if e["concern"] == "cutter_current")
    assert cutter["threshold"] == 130.0 and cutter["threshold_clamped_to_alarm"]
    assert cutter["gaussian_threshold"] > 130.0


def test_goal_is_safe_and_at_high_concentration(stage):
    root, _, _ = stage
    spec = RewardSpec.load(root / "reward" / "spec.json")
    logs = pd.read_parquet(root / "clean" / "logs.parquet")
    train = logs.iloc[: spec.meta["goal_method"]["n_train"]]
    assert not spec.violations(spec.goal).any()
    assert spec.goal[0] > train[SAFETY["density"]].median()  # high concentration
    # the definition: the median of the safe training rows in the top decile of the target
    H = train[list(spec.channels)].to_numpy()
    safe = ~spec.violations(H).any(axis=1)
    y = train[TARGET].to_numpy()
    cut = np.quantile(y[safe], 0.9)
    assert spec.meta["goal_method"]["target_cut"] == pytest.approx(cut)
    np.testing.assert_allclose(spec.goal, np.median(H[safe & (y >= cut)], axis=0))
    assert np.all((spec.goal_normalized >= 0) & (spec.goal_normalized <= 1))


def test_spec_round_trip(stage, tmp_path):
    root, _, _ = stage
    spec = RewardSpec.load(root / "reward" / "spec.json")
    spec.save(tmp_path / "again.json")
    again = RewardSpec.load(tmp_path / "again.json")
    assert again == spec
    assert again.meta == spec.meta
    assert json.loads((tmp_path / "again.json").read_text()) == json.loads(
        (root / "reward" / "spec.json").read_text()
    )
    rng = np.random.default_rng(1)
    h = spec.minimum + rng.uniform(-0.1, 1.1, size=(50, 5)) * (spec.maximum - spec.minimum)
    np.testing.assert_array_equal(spec.reward(h[:-1], h[1:]), again.reward(h[:-1], h[1:]))
    with pytest.raises(ValueError, match="not a reward spec"):
        RewardSpec.from_dict({"format": "something else"})


def test_run_reward_without_som(tmp_path):
    inputs = write_clean_dir(tmp_path, dredger_logs(n=1500, seed=2))
    lines = []
    run_reward(inputs, None, tmp_path / "reward", {"confidence": 0.9}, log=lines.append)
    spec = json.loads((tmp_path / "reward" / "spec.json").read_text())
    assert all(e["som_rank"] is None for e in spec["per_concern"])
    assert spec["threshold_method"]["z"] == pytest.approx(gaussian_z(0.9))
    assert spec["params"]["confidence"] == 0.9
    assert spec["tendency"] == "signed"  # the loophole closed unless the source's form is asked for
    run_reward(inputs, None, tmp_path / "source", {"tendency": "one_sided"})
    assert RewardSpec.load(tmp_path / "source" / "spec.json").tendency == "one_sided"
    assert any("role only" in line for line in lines)


def test_a_held_out_part_without_a_transition_is_reported_not_a_crash(tmp_path):
    """One held-out row has no transition: the baseline says so (None) instead of failing to format it."""
    inputs = write_clean_dir(tmp_path, dredger_logs(n=1500, seed=2), train_fraction=1499.5 / 1500)
    lines = []
    res = run_reward(inputs, None, tmp_path / "reward", log=lines.append)
    base = json.loads((tmp_path / "reward" / "operator_baseline.json").read_text())
    assert base["test"]["rows"] == 1 and base["test"]["transitions"] == 0
    assert base["test"]["reward_mean_per_step"] is None
    assert any("held out: n/a per step" in line for line in lines)
    assert "operator_reward_per_step_test" not in res.metrics


# --------------------------------------------------------------------------- the holdable goal
VELOCITY = SAFETY["velocity"]
LINE_S = 300  # the synthetic discharge line's memory
# a velocity alarm above the Gaussian bound: the limit binds inside the logs' concentrations
LINE_ALARMS = {**ALARMS, VELOCITY: (5.0, np.nan)}


def line_memory_logs(n=8000, seed=0, a=6.4, b=0.08, noise_m_s=0.03, relation="falling") -> pd.DataFrame:
    """:func:`dredger_logs` whose velocity is ``a − b`` × the trailing 300-s mean Cv + noise.

    ``relation="none"``: the velocity is noise about ``a − 15 b``, whatever the
    concentration; ``"rising"``: it rises with the trailing mean instead.
    """
    df = dredger_logs(n=n, seed=seed)
    rng = np.random.default_rng(seed + 100)
    line_cv_pct = df.groupby("segment")[TARGET].transform(lambda s: s.rolling(LINE_S, min_periods=1).mean())
    sign = {"falling": -1.0, "rising": 1.0, "none": 0.0}[relation]
    df[VELOCITY] = a - 15 * b + sign * b * (line_cv_pct - 15) + rng.normal(0, noise_m_s, n)
    return df


def trailing_by_hand(train: pd.DataFrame, window_s: int) -> np.ndarray:
    return train.groupby("run")[TARGET].transform(lambda s: s.rolling(window_s).mean()).to_numpy()


@pytest.fixture(scope="module")
def holdable(tmp_path_factory):
    root = tmp_path_factory.mktemp("holdable")
    inputs = write_clean_dir(root, line_memory_logs(), alarms=LINE_ALARMS)
    lines = []
    res = run_reward(inputs, None, root / "reward", {"goal": "holdable"}, log=lines.append)
    return root, inputs, RewardSpec.load(root / "reward" / "spec.json"), res, lines


def test_trailing_mean_stays_within_one_run():
    from pplc.runs import trailing_mean

    x = np.arange(10, dtype=float)
    run = np.array([0, 0, 0, 0, 0, 1, 1, 1, 1, 1])
    m = trailing_mean(x, run, 3)
    np.testing.assert_array_equal(np.isnan(m), [1, 1, 0, 0, 0, 1, 1, 0, 0, 0])
    np.testing.assert_allclose(m[[2, 3, 4, 7, 8, 9]], [1, 2, 3, 6, 7, 8])
    x[3] = np.nan  # a window holding a NaN has no mean
    assert np.isnan(trailing_mean(x, run, 3)[[3, 4]]).all() and trailing_mean(x, run, 3)[2] == 1


def test_the_line_memory_is_the_window_that_explains_the_velocity(holdable, tmp_path):
    root, inputs, spec, _, _ = holdable
    method = spec.meta["goal_method"]
    assert method["method"] == "holdable" and method["rows_from"] == "holdable"
    # among the default windows, the two neighbours of 300 s; every window's score is recorded
    assert method["window_s"] in (240, 360)
    scores = {s["window_s"]: s["r2"] for s in method["window_scores"]}
    assert list(scores) == [30, 60, 120, 240, 360, 480, 600, 900]
    assert scores[method["window_s"]] == max(scores.values())
    run_reward(inputs, None, tmp_path, {"goal": "holdable", "goal_windows_s": [60, 240, 300, 360, 600]})
    assert RewardSpec.load(tmp_path / "spec.json").meta["goal_method"]["window_s"] == LINE_S


def test_the_holdable_concentration_is_the_hand_computed_one(holdable):
    root, _, spec, _, _ = holdable
    method = spec.meta["goal_method"]
    train = pd.read_parquet(root / "clean" / "logs.parquet").query("split == 'train'")
    cv_line = trailing_by_hand(train, method["window_s"])
    ok = np.isfinite(cv_line)
    v = train[VELOCITY].to_numpy()
    slope, intercept = np.polyfit(cv_line[ok], v[ok], 1)
    margin = -np.quantile(v[ok] - (intercept + slope * cv_line[ok]), 0.1)
    threshold = spec.threshold[4]
    assert threshold == 5.0  # the alarm binds
    fit = method["fit"]
    assert fit["slope"] == pytest.approx(slope) and fit["intercept"] == pytest.approx(intercept)
    assert fit["margin_m_s"] == pytest.approx(margin)
    assert method["holdable_cv_pct"] == pytest.approx((threshold + margin - intercept) / slope)
    # and near the truth: 6.4 − 0.08 cv ≥ 5 + 1.28 × 0.03 (the window found is 60 s off the line's)
    assert method["holdable_cv_pct"] == pytest.approx((6.4 - 5.0 - 1.2816 * 0.03) / 0.08, abs=0.5)


def test_the_holdable_goal_keeps_the_velocity_above_threshold_plus_margin(holdable):
    root, inputs, spec, res, lines = holdable
    method = spec.meta["goal_method"]
    margin, cv = method["fit"]["margin_m_s"], method["holdable_cv_pct"]
    assert spec.goal[4] >= spec.threshold[4] + margin
    assert not spec.violations(spec.goal).any()
    # the rows: safe, their trailing mean in a band about the holdable Cv, at least min_goal_rows
    low, high = method["band_pct"]
    widths = (high - low) / (2 * 0.5)  # the band: whole steps of goal_band_pct either side
    assert low < cv < high and widths == pytest.approx(round(widths)) and widths >= 1
    train = pd.read_parquet(root / "clean" / "logs.parquet").query("split == 'train'")
    cv_line = trailing_by_hand(train, method["window_s"])
    H = train[list(spec.channels)].to_numpy()
    rows = (cv_line >= low) & (cv_line <= high) & ~spec.violations(H).any(axis=1)
    assert rows.sum() == method["n_rows"] >= 10
    np.testing.assert_allclose(spec.goal, np.median(H[rows], axis=0))
    # below the source's goal, which the line cannot hold
    source = run_reward(inputs, None, root / "source", {})
    assert source.metrics["goal_density"] > res.metrics["goal_density"]
    assert method["source_cv_pct"] > cv
    # the stage says so, in its log and its metrics
    assert any(f"line memory {method['window_s']} s" in line and "holdable" in line for line in lines)
    assert res.metrics["goal_window_s"] == method["window_s"]
    assert res.metrics["goal_holdable_cv_pct"] == pytest.approx(cv)
    assert "goal_window_s" not in source.metrics


def test_the_pi_loop_takes_the_holdable_goal(holdable):
    from pplc.controller.pi import concentration_goal

    root, _, spec, _, _ = holdable
    method = spec.meta["goal_method"]
    train = pd.read_parquet(root / "clean" / "logs.parquet").query("split == 'train'")
    cv_line = trailing_by_hand(train, method["window_s"])
    low, high = method["band_pct"]
    safe = ~spec.violations(train[list(spec.channels)].to_numpy()).any(axis=1)
    rows = (cv_line >= low) & (cv_line <= high) & safe
    goal = concentration_goal(train, spec, TARGET)
    assert goal == pytest.approx(np.median(train[TARGET].to_numpy()[rows]))
    assert goal == pytest.approx(method["goal_cv_pct"])
    cut = method["target_cut"]  # the source's rows would give a higher one
    assert goal < np.median(train[TARGET].to_numpy()[safe & (train[TARGET].to_numpy() >= cut)])


def test_the_source_goal_is_unchanged_by_the_holdable_settings(stage, tmp_path):
    root, _, _ = stage
    inputs = {"logs": root / "clean" / "logs.parquet", "channels": root / "clean" / "channels.csv"}
    inputs["contributions"] = root / "som" / "contributions.csv"
    other = {
        "goal_windows_s": [50, 500],
        "goal_margin_quantile": 0.4,
        "goal_band_pct": 3.0,
        "goal_min_r2": 0.9,
    }
    run_reward(inputs, None, tmp_path, {"goal": "top_quantile", **other})
    before = json.loads((root / "reward" / "spec.json").read_text())
    after = json.loads((tmp_path / "spec.json").read_text())
    assert before.pop("params")["goal"] == "top_quantile"  # the stage's default is the source's
    assert after.pop("params") != {}
    assert after == before
    assert list(after["goal_method"]) == [
        "method",
        "basis",
        "target",
        "quantile",
        "target_cut",
        "n_rows",
        "n_safe_rows",
        "n_train",
        "statistic",
    ]


@pytest.mark.parametrize("relation, says", [("none", "no relation"), ("rising", "does not fall")])
def test_logs_without_the_relation_fall_back_to_the_source_goal(tmp_path, relation, says):
    inputs = write_clean_dir(tmp_path, line_memory_logs(relation=relation), alarms=LINE_ALARMS)
    lines = []
    res = run_reward(inputs, None, tmp_path / "holdable", {"goal": "holdable"}, log=lines.append)
    run_reward(inputs, None, tmp_path / "source", {"goal": "top_quantile"})
    spec = RewardSpec.load(tmp_path / "holdable" / "spec.json")
    source = RewardSpec.load(tmp_path / "source" / "spec.json")
    method = spec.meta["goal_method"]
    assert method["rows_from"] == "top_quantile" and says in method["why"]
    assert method["window_s"] in (30, 60, 120, 240, 360, 480, 600, 900) and method["holdable_cv_pct"] is None
    assert any(line.startswith("reward: warning: holdable goal") and says in line for line in lines)
    np.testing.assert_array_equal(spec.goal, source.goal)
    assert method["target_cut"] == source.meta["goal_method"]["target_cut"]
    assert "goal_holdable_cv_pct" not in res.metrics and "goal_window_s" in res.metrics
