"""Ingest: repairs on synthetic logs, and each bad-input case of the issue."""

import json

import numpy as np
import pandas as pd
import pytest
from conftest import ROLE_ARGS, run_pplc, synthetic_logs

from pplc.cleaning import hampel, interpolate_short_gaps, mask_stuck
from pplc.cli import main


def _ingest(tmp_path, df=None, *, name="logs.csv", extra=(), raw_text=None):
    src = tmp_path / name
    if raw_text is not None:
        src.write_bytes(raw_text)
    elif name.endswith(".parquet"):
        df.to_parquet(src, index=False)
    else:
        df.to_csv(src, index=False)
    out = tmp_path / "clean"
    rc = main(["ingest", str(src), str(out), *ROLE_ARGS, *extra])
    return rc, src, out


def _report(out):
    return json.loads((out / "report.json").read_text())


def test_clean_log_passes_through(tmp_path, logs_df):
    rc, _, out = _ingest(tmp_path, logs_df)
    assert rc == 0
    clean = pd.read_parquet(out / "logs.parquet")
    assert len(clean) == len(logs_df)
    assert list(clean.columns[:4]) == ["timestamp", "segment", "split", "run"]
    assert (clean["segment"] == 0).all()
    n_train = int(len(clean) * 0.8)
    assert (clean["split"].iloc[:n_train] == "train").all() and (
        clean["split"].iloc[n_train:] == "test"
    ).all()
    assert clean["run"].tolist() == [0] * n_train + [1] * (
        len(clean) - n_train
    )  # a run never crosses the split
    np.testing.assert_allclose(clean["cv_pct"], logs_df["cv_pct"])
    table = pd.read_csv(out / "channels.csv")
    roles = dict(zip(table["name"], table["role"].fillna("")))
    assert roles["cv_pct"] == "target" and roles["swing_m_min"] == "action"
    assert roles["vacuum_kpa"] == "safety"
    rep = _report(out)
    assert rep["roles"]["safety"]["velocity"] == "velocity_m_s"
    assert rep["dropped"] == {"pump_running_flag": "constant"}


def test_parquet_input_and_slow_irregular_sampling(tmp_path):
    df = synthetic_logs(n=300, dt_s=2.0)
    jitter = np.random.default_rng(1).uniform(-0.3, 0.3, len(df))
    df["time"] = df["time"] + pd.to_timedelta(jitter, unit="s")
    rc, _, out = _ingest(tmp_path, df, name="logs.parquet")
    assert rc == 0
    clean = pd.read_parquet(out / "logs.parquet")
    assert (np.diff(clean["timestamp"].to_numpy()).astype("timedelta64[s]").astype(int) == 1).all()
    assert len(clean) == pytest.approx(2 * len(df), abs=2)
    assert _report(out)["resampled"] is True


def test_fast_sampling_is_averaged_per_second(tmp_path):
    df = synthetic_logs(n=3000, dt_s=0.1)
    rc, _, out = _ingest(tmp_path, df)
    assert rc == 0
    clean = pd.read_parquet(out / "logs.parquet")
    assert len(clean) == pytest.approx(300, abs=1)


@pytest.mark.parametrize("max_nan_fraction", [0.01, 0.5])
def test_spikes_gaps_stuck_and_long_gap(tmp_path, max_nan_fraction):
    df = synthetic_logs(n=1200)
    df.loc[100, "vacuum_kpa"] = 400.0  # a spike
    df.loc[200:210, "cutter_a"] = np.nan  # a short dropout, interpolated
    df.loc[500:560, "cv_pct"] = np.nan  # a long gap in the target: the series is cut
    df.loc[800:1000, "air_temp_degc"] = df.loc[800, "air_temp_degc"]  # a stuck sensor
    params = {"max_interp_s": 20, "stuck_run_s": 100, "max_nan_fraction": max_nan_fraction}
    rc, _, out = _ingest(tmp_path, df, extra=["--params", json.dumps(params)])
    assert rc == 0
    clean = pd.read_parquet(out / "logs.parquet")
    rep = _report(out)
    assert rep["repairs"]["vacuum_kpa"]["spikes"] >= 1
    assert clean["vacuum_kpa"].max() < 100
    assert rep["repairs"]["cutter_a"]["interpolated"] == 11
    assert rep["repairs"]["air_temp_degc"]["stuck"] == 201
    assert not clean.isna().any().any()
    if max_nan_fraction < 201 / 1200:  # the stuck channel would cut too much: dropped instead
        assert rep["dropped"]["air_temp_degc"].startswith("missing 16.8%")
        assert len(rep["segments"]) == 2 and len(clean) == 1200 - 61
    else:  # kept: its stuck stretch cuts the series too
        assert "air_temp_degc" in clean.columns
        assert len(rep["segments"]) == 3 and len(clean) == 1200 - 61 - 201
    # No segment spans a cut: within a segment the timestamps step by exactly 1 s.
    for _, seg in clean.groupby("segment"):
        steps = np.diff(seg["timestamp"].to_numpy()).astype("timedelta64[s]").astype(int)
        assert (steps == 1).all()


def test_repair_functions():
    x = np.array([1.0, 2, np.nan, np.nan, 5, np.nan, np.nan, np.nan, 9])
    y, n = interpolate_short_gaps(x, 2)
    assert n == 2 and y[2] == 3 and y[3] == 4 and np.isnan(y[5:8]).all()
    noisy = pd.Series(np.sin(np.arange(200) / 10) + 0.01 * np.random.default_rng(0).normal(size=200))
    noisy[50] = 10
    filtered, n = hampel(noisy, 5, 5.0)
    assert n == 1 and abs(filtered[50]) < 1.5
    z = np.random.default_rng(0).normal(size=300)
    z[100:160] = z[100]
    masked, n = mask_stuck(z, 50)
    assert n == 60 and np.isnan(masked[100:160]).all() and not np.isnan(masked[:100]).any()


# --- bad input: one line, non-zero exit, nothing written ---------------------------------


def _bad(tmp_path, capsys, df=None, **kw):
    rc, src, out = _ingest(tmp_path, df, **kw)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert not out.exists() or not any(out.iterdir())
    assert len(err) == 1 and err[0].startswith("error: ")
    return err[0], src


def test_misspelled_role_column(tmp_path, capsys, logs_df):
    msg, src = _bad(tmp_path, capsys, logs_df.rename(columns={"cv_pct": "cv_pc"}))
    assert str(src) in msg and "column 'cv_pct'" in msg and "did you mean 'cv_pc'" in msg


def test_unparseable_timestamp(tmp_path, capsys, logs_df):
    df = logs_df.astype({"time": str})
    df.loc[4, "time"] = "yesterday noon"
    msg, _ = _bad(tmp_path, capsys, df)
    assert "column 'time'" in msg and "row 5" in msg and "yesterday noon" in msg


def test_timestamps_backwards(tmp_path, capsys, logs_df):
    df = logs_df.copy()
    df.loc[9, "time"] = df.loc[2, "time"]
    msg, _ = _bad(tmp_path, capsys, df)
    assert "row 10" in msg and "backwards" in msg


def test_duplicated_timestamp(tmp_path, capsys, logs_df):
    df = logs_df.copy()
    df.loc[10, "time"] = df.loc[9, "time"]
    msg, _ = _bad(tmp_path, capsys, df)
    assert "row 11" in msg and "duplicated" in msg


def test_text_in_numeric_column(tmp_path, capsys, logs_df):
    df = logs_df.astype({"pump_a": object})
    df.loc[6, "pump_a"] = "n/a?"
    msg, _ = _bad(tmp_path, capsys, df)
    assert "column 'pump_a'" in msg and "row 7" in msg and "n/a?" in msg


def test_empty_file(tmp_path, capsys):
    msg, _ = _bad(tmp_path, capsys, raw_text=b"")
    assert "empty" in msg


def test_header_only(tmp_path, capsys):
    msg, _ = _bad(tmp_path, capsys, raw_text=b"time,cv_pct,swing_m_min\n")
    assert "no data rows" in msg


def test_not_csv_or_parquet(tmp_path, capsys):
    msg, _ = _bad(tmp_path, capsys, name="logs.xlsx", raw_text=b"PK\x03\x04\x00\x00binary")
    assert "not a CSV or Parquet file" in msg
    msg, _ = _bad(tmp_path, capsys, name="fake.parquet", raw_text=b"hello, world\n1,2\n")
    assert "Parquet" in msg


def test_target_entirely_nan(tmp_path, capsys, logs_df):
    df = logs_df.assign(cv_pct=np.nan)
    msg, _ = _bad(tmp_path, capsys, df)
    assert "column 'cv_pct'" in msg and "NaN" in msg


def test_too_few_rows_for_window(tmp_path, capsys):
    msg, _ = _bad(tmp_path, capsys, synthetic_logs(n=30), extra=["--window", "7"])
    assert "30 rows" in msg and "at least 40" in msg


def test_cli_subprocess_has_no_traceback(tmp_path, logs_df):
    df = logs_df.astype({"pump_a": object})
    df.loc[3, "pump_a"] = "ERR"
    src = tmp_path / "bad.csv"
    df.to_csv(src, index=False)
    res = run_pplc("ingest", src, tmp_path / "out", *ROLE_ARGS)
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    assert res.stderr.strip() == f"error: {src}, column 'pump_a', row 4: text 'ERR' in a numeric column"
    assert not (tmp_path / "out").exists()


def test_hampel_leaves_steps_and_quantised_ramps_alone():
    setpoint = pd.Series(np.repeat([10.0, 12.0, 11.0, 14.0, 13.5, 16.0], [30, 4, 3, 40, 2, 30]))
    filtered, n = hampel(setpoint, 5, 5.0)
    assert n == 0 and filtered.equals(setpoint)
    rng = np.random.default_rng(0)
    ramp = pd.Series(np.round(np.linspace(0, 3, 2000) + rng.normal(0, 0.02, 2000), 1))
    assert hampel(ramp, 5, 5.0)[1] == 0
    ramp[700] += 2.0  # a gross error still is a spike
    filtered, n = hampel(ramp, 5, 5.0)
    assert n == 1 and abs(filtered[700] - ramp[699]) < 0.2


def test_ingest_copes_with_the_plant_logs_imperfections(tmp_path):
    """Dropouts, spikes and a stuck sensor of the embedded dredger's logs are repaired, not invented."""
    from pplc.channels import Roles, read_channel_table
    from pplc.ingest import Params, run
    from pplc.plant import run_simulation

    sim = run_simulation(hours=1.0, seed=0)
    sim.logs.to_parquet(tmp_path / "logs.parquet", index=False)
    sim.channels.to_csv(tmp_path / "channels.csv", index=False)
    roles = read_channel_table(tmp_path / "channels.csv").roles()
    assert isinstance(roles, Roles) and roles.target == "slurry_cv_pct"
    assert set(roles.safety) == {"density", "cutter_current", "pump_current", "vacuum", "velocity"}
    assert sim.logs.isna().any().any()  # the raw logs do have dropouts
    inputs = {"logs": tmp_path / "logs.parquet", "channels": tmp_path / "channels.csv"}
    run(inputs, tmp_path / "clean", Params(), log=lambda m: None)
    clean = pd.read_parquet(tmp_path / "clean" / "logs.parquet")
    rep = _report(tmp_path / "clean")
    assert not clean.isna().any().any()
    assert rep["rows_out"] > 0.8 * len(sim.logs)
    totals = {k: sum(r[k] for r in rep["repairs"].values()) for k in ("spikes", "stuck", "interpolated")}
    injected = sim.fault_rows
    assert injected["spike_samples"] > 0
    # Most injected spikes are found, and the filter does not "repair" much more than was injected.
    assert 0.5 * injected["spike_samples"] <= totals["spikes"] <= 3 * injected["spike_samples"] + 20
    if injected["stuck_samples"] >= Params().stuck_run_s:
        assert totals["stuck"] >= Params().stuck_run_s
    assert totals["interpolated"] >= int(sim.logs.isna().sum().sum() * 0.5)
    # The action (operator setpoint) is passed through untouched except where it was missing.
    raw_sp = sim.logs.set_index("timestamp")["swing_speed_setpoint_m_min"]
    clean_sp = clean.set_index("timestamp")["swing_speed_setpoint_m_min"]
    common = raw_sp.reindex(clean_sp.index)
    ok = common.notna()
    assert (np.abs(common[ok] - clean_sp[ok]) < 1e-9).mean() > 0.995
