"""The MLflow UI as a newcomer meets it: a real ``mlflow server`` on loopback, seen in headless Chromium.

MLflow 3 opens an experiment on its GenAI page ("Send your first trace")
unless it knows the experiment holds training runs: the tracking code tags
every experiment ``mlflow.experimentKind = custom_model_development``, and the
README's link adds ``workflowType=machine_learning`` for the UI's own switch.
"""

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

import numpy as np
import pytest
from mlflow.tracking import MlflowClient
from test_report import browse

from pplc import tracking

MLFLOW = str(Path(sys.executable).parent / "mlflow")


@pytest.fixture(autouse=True)
def _local_store(monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)


def test_experiment_is_tagged_for_training_runs(tmp_path):
    root = tmp_path / "results"
    exp_id = tracking.ensure_experiment(root, "pplc")
    c = MlflowClient(tracking.tracking_uri(root))
    assert c.get_experiment(exp_id).tags["mlflow.experimentKind"] == "custom_model_development"
    old = c.create_experiment("made-before-the-tag")  # an existing store: the tag is added
    assert tracking.ensure_experiment(root, "made-before-the-tag") == old
    assert c.get_experiment(old).tags["mlflow.experimentKind"] == "custom_model_development"
    own = c.create_experiment("genai", tags={"mlflow.experimentKind": "genai_development"})
    tracking.ensure_experiment(root, "genai")  # a kind someone chose is left alone
    assert c.get_experiment(own).tags["mlflow.experimentKind"] == "genai_development"


def _log_tiny_run(root) -> str:
    """A workflow run as the real jobs log it: stage runs, two dynamics archs, TD3 and DDPG with seeds."""
    tracking.start_parent(root, "pplc", "abc123")
    tracking.log_job(root, "pplc", "ingest", metrics={"rows_out": 3600})
    for arch, scale in (("improved", 1.0), ("conventional", 1.3)):
        curve = [scale / (k + 1) for k in range(10)]
        tracking.log_job(root, "pplc", "dynamics", wildcards={"arch": arch}, metrics={"r2": 0.98},
                         curves={"val_loss": curve})  # fmt: skip
    for algo, shift in (("td3", 0.0), ("ddpg", -1.0)):
        job = tracking.log_job(
            root, "pplc", "agent", wildcards={"algo": algo}, metrics={"return_last50": -8 + shift}
        )
        for seed in (0, 1):
            ret = [-20 + k + shift + seed for k in range(10)]
            tracking.log_job(root, "pplc", "agent", wildcards={"algo": algo}, parent=job,
                             extra_tags={"child": f"seed{seed}"}, metrics={"return_last50": ret[-1]},
                             curves={"return": ret})  # fmt: skip
    tracking.end_parent(root)
    return tracking.ensure_experiment(root, "pplc")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def server(tmp_path):
    """``mlflow server`` on 127.0.0.1 over a store the tracking code made; (port, experiment id)."""
    root = tmp_path / "results"
    exp_id = _log_tiny_run(root)
    port = _free_port()
    proc = subprocess.Popen(
        [MLFLOW, "server", "--host", "127.0.0.1", "--port", str(port), "--workers", "1",
         "--backend-store-uri", tracking.tracking_uri(root)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True,  # the server's job consumers outlive its own PID: end the group
    )  # fmt: skip
    try:
        deadline = time.time() + 120
        url = f"http://127.0.0.1:{port}/api/2.0/mlflow/experiments/get?experiment_id={exp_id}"
        while True:
            try:
                with urllib.request.urlopen(url, timeout=5) as r:
                    json.loads(r.read())
                break
            except OSError:
                if time.time() > deadline or proc.poll() is not None:
                    raise
                time.sleep(1)
        yield port, exp_id
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)


def test_readme_link_opens_on_the_training_runs(server, tmp_path):
    port, exp_id = server
    url = f"http://127.0.0.1:{port}/#/experiments/{exp_id}/runs?workflowType=machine_learning"
    dom = browse(url, tmp_path, budget_ms=30000)
    assert "Send your first trace" not in dom  # not the GenAI landing page ...
    assert ">workflow<" in dom and "matching runs" in dom  # ... but the runs table with the workflow run
    shot = Path(os.environ.get("PPLC_SCREENSHOTS", tmp_path)) / "mlflow_runs.png"
    shot.parent.mkdir(parents=True, exist_ok=True)
    browse(url, tmp_path, screenshot=shot, budget_ms=30000, size="1400,900")
    from PIL import Image

    with Image.open(shot) as im:
        assert im.size == (1400, 900) and np.asarray(im.convert("L")).std() > 10
