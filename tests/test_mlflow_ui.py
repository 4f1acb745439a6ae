"""The MLflow UI as a newcomer meets it: a real ``mlflow server`` on loopback, seen in headless Chromium.

MLflow 3 opens an experiment on its GenAI page ("Send your first trace")
unless it knows the experiment holds training runs: the tracking code tags
every experiment ``mlflow.experimentKind = custom_model_development``, and the
The README's and docs/report.md's link adds ``workflowType=machine_learning`` for the UI's own switch.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from conftest import mlflow_server
from mlflow.tracking import MlflowClient
from test_report import browse

from pplc import tracking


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


@pytest.fixture
def server(tmp_path):
    """``mlflow server`` on 127.0.0.1 over a store the tracking code made; (port, experiment id)."""
    root = tmp_path / "results"
    exp_id = _log_tiny_run(root)
    with mlflow_server(tracking.tracking_uri(root), ready=f"experiments/get?experiment_id={exp_id}") as port:
        yield port, exp_id


#: The links of the README and docs/report.md: the runs table sorted by name (MLflow nests child
#: runs only when the table is sorted by date, so every stage run is on the first page), and the
#: same as charts.
RUNS_QUERY = "workflowType=machine_learning&orderByKey=attributes.run_name&orderByAsc=true"
CHARTS_QUERY = RUNS_QUERY + "&compareRunsMode=CHART"


def _screenshot(url, tmp_path, name):
    from PIL import Image

    shot = Path(os.environ.get("PPLC_SCREENSHOTS", tmp_path)) / name
    shot.parent.mkdir(parents=True, exist_ok=True)
    browse(url, tmp_path, screenshot=shot, budget_ms=30000, size="1400,900")
    with Image.open(shot) as im:
        assert im.size == (1400, 900) and np.asarray(im.convert("L")).std() > 10


def test_readme_link_opens_on_the_stage_runs(server, tmp_path):
    port, exp_id = server
    url = f"http://127.0.0.1:{port}/#/experiments/{exp_id}/runs?{RUNS_QUERY}"
    dom = browse(url, tmp_path, budget_ms=30000)
    assert "Send your first trace" not in dom  # not the GenAI landing page ...
    assert "matching runs" in dom  # ... but the runs table, every stage run on the first page, unfolded
    for run in (
        ">workflow<",
        ">ingest<",
        ">agent[algo=td3]<",
        ">agent[algo=ddpg]<",
        "dynamics[arch=improved]",
    ):
        assert run in dom, run
    _screenshot(url, tmp_path, "mlflow_runs.png")


def test_readme_link_draws_td3_and_ddpg_curves_side_by_side(server, tmp_path):
    port, exp_id = server
    url = f"http://127.0.0.1:{port}/#/experiments/{exp_id}/runs?{CHARTS_QUERY}"
    dom = browse(url, tmp_path, budget_ms=30000)
    assert "Model metrics" in dom  # the chart view: one chart per metric over the visible runs
    assert "agent[algo=td3]/seed0" in dom and "agent[algo=ddpg]/seed0" in dom
    _screenshot(url, tmp_path, "mlflow_charts.png")
