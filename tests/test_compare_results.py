"""scripts/compare_results.py, run as a user would: two tiny results trees, one change per kind of file."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import torch

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "compare_results.py"
PNG = b"\x89PNG\r\n\x1a\n" + bytes(range(64))


def run(*args: object) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True, timeout=60
    )


def write_json(path: Path, obj: object) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj, indent=2))


def build_tree(root: Path, timing: float) -> None:
    """A results root; ``timing`` changes only what the comparison must ignore."""
    (root / "clean").mkdir(parents=True)
    pd.DataFrame(
        {"cv_pct": [12.0, 12.5, float("nan")], "swing_m_min": [10, 11, 12], "label": ["a", "b", "c"]}
    ).to_parquet(root / "clean" / "logs.parquet", index=False)
    (root / "screen").mkdir()
    pd.DataFrame(
        {"channel": ["cutter_a", "pump_a"], "mic": [0.8, 0.4], "fit_seconds": [timing, 2 * timing]}
    ).to_csv(root / "screen" / "scores.csv", index=False)
    write_json(
        root / "sdae" / "metrics.json",
        {
            "r2": 0.91,
            "rmse": {"train": 0.12, "test": 0.15},
            "history": [{"epoch": 1, "loss": 0.5, "seconds": timing}],
            "fit_seconds": timing,
            "duration": timing,
        },
    )
    (root / "raw").mkdir()
    (root / "raw" / "fig9.png").write_bytes(PNG)
    (root / "notes.txt").write_text("first line\nsecond line\n")
    (root / "benchmarks").mkdir()
    (root / "benchmarks" / "x.tsv").write_text(f"s\th:m:s\n{timing}\t0:00:01\n")
    (root / "logs").mkdir()
    (root / "logs" / "x.log").write_text(f"took {timing} s\n")
    (root / "mlflow.db").write_bytes(bytes([int(timing)]) * 8)


def save_model(path: Path, weight: torch.Tensor | None = None) -> None:
    weight = torch.arange(6.0).reshape(2, 3) if weight is None else weight
    torch.save({"encoder.weight": weight, "encoder.bias": torch.zeros(3)}, path)


@pytest.fixture
def trees(tmp_path: Path) -> tuple[Path, Path]:
    a, b = tmp_path / "a", tmp_path / "b"
    build_tree(a, timing=1.0)
    build_tree(b, timing=2.0)
    save_model(a / "sdae" / "model.pt")
    shutil.copy(a / "sdae" / "model.pt", b / "sdae" / "model.pt")  # torch.save is not byte-stable
    return a, b


def test_identical_trees_are_equal(trees):
    a, b = trees
    proc = run(a, b)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Result: EQUAL" in proc.stdout
    assert "3 in A, 3 in B" in proc.stdout  # benchmarks/, logs/, mlflow.db
    assert "benchmarks" not in proc.stdout and "x.log" not in proc.stdout
    assert "(2 not byte-identical)" in proc.stdout  # timing keys and columns differ, ignored


def test_one_change_in_each_kind_is_reported(trees, tmp_path):
    a, b = trees
    logs = pd.read_parquet(b / "clean" / "logs.parquet")
    logs.loc[1, "swing_m_min"] = 99
    logs.to_parquet(b / "clean" / "logs.parquet", index=False)
    scores = pd.read_csv(b / "screen" / "scores.csv")
    scores.loc[0, "channel"] = "vacuum_kpa"
    scores.to_csv(b / "screen" / "scores.csv", index=False)
    metrics = json.loads((b / "sdae" / "metrics.json").read_text())
    metrics["rmse"]["test"] = 0.25
    write_json(b / "sdae" / "metrics.json", metrics)
    save_model(b / "sdae" / "model.pt", weight=torch.arange(6.0).reshape(2, 3) + 0.5)
    (b / "raw" / "fig9.png").write_bytes(PNG[:-1] + b"\x00")
    (b / "notes.txt").write_text("first line\nsecond line, changed\n")
    write_json(b / "extra" / "new.json", {})

    report = tmp_path / "diff.json"
    proc = run(a, b, "--json", report)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    out = proc.stdout
    assert "clean/logs.parquet: 1 of 3 common columns differ; max |Δ| 88 at swing_m_min" in out
    assert "screen/scores.csv: 1 of 2 common columns differ" in out and "channel: 1 of 2 cells differ" in out
    assert "sdae/metrics.json: 1 key differs; max |Δ| 0.1 at rmse.test" in out
    assert "rmse.test: 0.15 vs 0.25" in out
    assert "sdae/model.pt: 1 key differs; max |Δ| 0.5 at encoder.weight" in out
    assert "raw/fig9.png: bytes differ" in out and "compared by bytes only" in out
    assert "notes.txt: 1 of 2 lines differ" in out
    assert "Only in B (1):\n  extra/new.json" in out

    full = json.loads(report.read_text())
    differing = {f["path"] for f in full["files"] if not f["equal"]}
    assert differing == {
        "clean/logs.parquet",
        "screen/scores.csv",
        "sdae/metrics.json",
        "sdae/model.pt",
        "raw/fig9.png",
        "notes.txt",
    }
    assert full["counts"] == {"files compared": 6, "equal": 0, "differing": 6, "only in A": 0, "only in B": 1}


def test_column_only_in_b_is_reported(trees):
    a, b = trees
    logs = pd.read_parquet(b / "clean" / "logs.parquet").assign(split="train")
    logs.to_parquet(b / "clean" / "logs.parquet", index=False)
    proc = run(a, b)
    assert proc.returncode == 1
    assert "clean/logs.parquet: columns only in B: split; values equal on the 3 common columns" in proc.stdout


def test_tolerance_lets_a_tiny_difference_pass(trees):
    a, b = trees
    metrics = json.loads((b / "sdae" / "metrics.json").read_text())
    metrics["r2"] += 1e-9
    write_json(b / "sdae" / "metrics.json", metrics)
    logs = pd.read_parquet(b / "clean" / "logs.parquet")
    logs.loc[0, "cv_pct"] += 1e-9
    logs.to_parquet(b / "clean" / "logs.parquet", index=False)

    exact = run(a, b)
    assert exact.returncode == 1
    assert "at r2" in exact.stdout and "cv_pct: 1 of 3 cells differ" in exact.stdout
    assert run(a, b, "--atol", "1e-6").returncode == 0


def test_ignore_options(trees):
    a, b = trees
    (b / "notes.txt").write_text("something else\n")
    metrics = json.loads((b / "sdae" / "metrics.json").read_text())
    metrics["r2"] = 0.5
    write_json(b / "sdae" / "metrics.json", metrics)
    assert run(a, b, "--ignore", "*.txt", "--ignore-key", "r2").returncode == 0


def test_missing_folder_is_a_usage_error(tmp_path):
    (tmp_path / "a").mkdir()
    proc = run(tmp_path / "a", tmp_path / "nope")
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: ") and len(proc.stderr.strip().splitlines()) == 1
    assert "Traceback" not in proc.stderr and proc.stdout == ""


def test_a_fact_counted_in_seconds_is_compared_not_ignored_as_a_timing(trees):
    a, b = trees
    for root, blocked in ((a, 120), (b, 121)):
        write_json(
            root / "raw" / "summary.json",
            {
                "seconds_simulate": float(blocked),
                "ms_per_gradient_step": blocked / 10,
                "blocked_seconds": blocked,
            },
        )
    proc = run(a, b)
    assert proc.returncode == 1, proc.stdout
    assert "blocked_seconds" in proc.stdout and "seconds_simulate" not in proc.stdout
    assert "ms_per_gradient_step" not in proc.stdout
