"""Screen: Pearson (eq. 2) and MIC (eq. 4, minepy's values), thresholds, cache, Fig. 10."""

import json

import numpy as np
import pandas as pd
import pytest
from conftest import ROLE_ARGS, synthetic_logs
from minepy import MINE

from pplc.cli import main
from pplc.metrics import pearson
from pplc.screen import Params, mic_scores, plot_fig10, run


@pytest.fixture(scope="module")
def clean_dir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("screen")
    df = synthetic_logs(n=800, seed=3)
    rng = np.random.default_rng(5)
    df["unrelated_noise"] = rng.normal(size=len(df))
    df["cv_squared_like"] = (df["cv_pct"] - df["cv_pct"].mean()) ** 2 + rng.normal(0, 0.1, len(df))
    df.to_csv(tmp / "logs.csv", index=False)
    assert main(["ingest", str(tmp / "logs.csv"), str(tmp / "clean"), *ROLE_ARGS]) == 0
    return tmp / "clean"


def test_pearson_matches_numpy():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(300, 4))
    y = X[:, 0] * 2 + rng.normal(size=300)
    X[:, 3] = 1.0
    r = pearson(X, y)
    for j in range(3):
        assert r[j] == pytest.approx(np.corrcoef(X[:, j], y)[0, 1])
    assert r[3] == 0.0


def test_mic_equals_minepy_and_resumes_from_cache(tmp_path):
    rng = np.random.default_rng(1)
    y = rng.normal(size=400)
    X = np.column_stack([np.sin(3 * y) + 0.1 * rng.normal(size=400), rng.normal(size=400)])
    lines = []
    values = mic_scores(X, y, ["a", "b"], backend="minepy", threads=2, cache_dir=tmp_path, log=lines.append)
    for j in range(2):
        m = MINE(alpha=0.6, c=15, est="mic_approx")
        m.compute_score(X[:, j], y)
        assert values[j] == pytest.approx(m.mic(), abs=1e-12)
    assert values[0] > 0.5 > values[1]
    assert sum("MIC" in line for line in lines) == 2
    lines.clear()
    again = mic_scores(X, y, ["a", "b"], backend="minepy", cache_dir=tmp_path, log=lines.append)
    np.testing.assert_array_equal(values, again)
    assert "2 MIC values from the cache, 0 to compute" in lines[0]
    lines.clear()  # the other backend does not take these values from the cache: the key names it
    mic_scores(X, y, ["a", "b"], backend="pplc", cache_dir=tmp_path, log=lines.append)
    assert not any("from the cache" in line for line in lines)


def test_run_screen_selects_related_channels_and_keeps_safety(clean_dir, tmp_path):
    out = tmp_path / "screen"
    inputs = {"logs": clean_dir / "logs.parquet", "channels": clean_dir / "channels.csv"}
    params = Params(mic_backend="minepy", pearson_threshold=0.5, mic_threshold=0.5)
    res = run(inputs, out, params, threads=2, log=lambda m: None)
    scores = pd.read_csv(out / "scores.csv")
    sel = json.loads((out / "selected.json").read_text())
    kept = set(scores.loc[scores["kept"], "channel"])
    assert "unrelated_noise" not in kept and "air_temp_degc" not in kept
    assert "density_t_m3" in kept  # strongly, linearly related
    assert "cv_squared_like" in kept  # related, but not linearly: found by MIC
    row = scores.set_index("channel").loc["cv_squared_like"]
    assert abs(row["pearson"]) < 0.5 <= row["mic"]
    assert sel["channels"][0] == "cv_pct" and "swing_m_min" not in sel["channels"]
    assert set(sel["safety"].values()) <= set(sel["channels"])  # safety channels always kept
    assert "swing_m_min" not in set(scores["channel"])
    assert res.metrics["n_kept"] == len(kept)
    assert sel["n_train"] == int(800 * 0.8)  # ingest's split, not recomputed


def test_fig10_draws_every_channel_coloured_by_its_fate():
    scores = pd.DataFrame(
        {
            "channel": ["a", "b", "c", "d"],
            "pearson": [0.9, -0.1, 0.05, 0.3],
            "mic": [0.8, 0.6, 0.1, 0.2],
            "kept": [True, True, False, True],
        }
    )
    fig = plot_fig10(scores, 0.25, 0.25, safety_only=["d"])
    top, bottom = fig.axes[:2]
    colours = [tuple(round(c, 3) for c in bar.get_facecolor()[:3]) for bar in top.patches]
    assert len(top.patches) == len(bottom.patches) == 4
    from matplotlib.colors import to_rgb

    blue, orange, grey = (
        tuple(round(c, 3) for c in to_rgb(n)) for n in ("tab:blue", "tab:orange", "lightgray")
    )
    assert sorted(colours) == sorted([blue, blue, orange, grey])
    heights = sorted(round(bar.get_height(), 3) for bar in top.patches)
    assert heights == [0.05, 0.1, 0.3, 0.9]  # |Pearson|, signs dropped
    assert [t.get_text() for t in bottom.get_xticklabels()] == ["a", "b", "d", "c"]  # by best score


def test_running_totals_are_never_selected():
    from pplc.screen import is_counter

    rng = np.random.default_rng(0)
    rate = np.abs(rng.normal(1, 0.3, 500))
    flag = np.tile(np.repeat([0.0, 1.0], 25), 10)
    noisy_total = np.cumsum(rate) + rng.normal(0, 0.01, 500)
    X = np.column_stack(
        [np.cumsum(rate), np.repeat(np.arange(50.0), 10), noisy_total, rng.normal(size=500), flag]
    )
    assert is_counter(X).tolist() == [True, True, True, False, False]


def test_drifting_channels_are_flagged():
    from pplc.screen import drift_ratio

    rng = np.random.default_rng(1)
    t = np.arange(8000)
    stationary = np.sin(2 * np.pi * t / 120) + 0.3 * rng.normal(size=8000)
    wander = np.cumsum(rng.normal(size=8000)) * 0.1 + 0.1 * rng.normal(size=8000)
    level_shift = np.where(t < 4000, 950.0, 930.0) + rng.normal(0, 2, 8000)
    ratios = drift_ratio(np.column_stack([stationary, wander, level_shift]))
    assert ratios[0] < 0.2 and ratios[1] > 1.0 and ratios[2] > 1.0


def test_the_mic_parts_merged_give_the_screen_of_one_job(clean_dir, tmp_path):
    """screen-mic per group, then the screen: the files of one screen job, to the byte."""
    from pplc import screen_mic
    from pplc.config import job_params
    from pplc.io import UserInputError

    inputs = {"logs": clean_dir / "logs.parquet", "channels": clean_dir / "channels.csv"}
    quiet = {"threads": 1, "log": lambda m: None}
    run(inputs, tmp_path / "whole", Params(), **quiet)
    parts = [tmp_path / "mic" / f"{g}.csv" for g in range(3)]
    for g in range(3):
        screen_mic.run(inputs, tmp_path / "mic", screen_mic.Params(groups=3, group=g), **quiet)
    run({**inputs, "mic": parts}, tmp_path / "merged", Params(groups=3), **quiet)
    for name in ("scores.csv", "selected.json"):
        assert (tmp_path / "merged" / name).read_bytes() == (tmp_path / "whole" / name).read_bytes()
    sizes = [len(pd.read_csv(p)) for p in parts]
    n = json.loads((tmp_path / "whole" / "selected.json").read_text())["n_candidates"]
    assert sum(sizes) == n and max(sizes) - min(sizes) <= 1
    with pytest.raises(UserInputError, match="the MIC parts lack"):
        run({**inputs, "mic": parts[:2]}, tmp_path / "short", Params(groups=3), **quiet)
    with pytest.raises(UserInputError, match="other settings"):
        run({**inputs, "mic": parts}, tmp_path / "other", Params(groups=3, mic_c=10), **quiet)
    with pytest.raises(UserInputError, match="groups count from 0"):
        screen_mic.run(inputs, tmp_path / "mic", screen_mic.Params(groups=3, group=3), **quiet)
    # the rule's wildcard is a string: the job receives the group as a number
    assert job_params({"screen": {"groups": 3}}, "screen-mic", group="2") == {"groups": 3, "group": 2}
