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


def test_schema_defaults_match_the_stage_defaults():
    from pplc import reward, som
    from pplc.dynamics import DEFAULT_PARAMS as DYNAMICS_DEFAULTS

    config = validate_config({})
    assert config["som"] == som.DEFAULT_PARAMS
    assert config["reward"] == reward.DEFAULT_PARAMS
    dynamics = {k: v for k, v in config["dynamics"].items() if k not in ("archs", "threads")}
    assert dynamics == DYNAMICS_DEFAULTS
