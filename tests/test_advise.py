"""``python -m pplc advise``, driven as a real subprocess: files, stdin streaming, the user's mistakes."""

from __future__ import annotations

import csv
import io
import queue
import subprocess
import sys
import threading

import pandas as pd
import pytest
from conftest import ROOT, run_pplc
from test_controller import WINDOW, build_results


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    return build_results(tmp_path_factory.mktemp("results"))


@pytest.fixture(scope="module")
def raw_csv(results, tmp_path_factory):
    """Raw rows as a user would have them: the timestamp, every channel, text where a sensor failed."""
    frame = pd.read_parquet(results / "clean/logs.parquet").drop(columns=["segment", "split", "run"])
    frame = frame.iloc[:40].astype({"vacuum_kpa": object})
    frame.loc[20, "vacuum_kpa"] = "ERR"
    path = tmp_path_factory.mktemp("logs") / "logs.csv"
    frame.to_csv(path, index=False)
    return path


def parse(text: str) -> list[dict]:
    return list(csv.DictReader(io.StringIO(text)))


def test_a_file_gets_one_recommendation_per_row(results, raw_csv, tmp_path):
    out = run_pplc("advise", raw_csv, "--results", results)
    assert out.returncode == 0, out.stderr
    rows = parse(out.stdout)
    assert list(rows[0]) == ["timestamp", "swing_speed_m_min", "reason"] and len(rows) == 40
    assert rows[0]["reason"] == f"warm-up 1/{WINDOW}" and rows[WINDOW]["reason"] == "ok"
    assert rows[20]["reason"] == "hold: invalid vacuum_kpa"
    assert rows[0]["timestamp"] == "2024-05-01 06:00:00"
    assert all(0 <= float(r["swing_speed_m_min"]) <= 20 for r in rows)
    parquet = tmp_path / "logs.parquet"
    pd.read_csv(raw_csv).to_parquet(parquet)
    again = run_pplc("advise", parquet, "--results", results, "--out", tmp_path / "advice.csv")
    assert again.returncode == 0 and again.stdout == "", again.stderr
    assert (tmp_path / "advice.csv").read_text() == out.stdout


def test_the_pi_baseline_fitted_on_the_spot(results, raw_csv):
    out = run_pplc("advise", raw_csv, "--results", results, "--algo", "pi")
    assert out.returncode == 0, out.stderr
    assert "fitting the PI controller" in out.stderr
    rows = parse(out.stdout)
    assert len(rows) == 40 and all(0 <= float(r["swing_speed_m_min"]) <= 20 for r in rows)
    assert rows[20]["reason"] == "hold: invalid vacuum_kpa"
    assert {r["reason"].split(":")[0] for r in rows} <= {"ok", "override", "hold"}


@pytest.mark.parametrize(
    "case, expect",
    [
        ("missing_file", "nope.csv: file not found"),
        ("missing_column", "column 'pump_a': column not found"),
        ("missing_results", "policy.pt: not found; it is written by the 'agent td3' stage"),
    ],
)
def test_user_mistakes_are_one_line_and_exit_2(results, raw_csv, tmp_path, case, expect):
    logs, root = raw_csv, results
    if case == "missing_file":
        logs = tmp_path / "nope.csv"
    elif case == "missing_column":
        logs = tmp_path / "short.csv"
        pd.read_csv(raw_csv).drop(columns="pump_a").to_csv(logs, index=False)
    else:
        root = tmp_path / "empty"
        root.mkdir()
    out = run_pplc("advise", logs, "--results", root)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and expect in out.stderr and "Traceback" not in out.stderr


def _reader(stream) -> queue.Queue:
    lines: queue.Queue = queue.Queue()
    threading.Thread(
        target=lambda: [lines.put(line) for line in iter(stream.readline, "")], daemon=True
    ).start()
    return lines


def test_stdin_streams_one_answer_per_row(results, raw_csv):
    """Each row is answered before the next is sent: a live feed."""
    text = raw_csv.read_text().splitlines()
    proc = subprocess.Popen(
        [sys.executable, "-m", "pplc", "advise", "-", "--results", str(results)],
        cwd=ROOT,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        bufsize=1,
    )
    lines = _reader(proc.stdout)
    try:
        proc.stdin.write(text[0] + "\n")
        proc.stdin.flush()
        assert lines.get(timeout=60).strip() == "timestamp,swing_speed_m_min,reason"
        answers = []
        for line in text[1:15]:
            proc.stdin.write(line + "\n")
            proc.stdin.flush()
            answers.append(lines.get(timeout=60).strip())  # the answer comes before the next row goes
        proc.stdin.close()
        assert proc.wait(timeout=60) == 0
    finally:
        proc.kill()
    assert answers[0].startswith("2024-05-01 06:00:00,") and answers[0].endswith(f"warm-up 1/{WINDOW}")
    assert all(a.endswith(",ok") for a in answers[WINDOW:])
    file_out = parse(run_pplc("advise", raw_csv, "--results", results).stdout)[:14]
    assert [a.split(",")[1] for a in answers] == [r["swing_speed_m_min"] for r in file_out]


def test_stdin_an_unreadable_row_names_it(results, raw_csv):
    header, first, second = raw_csv.read_text().splitlines()[:3]
    feed = "\n".join([header, first, second + ",extra", first]) + "\n"
    out = subprocess.run(
        [sys.executable, "-m", "pplc", "advise", "-", "--results", str(results)],
        cwd=ROOT,
        input=feed,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2 and "Traceback" not in out.stderr
    n = len(header.split(","))
    assert f"stdin, row 2: {n + 1} fields, the header has {n}" in out.stderr
    assert len(parse(out.stdout)) == 1  # the first row was answered before


@pytest.fixture(scope="module")
def guarded_results(tmp_path_factory):
    """A results root long enough to fit the predictive guard's line model (``forecast/model.json``)."""
    root = build_results(tmp_path_factory.mktemp("guarded"), n=3000)
    fit = run_pplc(
        "forecast", root / "clean/logs.parquet", root / "clean/channels.csv", root / "reward/spec.json",
        root / "forecast", "--memory-candidates-s", "[60, 120]", "--leads-s", "[30, 60]", "--min-r2", "0",
    )  # fmt: skip
    assert fit.returncode == 0, fit.stderr
    return root


def test_the_guard_caps_and_says_so_and_needs_its_model(guarded_results, tmp_path):
    frame = pd.read_parquet(guarded_results / "clean/logs.parquet").drop(columns=["segment", "split", "run"])
    logs = tmp_path / "logs.csv"
    frame.iloc[2000:2400].to_csv(logs, index=False)
    bare = parse(run_pplc("advise", logs, "--results", guarded_results).stdout)
    out = run_pplc("advise", logs, "--results", guarded_results, "--guard")
    assert out.returncode == 0, out.stderr
    rows = parse(out.stdout)
    assert len(rows) == len(bare) == 400
    # before the guard has a minute of history it lets the controller's setpoint through
    assert [r["swing_speed_m_min"] for r in rows[:59]] == [r["swing_speed_m_min"] for r in bare[:59]]
    acted = [r for r in rows if r["reason"].startswith("guard: ")]
    assert acted, "the toy thresholds (mean ± 2 std) should make the guard act on a random policy"
    assert all(0 <= float(r["swing_speed_m_min"]) <= 20 for r in rows)
    (guarded_results / "forecast/model.json").rename(tmp_path / "model.json")
    try:
        missing = run_pplc("advise", logs, "--results", guarded_results, "--guard")
    finally:
        (tmp_path / "model.json").rename(guarded_results / "forecast/model.json")
    assert missing.returncode == 2 and missing.stderr.count("\n") == 1
    assert "forecast/model.json: not found; it is written by the 'forecast' stage" in missing.stderr
