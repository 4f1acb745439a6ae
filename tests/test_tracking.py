"""MLflow tracking against a real sqlite store: parent/child runs, parallel writers."""

import math
import re
import subprocess
import sys
import textwrap

import pytest
from mlflow.tracking import MlflowClient

from pplc import tracking


def test_tracking_uri_is_absolute_sqlite_unless_env(tmp_path, monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    monkeypatch.chdir(tmp_path)
    uri = tracking.tracking_uri("results")
    assert uri == f"sqlite:///{tmp_path / 'results' / 'mlflow.db'}"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", "http://127.0.0.1:5999")
    assert tracking.tracking_uri("results") == "http://127.0.0.1:5999"


def test_parent_and_child_runs_with_tags_metrics_curves_artifacts(tmp_path, monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    root = tmp_path / "results"
    parent = tracking.start_parent(root, "exp", "abc123")
    art = tmp_path / "table.csv"
    art.write_text("a,b\n1,2\n")
    child = tracking.log_job(
        root,
        "exp",
        "dynamics",
        wildcards={"arch": "improved"},
        config_hash="abc123",
        params={"lr": 0.001, "net": {"width": 64}},
        metrics={"mae": 0.5, "r2": 0.97, "bad": float("nan")},
        curves={"val_loss": [3.0, 2.0, 1.0]},
        artifacts=[art],
    )
    tracking.end_parent(root)
    c = MlflowClient(tracking.tracking_uri(root))
    run = c.get_run(child)
    assert run.data.tags["mlflow.parentRunId"] == parent
    assert run.data.tags["rule"] == "dynamics"
    assert run.data.tags["wildcards"] == "arch=improved"
    assert run.data.tags["config_hash"] == "abc123"
    assert re.fullmatch("[0-9a-f]{40}", run.data.tags["git_commit"])  # the tests run inside the repository
    assert math.isnan(run.data.metrics.pop("bad"))  # a NaN reaches MLflow as NaN ...
    assert run.data.tags["diverged"] == "true"  # ... and says the run diverged
    assert run.data.metrics == {"mae": 0.5, "r2": 0.97, "val_loss": 1.0}
    assert run.data.params == {"lr": "0.001", "net.width": "64"}
    history = c.get_metric_history(child, "val_loss")
    assert [(m.step, m.value) for m in history] == [(0, 3.0), (1, 2.0), (2, 1.0)]
    assert [a.path for a in c.list_artifacts(child)] == ["table.csv"]
    assert c.get_run(parent).info.status == "FINISHED"
    assert (root / "mlflow.db").exists()


def test_two_processes_logging_at_once_both_land(tmp_path, monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    root = tmp_path / "results"
    parent = tracking.start_parent(root, "exp", "h")  # store created once before fan-out
    code = textwrap.dedent(
        f"""
        import sys
        from pplc import tracking
        name = sys.argv[1]
        for i in range(5):
            tracking.log_job({str(root)!r}, "exp", name, wildcards={{"i": i}},
                             metrics={{"m": i}}, curves={{"loss": list(range(50))}})
        """
    )
    procs = [subprocess.Popen([sys.executable, "-c", code, n]) for n in ("a", "b")]
    assert [p.wait(timeout=240) for p in procs] == [0, 0]
    c = MlflowClient(tracking.tracking_uri(root))
    exp = c.get_experiment_by_name("exp")
    runs = c.search_runs([exp.experiment_id], filter_string=f"tags.mlflow.parentRunId = '{parent}'")
    assert sorted(r.data.tags["rule"] for r in runs) == ["a"] * 5 + ["b"] * 5
    assert all(len(c.get_metric_history(r.info.run_id, "loss")) == 50 for r in runs)


def test_jobs_take_the_invocations_config_hash(tmp_path, monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    root = tmp_path / "results"
    tracking.start_parent(root, "exp", "cafe01")
    child = tracking.log_job(root, "exp", "screen", metrics={"n_kept": 3})
    run = MlflowClient(tracking.tracking_uri(root)).get_run(child)
    assert run.data.tags["config_hash"] == "cafe01"


def test_finite_runs_are_not_tagged_diverged_and_a_non_number_is_a_bug(tmp_path, monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    root = tmp_path / "results"
    child = tracking.log_job(root, "exp", "som", metrics={"qe": 0.2}, curves={"loss": [1.0, float("inf")]})
    run = MlflowClient(tracking.tracking_uri(root)).get_run(child)
    assert run.data.tags["diverged"] == "true"  # an infinite loss is divergence too
    child = tracking.log_job(root, "exp", "som", metrics={"qe": 0.2})
    assert "diverged" not in MlflowClient(tracking.tracking_uri(root)).get_run(child).data.tags
    with pytest.raises(TypeError, match="'qe'"):
        tracking.log_job(root, "exp", "som", metrics={"qe": None})
