"""The generic CLI: every stage's arguments from its declaration, one-line user errors, real tracebacks."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import typing
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import yaml
from conftest import ROLE_ARGS, ROOT, run_pplc, synthetic_logs

from pplc import cli, stages
from pplc import params as P

STAGE_NAMES = list(stages.STAGE_MODULES)
SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")


def _first_leaf(stage):
    """A job field of the stage that a config section holds, and a value of the wrong type for it."""
    hints = P._hints(stage.params)
    for f in P.job_fields(stage.params):
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp) or P.config_path(f, stage.section) != f"{stage.section}.{f.name}":
            continue
        inner, _ = P._optional(tp)
        wrong = 3 if inner is str or typing.get_origin(inner) is typing.Literal else "not-a-value"
        return f.name, wrong
    return None, None


def test_help_lists_every_stage_and_each_stage_documents_its_parameters():
    res = run_pplc("--help")
    assert res.returncode == 0
    for name in STAGE_NAMES:
        assert name in res.stdout
    for name in ("ingest", "screen", "dynamics"):
        stage = stages.get(name)
        text = run_pplc(name, "--help").stdout
        for f in P.job_fields(stage.params):
            assert "--" + f.name.replace("_", "-") in text, (name, f.name)
        for key in stage.inputs:
            assert key in text
    text = run_pplc("screen", "--help").stdout
    assert "default 0.25" in text and "Grid bound" in text


@pytest.mark.parametrize("name", STAGE_NAMES)
def test_unknown_and_ill_typed_parameters_are_one_line(name, tmp_path):
    stage = stages.get(name)
    positional = [tmp_path / k for k, s in stage.inputs.items() if not (s.optional or s.scratch or s.many)]
    positional.append(tmp_path / "out")
    for k, s in stage.inputs.items():  # lists of files are options, after the positionals
        if s.many:
            positional += [f"--{k}", tmp_path / k]
    res = run_pplc(name, *positional, "--params", '{"bogus": 1}')
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    section = stage.section
    assert len(lines) == 1 and f"unknown parameter '{section}.bogus'" in lines[0], res.stderr
    field, wrong = _first_leaf(stage)
    if field is None:
        return  # dynamics-compare has no parameters
    res = run_pplc(name, *positional, "--" + field.replace("_", "-"), str(wrong))
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and f"'{section}.{field}'" in lines[0] and "Traceback" not in res.stderr
    assert not (tmp_path / "out").exists()


def _snakemake_config_error(tmp_path, section: dict) -> subprocess.CompletedProcess:
    cfg = tmp_path / f"bad{abs(hash(str(section)))}.yaml"
    cfg.write_text(yaml.safe_dump({"results": str(tmp_path / "r"), **section}))
    return subprocess.run(
        [SNAKEMAKE, "-n", "--configfile", str(cfg)], cwd=ROOT, capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize("name", [n for n in STAGE_NAMES if _first_leaf(stages.get(n))[0]])
def test_snakemake_rejects_unknown_and_ill_typed_keys_of_every_section(name, tmp_path):
    field, wrong = _first_leaf(stages.get(name))
    section = stages.get(name).section
    cases = [({section: {"bogus": 1}}, f"unknown config key '{section}.bogus'")]
    cases.append(({section: {field: wrong}}, f"invalid config key '{section}.{field}'"))
    if name == "simulate":
        cases.append(({"plant": {"vessel": {"pipeline": {"bogus": 1}}}}, "'plant.vessel.pipeline.bogus'"))
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda c: _snakemake_config_error(tmp_path, c[0]), cases))
    for (_, message), res in zip(cases, results):
        text = res.stdout + res.stderr  # Snakemake prints its errors to stdout when not on a terminal
        assert res.returncode != 0
        assert sum(message in line for line in text.splitlines()) == 1, text
        assert "Traceback" not in text
    assert not (tmp_path / "r").exists()


def test_bad_params_json_is_one_line(tmp_path):
    res = run_pplc("screen", tmp_path / "a", tmp_path / "b", tmp_path / "out", "--params", "{not json")
    assert res.returncode == 2
    assert res.stderr.startswith("error: --params is not valid JSON") and len(res.stderr.splitlines()) == 1


def test_missing_input_is_one_line(tmp_path):
    res = run_pplc("screen", tmp_path / "nowhere.parquet", tmp_path / "channels.csv", tmp_path / "out")
    assert res.returncode == 2
    assert res.stderr.strip() == f"error: {tmp_path / 'nowhere.parquet'}: file not found"


def test_a_bug_inside_a_stage_shows_its_traceback(tmp_path, monkeypatch):
    """Only UserInputError is a user mistake; any other exception propagates (a traceback, exit 1)."""
    (tmp_path / "logs.csv").write_text("x\n")
    stage = stages.get("ingest")

    def broken(*args, **kwargs):
        return {}["missing"]  # a KeyError: a bug, not a user error

    monkeypatch.setattr(stages, "all_stages", lambda: [dataclasses.replace(stage, run=broken)])
    with pytest.raises(KeyError):
        cli.main(["ingest", str(tmp_path / "logs.csv"), str(tmp_path / "out"), *ROLE_ARGS])


def test_mlflow_failure_warns_and_keeps_the_outputs(tmp_path):
    synthetic_logs().to_csv(tmp_path / "logs.csv", index=False)
    blocked = tmp_path / "not-a-dir"
    blocked.write_text("a file where the store's folder should be")
    env = {"MLFLOW_TRACKING_URI": f"sqlite:///{blocked}/mlflow.db"}
    res = run_pplc(
        "ingest", tmp_path / "logs.csv", tmp_path / "clean", *ROLE_ARGS, "--track", tmp_path / "r", env=env
    )
    assert res.returncode == 0, res.stderr
    assert "warning: MLflow logging failed" in res.stderr and "the outputs are kept" in res.stderr
    assert (tmp_path / "clean" / "logs.parquet").exists() and (tmp_path / "clean" / "report.json").exists()
