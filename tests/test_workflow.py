"""The Snakemake DAG, run for real as a subprocess, and its MLflow runs seen through a real server."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pandas as pd
import pytest
import yaml
from conftest import ROOT, synthetic_logs

SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")


def snakemake(*args, timeout=600) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("MLFLOW_TRACKING_URI", "MLFLOW_RUN_ID")}
    return subprocess.run(
        [SNAKEMAKE, "--cores", "2", *map(str, args)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_dry_run_of_the_default_config():
    res = snakemake("-n")
    assert res.returncode == 0, res.stderr
    assert "ingest" in res.stdout


def test_bad_config_stops_before_any_job(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(yaml.safe_dump({"results": str(tmp_path / "r"), "ingest": {"max_interp_s": -5}}))
    res = snakemake("--configfile", cfg)
    assert res.returncode != 0
    assert "invalid config key 'ingest.max_interp_s'" in res.stderr
    assert not (tmp_path / "r").exists()


@pytest.fixture(scope="module")
def user_data_run(tmp_path_factory):
    """The workflow on a user's own CSV (not the plant): ingest and its MLflow run."""
    tmp = tmp_path_factory.mktemp("userdata")
    df = synthetic_logs(n=900)
    df.to_csv(tmp / "vessel.csv", index=False)
    config = {
        "results": str(tmp / "results"),
        "experiment": "pplc-test",
        "data": {
            "path": str(tmp / "vessel.csv"),
            "timestamp": "time",
            "target": "cv_pct",
            "action": "swing_m_min",
            "safety": {
                "density": "density_t_m3",
                "cutter_current": "cutter_a",
                "pump_current": "pump_a",
                "vacuum": "vacuum_kpa",
                "velocity": "velocity_m_s",
            },
        },
        "ingest": {"min_segment_s": 60},
    }
    (tmp / "user.yaml").write_text(yaml.safe_dump(config))
    res = snakemake("ingest", "--configfile", tmp / "user.yaml")
    assert res.returncode == 0, res.stderr[-3000:]
    return tmp / "results"


def test_user_data_goes_through_the_workflow(user_data_run):
    clean = pd.read_parquet(user_data_run / "clean" / "logs.parquet")
    assert len(clean) == 900
    report = json.loads((user_data_run / "clean" / "report.json").read_text())
    assert report["roles"]["target"] == "cv_pct"
    assert (user_data_run / "logs" / "ingest.log").exists()
    assert (user_data_run / "benchmarks" / "ingest.tsv").exists()
    assert not (user_data_run / "raw").exists()  # the plant is never needed for user data


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _api(port, path, body=None):
    url = f"http://127.0.0.1:{port}/api/2.0/mlflow/{path}"
    data = json.dumps(body).encode() if body is not None else None
    req = urllib.request.Request(url, data=data, headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


def test_mlflow_server_shows_the_workflow_runs(user_data_run):
    port = _free_port()
    mlflow = str(Path(sys.executable).parent / "mlflow")
    uri = f"sqlite:///{user_data_run / 'mlflow.db'}"
    proc = subprocess.Popen(
        [
            mlflow,
            "server",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--workers",
            "1",
            "--backend-store-uri",
            uri,
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # the server's job consumers outlive its own PID: end the group
    )
    try:
        deadline = time.time() + 90
        while True:
            try:
                exp = _api(port, "experiments/get-by-name?experiment_name=pplc-test")["experiment"]
                break
            except OSError:
                if time.time() > deadline or proc.poll() is not None:
                    raise
                time.sleep(1)
        runs = _api(port, "runs/search", {"experiment_ids": [exp["experiment_id"]]})["runs"]
        by_rule = {}
        for run in runs:
            tags = {t["key"]: t["value"] for t in run["data"].get("tags", [])}
            by_rule[tags.get("rule", tags.get("kind"))] = (run, tags)
        assert "workflow" in by_rule and "ingest" in by_rule
        parent_id = by_rule["workflow"][0]["info"]["run_id"]
        ingest_run, tags = by_rule["ingest"]
        assert tags["mlflow.parentRunId"] == parent_id
        metrics = {m["key"]: m["value"] for m in ingest_run["data"]["metrics"]}
        assert metrics["rows_out"] == 900
        assert by_rule["workflow"][0]["info"]["status"] == "FINISHED"
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
