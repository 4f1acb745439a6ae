"""The plant's hour figure and scripts/diagnose_violations.py, on small synthetic rollouts."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from test_evaluate import _spec

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "diagnose_violations.py"


def _rollout(name, seed, start, setpoint, cv, velocity, env="plant", density=1.2) -> pd.DataFrame:
    """One rollout's rows as ``rollouts.parquet`` holds them (float32 channels)."""
    n = len(setpoint)
    channels = {
        "setpoint_m_min": setpoint,
        "density": density,
        "cutter_current": 100.0,
        "pump_current": 150.0,
        "vacuum": 40.0,
        "velocity": velocity,
        "concentration_pct": cv,
    }
    frame = pd.DataFrame({k: np.full(n, v, dtype=np.float32) for k, v in channels.items()})
    frame.insert(0, "t_s", np.arange(1, n + 1, dtype=np.int32))
    for i, (key, value) in enumerate((("controller", name), ("seed", np.int16(seed)), ("env", env),
                                      ("start", np.int32(start)))):  # fmt: skip
        frame.insert(i, key, value)
    return frame


def _frame(frames) -> pd.DataFrame:
    out = pd.concat(frames, ignore_index=True)
    for c in ("controller", "env"):
        out[c] = out[c].astype("category")
    return out


def _hour_frame(n=600, guard=True) -> pd.DataFrame:
    """Operator, TD3 seeds 0-2 and (optionally) TD3 inside the guard from starts 10, 20, 30 on the plant.

    TD3's seconds below the velocity threshold (4.4) at start s: ``low[seed][s]``; seed 1's mean
    (over starts, any concern) is nearest the pooled mean, and its median start is 20.
    """
    low = {0: {10: 0, 20: 0, 30: 30}, 1: {10: 50, 20: 100, 30: 300}, 2: {10: 400, 20: 400, 30: 400}}
    t = np.arange(n)
    frames = []
    for start in (10, 20, 30):
        frames.append(_rollout("operator", -1, start, np.full(n, 12.0), 10 + np.sin(t / 50), np.full(n, 5.0)))
        frames.append(_rollout("operator", -1, start, np.full(20, 12.0), np.full(20, 10.0), np.full(20, 4.0),
                               env="learned"))  # fmt: skip
        for seed in (0, 1, 2):
            vel = np.where(t >= n - low[seed][start], 4.2, 4.9)
            frames.append(_rollout("td3", seed, start, 16 + 2 * np.sin(t / 80), 12 + np.sin(t / 40), vel))
            if guard:
                frames.append(_rollout("td3+guard", seed, start, np.full(n, 14.0), np.full(n, 11.0),
                                       np.where(t >= n - 5, 4.3, 4.7)))  # fmt: skip
    return _frame(frames)


@pytest.mark.parametrize("guard", [True, False])
def test_hour_figure_picks_the_typical_seed_and_start_and_writes_a_png(tmp_path, guard):
    from pplc.evaluate.figures import hour_choice, plot_hour_plant
    from pplc.io import save_figure

    spec = _spec()
    frame = _hour_frame(guard=guard)
    choice = hour_choice(frame, spec)
    # per seed the mean seconds beyond a threshold: 10, 150, 400; pooled 186.7: seed 1 is nearest
    assert (choice["subject"], choice["seed"]) == ("td3", 1)
    assert choice["violation_s_seed"] == pytest.approx(150.0)
    assert choice["violation_s_pooled"] == pytest.approx(560 / 3)
    assert (choice["start"], choice["low_s"], choice["low_s_median"], choice["starts"]) == (20, 100, 100.0, 3)
    fig = plot_hour_plant(frame, spec)
    labels = [line.get_label() for line in fig.axes[2].get_lines()]
    assert "TD3 seed 1: 100 s below 4.40 m/s" in labels and "operator: 0 s below 4.40 m/s" in labels
    assert ("TD3 seed 1 inside the guard: 5 s below 4.40 m/s" in labels) == guard
    save_figure(tmp_path / "hour_plant.png", fig)
    assert (tmp_path / "hour_plant.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_hour_figure_without_td3_or_plant():
    from pplc.evaluate.figures import hour_choice, plot_hour_plant

    spec, frame = _spec(), _hour_frame(guard=False)
    only_operator = frame[frame["controller"] == "operator"]
    choice = hour_choice(only_operator, spec)
    assert (choice["subject"], choice["start"], choice["low_s"]) == ("operator", 10, 0)
    assert plot_hour_plant(only_operator, spec) is not None
    learned_only = frame[frame["env"] == "learned"]
    assert hour_choice(learned_only, spec) is None and plot_hour_plant(learned_only, spec) is None


def _script():
    spec = importlib.util.spec_from_file_location("diagnose_violations", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_preceding_means_are_the_seconds_before_and_the_diagnosis_matches_a_hand_count(tmp_path):
    """Windows 2 and 3 s, a line of 4 s: every statistic from second 5 (index 4) on, by hand."""
    d = _script()
    np.testing.assert_allclose(
        d.preceding_mean([1.0, 2.0, 3.0, 4.0, 5.0], 2), [np.nan, np.nan, 1.5, 2.5, 3.5]
    )
    np.testing.assert_allclose(d.preceding_mean([1.0, 2.0, 3.0], 3), [np.nan] * 3)
    np.testing.assert_allclose(d.preceding_mean([1.0, 2.0], 3), [np.nan] * 2)

    sp = np.array([10, 12, 14, 16, 18, 20, 22, 24, 26, 28], dtype=float)
    cv = np.array([5, 6, 7, 8, 9, 10, 11, 12, 13, 14], dtype=float)
    vel = np.array([4.9, 4.3, 4.9, 4.9, 4.9, 4.3, 4.3, 4.9, 4.3, 4.9])  # low at 1 (too early), 5, 6, 8
    op_vel = np.array([4.9, 4.9, 4.9, 4.9, 4.9, 4.9, 4.3, 4.9, 4.9, 4.9])  # low at 6
    op_cv = np.full(10, 8.0)
    root = tmp_path / "results"
    (root / "eval").mkdir(parents=True)
    (root / "reward").mkdir()
    _spec().save(root / "reward/spec.json")
    frame = _frame([_rollout("operator", -1, 7, np.full(10, 11.0), op_cv, op_vel),
                    _rollout("td3", 0, 7, sp, cv, vel, density=[1.2] * 9 + [1.5])])  # fmt: skip
    frame["blocked"] = (frame["controller"] == "td3") & (frame["t_s"] == 9)  # index 8: the line blocked
    frame.to_parquet(root / "eval/rollouts.parquet", index=False)

    out = d.diagnose(root, "td3", None, transit_s=4, replay=False, windows=(2, 3))
    low = out["preceding"]["td3_low"]
    assert low["seconds"] == 3 and low["left_out_before_full_windows"] == 1
    # the 2 s before index 5: sp[3:5] = 16, 18; before 6: 18, 20; before 8: 22, 24
    assert low["setpoint_2s_m_min"]["mean"] == pytest.approx((17 + 19 + 23) / 3)
    assert low["setpoint_3s_m_min"]["mean"] == pytest.approx((16 + 18 + 22) / 3)  # sp[2:5], sp[3:6], sp[5:8]
    assert low["cv_pct"]["mean"] == pytest.approx((10 + 11 + 13) / 3)
    assert low["line_cv_pct"]["mean"] == pytest.approx((7.5 + 8.5 + 10.5) / 3)  # cv[1:5], cv[2:6], cv[4:8]
    assert low["blocked_seconds"] == 1
    free = out["preceding"]["td3_low_unblocked"]
    assert free["seconds"] == 2 and free["setpoint_2s_m_min"]["mean"] == pytest.approx((17 + 19) / 2)
    assert out["preceding"]["td3_all"]["seconds"] == 6
    every = out["preceding"]["td3_all"]
    assert every["setpoint_2s_m_min"]["mean"] == pytest.approx((15 + 17 + 19 + 21 + 23 + 25) / 6)
    assert out["preceding"]["operator_low"]["seconds"] == 1
    seconds = out["violation_s"]["td3"]["mean"]
    assert (seconds["velocity"], seconds["density"], seconds["any"], seconds["blocked"]) == (4, 1, 5, 1)
    # the level: the operator's line mean at its onset (8 %); TD3's line is above it from index 6 (8.5)
    # on: onset 5 (line 7.5) is below it, onset 8 began 2 s after the crossing at index 6
    lead = out["lead"]
    assert lead["level_line_cv_pct"] == pytest.approx(8.0)
    assert lead["td3"]["onsets"] == 2 and lead["td3"]["line_below_level_at_onset"] == 1
    assert lead["td3"]["lead_s_median"] == 2 and lead["td3"]["censored"] == 0

    done = subprocess.run(
        [sys.executable, str(SCRIPT), "--results", str(root), "--no-replay", "--transit-s", "4",
         "--windows-s", "2", "3", "--out", str(tmp_path / "d.json")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "d.json").read_text())["preceding"]["td3_low"]["seconds"] == 3
    assert "td3 low" in done.stdout
    done = subprocess.run([sys.executable, str(SCRIPT), "--results", str(tmp_path / "none"), "--no-replay"],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 2 and done.stderr.startswith("error: ")
    assert "rollouts.parquet: not found" in done.stderr


FLAT = {"setpoint_m_min": 12.0, "concentration_pct": 12.0, "production_m3_h": 900.0,
        "insitu_production_m3_h": 1000.0}  # fmt: skip
FLAGS = {"swinging": True, "forced_stop": False, "blocked": False}


def _parts(folder: Path, spec, plant=True) -> list[Path]:
    """evaluate-rollouts parts of the operator and TD3 (seeds 0, 1) from two starts."""
    from pplc.evaluate.rollouts import part_frame
    from pplc.evaluate.trajectory import Trajectory

    rng = np.random.default_rng(0)
    paths = []
    for name, seeds in (("operator", (-1,)), ("td3", (0, 1))):
        trs = []
        for env, n in (("learned", 20), ("plant", 40)) if plant else (("learned", 20),):
            for seed in seeds:
                for start in (5, 9):
                    h = np.tile([1.2, 100.0, 150.0, 40.0, 4.6], (n, 1)) + rng.normal(0, 0.3, (n, 5))
                    flat = {k: np.full(n, v) for k, v in FLAT.items()}
                    flags = {k: np.full(n, v) for k, v in FLAGS.items()}
                    meta = {"controller": name, "seed": seed, "env": env, "start": start}
                    trs.append(Trajectory(**flat, **flags, h=h, h0=h[0].copy(), meta=meta))
        paths.append(folder / f"{name}.parquet")
        part_frame(trs, list(spec.concerns)).to_parquet(paths[-1], index=False)
    return paths


@pytest.mark.parametrize("plant", [True, False])
def test_the_evaluate_stage_writes_the_hour_only_with_the_plant(tmp_path, plant):
    from pplc.evaluate.stage import Params, run

    spec = _spec()
    spec.save(tmp_path / "spec.json")
    parts = _parts(tmp_path, spec, plant)
    result = run({"parts": parts, "reward": tmp_path / "spec.json"}, tmp_path / "eval",
                 Params(horizon_s=20, long_horizon_s=40), log=lambda _: None)  # fmt: skip
    assert (tmp_path / "eval/hour_plant.png").exists() == plant
    assert (tmp_path / "eval/hour_plant.png" in result.artifacts) == plant
