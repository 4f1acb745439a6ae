"""The Snakemake DAG, run for real as a subprocess, and its MLflow runs seen through a real server."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml
from conftest import ROOT, mlflow_api, mlflow_server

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


def test_dry_run_of_the_default_config(tmp_path):
    res = snakemake("-n", "--config", f"results={tmp_path / 'results'}")  # as on a fresh clone
    assert res.returncode == 0, res.stderr
    for rule in ("simulate", "ingest", "screen", "sdae", "som", "reward", "dynamics", "dynamics_compare"):
        assert f"rule {rule}:" in res.stdout
    assert not (tmp_path / "results").exists()  # a dry run writes nothing


def test_bad_config_stops_before_any_job(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(yaml.safe_dump({"results": str(tmp_path / "r"), "ingest": {"max_interp_s": -5}}))
    res = snakemake("--configfile", cfg)
    assert res.returncode != 0
    assert "invalid config key 'ingest.max_interp_s'" in res.stdout + res.stderr
    assert not (tmp_path / "r").exists()


USER_COLUMNS = {
    "timestamp": "Time",
    "slurry_cv_pct": "Cv",
    "swing_speed_setpoint_m_min": "SwingSP",
    "mixture_density_t_m3": "Rho",
    "cutter_motor_current_a": "I_cutter",
    "ladder_pump_motor_current_a": "I_pump",
    "suction_vacuum_kpa": "Vac",
    "flow_velocity_m_s": "Vel",
}


@pytest.fixture(scope="module")
def user_data_run(tmp_path_factory):
    """The whole DAG on a user's own CSV (other column names, text timestamps, no channel table)."""
    from pplc.plant import simulate_logs

    tmp = tmp_path_factory.mktemp("userdata")
    logs, _ = simulate_logs(1.0, seed=3)
    logs = logs.rename(columns=USER_COLUMNS)
    logs["Time"] = logs["Time"].dt.strftime("%Y-%m-%dT%H:%M:%S")
    logs.to_csv(tmp / "vessel.csv", index=False)
    smoke = yaml.safe_load((ROOT / "tests" / "smoke.yaml").read_text())
    config = {
        **smoke,
        "results": str(tmp / "results"),
        "experiment": "pplc-test",
        "data": {
            "path": str(tmp / "vessel.csv"),
            "timestamp": "Time",
            "target": "Cv",
            "action": "SwingSP",
            "safety": {
                "density": "Rho",
                "cutter_current": "I_cutter",
                "pump_current": "I_pump",
                "vacuum": "Vac",
                "velocity": "Vel",
            },
        },
    }
    (tmp / "user.yaml").write_text(yaml.safe_dump(config))
    res = snakemake("--configfile", tmp / "user.yaml")
    assert res.returncode == 0, res.stderr[-3000:]
    return tmp / "results"


def test_user_data_goes_through_the_workflow(user_data_run):
    report = json.loads((user_data_run / "clean" / "report.json").read_text())
    assert report["roles"]["target"] == "Cv" and report["roles"]["safety"]["vacuum"] == "Vac"
    clean = pd.read_parquet(user_data_run / "clean" / "logs.parquet")
    assert len(clean) == report["rows_out"] > 3000
    selected = json.loads((user_data_run / "screen" / "selected.json").read_text())
    assert selected["target"] == "Cv" and "SwingSP" not in selected["channels"]
    spec = json.loads((user_data_run / "reward" / "spec.json").read_text())
    assert spec["channels"] == ["Rho", "I_cutter", "I_pump", "Vac", "Vel"]
    for arch in ("improved", "conventional"):
        assert {"mae", "rmse", "r2", "evs"} <= set(
            json.loads((user_data_run / "dynamics" / arch / "metrics.json").read_text())
        )
    assert (user_data_run / "logs" / "ingest.log").exists()
    assert (user_data_run / "benchmarks" / "ingest.tsv").exists()
    assert not (user_data_run / "raw").exists()  # the plant is never needed for user data


def test_mlflow_server_shows_the_workflow_runs(user_data_run):
    uri = f"sqlite:///{user_data_run / 'mlflow.db'}"
    by_name = "experiments/get-by-name?experiment_name=pplc-test"
    with mlflow_server(uri, ready=by_name) as port:
        exp = mlflow_api(port, by_name)["experiment"]
        runs = mlflow_api(port, "runs/search", {"experiment_ids": [exp["experiment_id"]]})["runs"]
        by_rule = {}
        for run in runs:
            tags = {t["key"]: t["value"] for t in run["data"].get("tags", [])}
            by_rule[tags.get("rule", tags.get("kind"))] = (run, tags)
        assert "workflow" in by_rule and "ingest" in by_rule
        parent_id = by_rule["workflow"][0]["info"]["run_id"]
        ingest_run, tags = by_rule["ingest"]
        assert tags["mlflow.parentRunId"] == parent_id
        metrics = {m["key"]: m["value"] for m in ingest_run["data"]["metrics"]}
        report = json.loads((user_data_run / "clean" / "report.json").read_text())
        assert metrics["rows_out"] == report["rows_out"]
        assert by_rule["workflow"][0]["info"]["status"] == "FINISHED"


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    """The whole DAG on tests/smoke.yaml (1 h of plant logs), results in a temporary root."""
    root = tmp_path_factory.mktemp("smoke") / "results"
    start = time.time()
    res = snakemake("--configfile", "tests/smoke.yaml", "--config", f"results={root}", timeout=900)
    assert res.returncode == 0, res.stderr[-4000:]
    return root, time.time() - start


def _declared_outputs(root) -> set[str]:
    """Every output the rules declare for the smoke config (``snakemake --list-... `` via a dry run)."""
    res = snakemake("-n", "-F", "--configfile", "tests/smoke.yaml", "--config", f"results={root}", "-p")
    assert res.returncode == 0, res.stderr[-2000:]
    outs = set()
    for line in res.stdout.splitlines():
        line = line.strip()
        if line.startswith("output:"):
            outs |= {p.strip() for p in line[len("output:") :].split(",")}
    return outs


def test_smoke_dag_end_to_end(smoke_run):
    """Every rule's files hold what their contract says, and nothing undeclared is written."""
    root, seconds = smoke_run
    print(f"smoke DAG: {seconds:.0f} s")
    # every file written is a declared output, or a log, benchmark, resume cache or the MLflow store
    declared = _declared_outputs(root)
    bookkeeping = ("logs/", "benchmarks/", "cache/", "mlartifacts/", ".mlflow/", "mlflow.db")
    for path in root.rglob("*"):
        rel = path.relative_to(root).as_posix()
        if path.is_dir() or rel.startswith(bookkeeping):
            continue
        assert str(path) in declared or any(str(path).startswith(d + "/") for d in declared), rel

    clean = pd.read_parquet(root / "clean" / "logs.parquet")
    assert list(clean.columns[:4]) == ["timestamp", "segment", "split", "run"]
    assert (clean["split"] == "train").sum() == int(0.8 * len(clean))
    assert (clean["split"].iloc[: int(0.8 * len(clean))] == "train").all()  # chronological
    for _, run in clean.groupby("run"):
        assert run["segment"].nunique() == 1 and run["split"].nunique() == 1
        assert (run["timestamp"].diff().dropna().dt.total_seconds() == 1).all()
    codes = pd.read_parquet(root / "sdae" / "codes.parquet")
    pd.testing.assert_frame_equal(codes[["timestamp", "segment", "split", "run"]], clean.iloc[:, :4])

    table = pd.read_csv(root / "clean" / "channels.csv", keep_default_na=False)
    role = dict(zip(table["name"], table["role"]))
    selected = json.loads((root / "screen" / "selected.json").read_text())
    assert role[selected["channels"][0]] == "target" and role[selected["action"]] == "action"
    assert set(selected["channels"]) <= set(clean.columns) and selected["action"] not in selected["channels"]
    spec = json.loads((root / "reward" / "spec.json").read_text())
    concern = dict(zip(table["name"], table["concern"]))
    assert [concern[c] for c in spec["channels"]] == spec["concerns"]

    summary = json.loads((root / "raw" / "summary.json").read_text())
    assert summary["rows"] == 3600 and summary["n_channels"] > 100
    metrics = json.loads((root / "sdae" / "metrics.json").read_text())
    assert {"mae", "rmse", "r2", "evs"} <= set(metrics)
    assert metrics["n_train"] == (codes["split"] == "train").sum()
    for arch in ("improved", "conventional"):
        m = json.loads((root / "dynamics" / arch / "metrics.json").read_text())
        assert m["arch"] == arch and m["n_train_windows"] > 0 and m["n_test_windows"] > 0
        assert m["ensemble"] == (2 if arch == "improved" else 1)  # smoke.yaml: ensemble 2
    for rule in ("simulate", "ingest", "screen", "sdae", "som", "reward", "dynamics_improved", "agent_td3"):
        assert (root / "logs" / f"{rule}.log").exists()


def test_smoke_agents_write_policies_a_controller_can_run(smoke_run):
    """TD3 and DDPG for both smoke seeds: curves, metrics, the operator in the same world, Fig. 12."""
    import torch

    from pplc.agents.networks import policy_forward

    root, _ = smoke_run
    summary = pd.read_csv(root / "agents" / "summary.csv")
    assert sorted(zip(summary["algo"], summary["seed"])) == [("ddpg", 0), ("ddpg", 1), ("td3", 0), ("td3", 1)]
    operator = json.loads((root / "agents" / "operator.json").read_text())
    assert len(operator["reward"]["per_start"]) == len(operator["starts"]) == 3  # smoke.yaml: eval_starts 3
    assert (summary["operator_fixed_starts_return"] == operator["reward"]["mean"]).all()
    tendency = json.loads((root / "reward" / "spec.json").read_text())["tendency"]
    for algo in ("td3", "ddpg"):
        for seed in (0, 1):
            folder = root / "agents" / algo / f"seed{seed}"
            curve = pd.read_csv(folder / "curve.csv")
            assert curve["episode"].tolist() == [1, 2, 3] and curve["env_steps"].tolist() == [60, 120, 180]
            assert {"return", "tendency", "safety", "violations_density", "concentration"} <= set(curve)
            m = json.loads((folder / "metrics.json").read_text())
            assert (
                m["algo"] == algo and m["env_steps"] == 180 and m["return_last50"] == curve["return"].mean()
            )
            assert m["reward_tendency"] == tendency  # the form the returns were summed with
            policy = torch.load(folder / "policy.pt", weights_only=True)
            obs = torch.zeros(1, policy["window"] * policy["code_dim"])
            action = policy_forward(policy["actor"], obs)
            assert action.shape == (1, 1) and -1 <= float(action) <= 1
            assert policy["action"]["rate_limit_m_min_per_s"] > 0
    assert m["params"]["twin"] is False and m["params"]["per"] is False  # ddpg: no twin, uniform replay


def test_smoke_evaluation_compares_every_controller_on_the_learned_env_and_the_plant(smoke_run):
    """Operator, PI, DDPG, TD3 and the offline baselines from the same starts: learned 100 s, plant 100 s
    and 200 s (smoke.yaml: two agent seeds, one offline seed)."""
    root, _ = smoke_run
    s = pd.read_csv(root / "eval" / "summary.csv")
    cells = set(zip(s["controller"], s["env"], s["horizon_s"]))
    for ctrl in ("operator", "pi", "ddpg", "td3", "td3bc", "iql"):
        assert {(ctrl, "learned", 100), (ctrl, "plant", 100), (ctrl, "plant", 200)} <= cells
    # the guarded rows (evaluate.guarded: pi, td3) are judged on the plant only
    for ctrl in ("pi+guard", "td3+guard"):
        assert {(ctrl, "plant", 100), (ctrl, "plant", 200)} <= cells and (ctrl, "learned", 100) not in cells
    pooled = s[(s["seed"] == -1) & (s["metric"] == "production_m3_h")]
    n_starts = {
        "operator": 3,
        "pi": 3,
        "ddpg": 6,
        "td3": 6,
        "td3bc": 3,
        "iql": 3,
        "pi+guard": 3,
        "td3+guard": 6,
    }
    assert (pooled["n"] == pooled["controller"].map(n_starts)).all()
    assert {"production_per_swing_h_m3_h", "violation_s_any", "alarm_s_vacuum", "share_at_goal"} <= set(
        s["metric"]
    )
    assert ((s["lo"] <= s["mean"] + 1e-9) & (s["mean"] <= s["hi"] + 1e-9) | s["mean"].isna()).all()
    rollouts = pd.read_parquet(root / "eval" / "rollouts.parquet")
    plant = rollouts[rollouts["env"] == "plant"]
    assert len(plant) == 11 * 3 * 200 and plant["setpoint_m_min"].between(0, 25).all()
    # the guard's line model was fitted on the smoke logs and measured on their test split
    forecast = json.loads((root / "forecast" / "metrics.json").read_text())
    assert forecast["memory_s"] in (60, 120, 240) and "test" in forecast
    # the same three starts for everyone, on both environments
    assert rollouts.groupby(["controller", "env"], observed=True)["start"].nunique().eq(3).all()
    validity = pd.read_csv(root / "eval" / "validity.csv")
    assert set(validity["hold_s"]) == {20, 60} and set(validity["factor"]) == {0.7, 1.3}
    assert set(validity["channel"]) >= {"concentration", "suction_vacuum_kpa"}
    pi = json.loads((root / "pi" / "controller.json").read_text())
    assert pi["format"] == "pplc.pi_controller" and pi["tuning"]["Kc"] != 0
    assert (root / "report" / "report.md").read_text().count("![") >= 5


def test_smoke_runs_are_child_runs_with_metrics(smoke_run):
    from mlflow.tracking import MlflowClient

    root, _ = smoke_run
    c = MlflowClient(f"sqlite:///{root / 'mlflow.db'}")
    exp = c.get_experiment_by_name("pplc-smoke")
    runs = c.search_runs([exp.experiment_id])
    parents = [r for r in runs if r.data.tags.get("kind") == "workflow"]
    assert len(parents) == 1
    children = {
        r.data.tags["rule"]: r
        for r in runs
        if r.data.tags.get("mlflow.parentRunId") and "child" not in r.data.tags
    }
    assert set(children) == {
        "simulate",
        "ingest",
        "screen_mic",
        "screen",
        "sdae",
        "som",
        "reward",
        "dynamics",
        "dynamics_compare",
        "agent",
        "agents_compare",
        "offline_dataset",
        "offline_agent",
        "pi",
        "forecast",
        "evaluate_rollouts",
        "evaluate_validity",
        "evaluate",
        "report",
    }
    mic_runs = [r for r in runs if r.data.tags.get("rule") == "screen_mic"]  # one job per group of channels
    assert sorted(r.data.tags["wildcard.group"] for r in mic_runs) == ["0", "1", "2", "3"]
    agent_runs = [r for r in runs if r.data.tags.get("rule") == "agent" and "child" not in r.data.tags]
    assert sorted(r.data.tags["wildcard.algo"] for r in agent_runs) == ["ddpg", "td3"]
    for r in agent_runs:  # per-episode returns of every seed as stepped metrics
        assert len(c.get_metric_history(r.info.run_id, "seed0_return")) == 3
        seeds = [s for s in runs if s.data.tags.get("mlflow.parentRunId") == r.info.run_id]
        assert sorted(s.data.tags["child"] for s in seeds) == ["seed0", "seed1"]  # one nested run per seed
        for s in seeds:  # the same metric names per seed and algorithm: MLflow's compare view lines them up
            assert (
                len(c.get_metric_history(s.info.run_id, "return")) == 3 and "return_last50" in s.data.metrics
            )
    eval_runs = [r for r in runs if r.data.tags.get("rule") == "evaluate_rollouts"]
    controllers = sorted(r.data.tags["wildcard.controller"] for r in eval_runs)
    one_job_each = ["ddpg", "iql", "operator", "pi", "pi+guard", "td3", "td3+guard", "td3bc"]
    assert controllers == one_job_each
    arch_runs = [r for r in runs if r.data.tags.get("rule") == "dynamics"]
    assert sorted(r.data.tags["wildcard.arch"] for r in arch_runs) == ["conventional", "improved"]
    for r in arch_runs:  # the same metric names, so MLflow's compare view lines them up
        assert {"mae", "rmse", "r2", "evs", "rollout_r2_10"} <= set(r.data.metrics)
        assert len(c.get_metric_history(r.info.run_id, "val_loss")) >= 1
    assert all(r.data.tags["mlflow.parentRunId"] == parents[0].info.run_id for r in children.values())
    for key in ("mae", "rmse", "r2", "evs"):
        assert key in children["sdae"].data.metrics
    simulate = children["simulate"].data  # the plant's measured facts and its parameters
    assert simulate.metrics["rows"] == 3600 and "alarm_episodes_total" in simulate.metrics
    assert (
        simulate.params["hours"] == "1.0" and "plant.vessel.pipeline.discharge_diameter_m" in simulate.params
    )
    assert children["ingest"].data.params["window"] == "7" and children["sdae"].data.params["seed"] == "0"
    artifacts = {a.path for a in c.list_artifacts(children["screen"].info.run_id)}
    assert "fig10.png" in artifacts
    artifacts = {a.path for a in c.list_artifacts(children["som"].info.run_id)}
    assert "contributions.csv" in artifacts


def test_limits_vs_plant_script_judges_the_stage_views_against_the_plant_state(smoke_run, tmp_path):
    """scripts/limits_vs_plant.py re-runs the smoke run's plant: against the logs its views are the
    dynamics stage's own, and a config whose plant did not write these logs is refused in one line."""
    root, _ = smoke_run
    script = ROOT / "scripts" / "limits_vs_plant.py"
    cmd = [sys.executable, str(script), "--results", str(root), "--config", str(ROOT / "tests/smoke.yaml")]
    done = subprocess.run(
        [*cmd, "--json", str(tmp_path / "v.json")], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    result = json.loads((tmp_path / "v.json").read_text())
    stage = json.loads((root / "dynamics" / "improved" / "metrics.json").read_text())["limits"]
    for view in ("decoded", "one_step", "one_step_persistence"):
        for concern in [*result["concerns"], "any"]:
            mine, theirs = result["against_logs"][view][concern], stage[view][concern]
            assert [mine[k] for k in ("logged", "seen", "hits")] == [
                theirs[k] for k in ("logged", "seen", "hits")
            ]
    # the state of the next second, judged against itself, is the reference every view is scored on
    state = result["against_state"]
    assert state["logs"]["any"]["logged"] == state["one_step"]["any"]["logged"]
    assert result["against_logs"]["state"]["any"]["seen"] == state["logs"]["any"]["logged"]
    # another plant (twice the sensor noise) did not write these logs
    (tmp_path / "other.yaml").write_text(yaml.safe_dump({"plant": {"sensors": {"noise_scale": 2.0}}}))
    bad = subprocess.run(
        [*cmd, "--config", str(tmp_path / "other.yaml")], capture_output=True, text=True, timeout=300
    )
    assert bad.returncode == 2 and "raw/logs.parquet" in bad.stderr and "Traceback" not in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1


def test_validation_starts_script_runs_controllers_on_the_training_split(smoke_run, tmp_path):
    """scripts/validation_starts.py: plant starts on the training split, guarded and bare, one row each."""
    root, _ = smoke_run
    script = ROOT / "scripts" / "validation_starts.py"
    out = tmp_path / "val.csv"
    cmd = [sys.executable, str(script), "--results", str(root), "--starts", "2", "--horizon-s", "300"]
    done = subprocess.run(
        [*cmd, "--controllers", "operator,pi+guard,td3:0+guard", "--out", str(out)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    rows = pd.read_csv(out)
    assert len(rows) == 6 and set(rows["controller"]) == {"operator", "pi+guard", "td3:0+guard"}
    train_end = 0.8 * len(pd.read_parquet(root / "raw" / "logs.parquet", columns=["timestamp"]))
    assert (rows["start"] + 300 < train_end).all()  # never the held-out split
    bad = subprocess.run(
        [*cmd, "--controllers", "operator+guard"], capture_output=True, text=True, timeout=300
    )
    assert bad.returncode == 2 and "cannot be guarded" in bad.stderr and "Traceback" not in bad.stderr
