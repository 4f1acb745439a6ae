"""The data facts ingest decides once: the chronological split and the contiguous runs."""

import numpy as np
import pandas as pd
from conftest import ROLE_ARGS, synthetic_logs

from pplc.cli import main
from pplc.runs import chronological_split, drop_rows, run_ids, transitions, window_ends


def _frame(segment, split):
    n = len(segment)
    seg, spl = np.asarray(segment), np.asarray(split)
    return pd.DataFrame(
        {
            "timestamp": pd.Timestamp("2024-01-01") + pd.to_timedelta(np.arange(n), unit="s"),
            "segment": seg,
            "split": spl,
            "run": run_ids(seg, spl),
            "x": np.arange(n, dtype=float),
        }
    )


def test_runs_break_at_every_segment_and_at_the_split():
    split = chronological_split(10, 0.6)
    assert split.tolist() == ["train"] * 6 + ["test"] * 4
    f = _frame([0, 0, 0, 1, 1, 1, 1, 1, 1, 1], split)
    assert f["run"].tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2, 2]
    assert transitions(f).tolist() == [0, 1, 3, 4, 6, 7, 8]
    ends = window_ends(f, window=2, horizon=1)
    assert ends["train"].tolist() == [1, 4] and ends["test"].tolist() == [7, 8]


def test_dropping_rows_cuts_the_run_there_and_keeps_the_split():
    f = _frame([0] * 8, ["train"] * 5 + ["test"] * 3)
    keep = np.ones(8, bool)
    keep[2] = False
    g = drop_rows(f, keep)
    assert g["x"].tolist() == [0, 1, 3, 4, 5, 6, 7]
    assert g["run"].tolist() == [0, 0, 1, 1, 2, 2, 2]  # cut at the dropped row and at the split
    assert g["split"].tolist() == ["train"] * 4 + ["test"] * 3
    assert transitions(g).tolist() == [0, 2, 4, 5]  # 1 -> 3 is not one second


def test_ingest_writes_runs_that_cross_no_gap(tmp_path):
    df = synthetic_logs(n=900)
    df.loc[400:460, "cv_pct"] = np.nan  # a 61 s dropout of the target cuts the series
    df.to_csv(tmp_path / "logs.csv", index=False)
    assert main(["ingest", str(tmp_path / "logs.csv"), str(tmp_path / "clean"), *ROLE_ARGS]) == 0
    clean = pd.read_parquet(tmp_path / "clean" / "logs.parquet")
    assert clean["segment"].nunique() == 2
    seconds = clean["timestamp"].diff().dt.total_seconds().to_numpy()[1:]
    same_run = clean["run"].to_numpy()[1:] == clean["run"].to_numpy()[:-1]
    assert (seconds[same_run] == 1).all()  # within a run every step is one second
    for _, g in clean.groupby("run"):
        assert g["segment"].nunique() == 1 and g["split"].nunique() == 1
    assert clean["run"].nunique() == 3  # two segments, the second cut by the split
    assert (clean["split"] == "train").sum() == int(len(clean) * 0.8)
