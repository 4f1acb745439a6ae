"""The config schema: defaults, unknown keys and bad values are named."""

import pytest
import yaml
from conftest import ROOT

from pplc.config import config_hash, load_config, validate_config
from pplc.io import UserInputError


def test_default_and_smoke_configs_validate():
    for name in ("config.yaml", "tests/smoke.yaml"):
        config = load_config(ROOT / name)
        assert config["ingest"]["max_interp_s"] == 30
        assert config["data"] == "plant"
    assert load_config(ROOT / "tests/smoke.yaml")["results"] == "results/smoke"


def test_defaults_filled_in():
    config = validate_config({})
    assert config["results"] == "results" and config["train_fraction"] == 0.8
    assert config["ingest"]["hampel_n_sigma"] == 5.0


@pytest.mark.parametrize(
    "config, key",
    [
        ({"bogus": 1}, "bogus"),
        ({"ingest": {"max_interp": 3}}, "ingest.max_interp"),
        ({"simulate": {"hours": -1}}, "simulate.hours"),
        ({"train_fraction": 1.5}, "train_fraction"),
        ({"window": "seven"}, "window"),
    ],
)
def test_bad_keys_and_values_are_named(config, key):
    with pytest.raises(UserInputError, match=rf"config key '{key}'"):
        validate_config(config)


def test_user_data_section_requires_roles():
    data = {"path": "x.csv", "timestamp": "t", "target": "cv", "action": "v"}
    with pytest.raises(UserInputError, match="data"):
        validate_config({"data": data})
    safety = dict.fromkeys(["density", "cutter_current", "pump_current", "vacuum", "velocity"], "c")
    assert validate_config({"data": {**data, "safety": safety}})["data"]["target"] == "cv"


def test_bad_yaml_file(tmp_path):
    bad = tmp_path / "c.yaml"
    bad.write_text("ingest: [unclosed\n")
    with pytest.raises(UserInputError, match="not valid YAML"):
        load_config(bad)


def test_config_hash_is_stable_and_sensitive():
    a = validate_config(yaml.safe_load((ROOT / "config.yaml").read_text()))
    b = validate_config(yaml.safe_load((ROOT / "config.yaml").read_text()))
    assert config_hash(a) == config_hash(b)
    b["seed"] = 1
    assert config_hash(a) != config_hash(b)


def test_schema_file_is_generated_from_the_stages_params():
    from pplc.config import schema_yaml

    path = ROOT / "workflow" / "schemas" / "config.schema.yaml"
    assert path.read_text() == schema_yaml(), "regenerate: python -m pplc.config > " + str(path)


def test_every_section_default_is_its_params_default():
    """The config's defaults are the dataclasses' defaults (one source), for every stage's section."""
    from pplc import params as P
    from pplc import stages

    config = validate_config({})
    for stage in stages.all_stages():
        for f in P.fields(stage.params):
            path = P.config_path(f, stage.section)
            if path is None or path.startswith("data."):
                continue
            node = config
            for key in path.split("."):
                node = node[key]
            assert node == P.as_dict(stage.params())[f.name], path


def test_validation_needs_no_file_of_the_repository(tmp_path):
    """A non-editable install (the package alone, no workflow/ beside it) validates a config."""
    import shutil
    import subprocess
    import sys

    shutil.copytree(ROOT / "pplc", tmp_path / "pplc", ignore=shutil.ignore_patterns("__pycache__"))
    code = (
        "import pplc; print(pplc.__file__); from pplc.config import validate_config; "
        "print(validate_config({'sdae': {}})['sdae']['code_dim'])"
    )
    res = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    where, code_dim = res.stdout.split()
    assert where.startswith(str(tmp_path)) and code_dim == "14"


def test_the_learned_worlds_bound_reaches_the_agents_and_the_evaluation():
    """``agents.bounded`` is one setting: the agents train in the world the evaluation judges them in."""
    from pplc.config import job_params

    config = validate_config({"agents": {"bounded": True}})
    for stage in ("agent", "agents-compare", "evaluate-rollouts", "evaluate-validity"):
        assert job_params(config, stage, algo="td3", controller="td3")["bounded"] is True, stage
    assert job_params(validate_config({}), "evaluate-rollouts", controller="td3")["bounded"] is True
    assert job_params(validate_config({"agents": {"bounded": None}}), "agent", algo="td3")["bounded"] is None
    with pytest.raises(UserInputError, match="agents.bounded"):
        validate_config({"agents": {"bounded": "yes"}})
