"""Load and validate a PPLC configuration outside Snakemake.

Snakemake validates ``config.yaml`` itself (``workflow/rules/common.smk``);
this module applies the same JSON schema, with its defaults, for the CLI so
``python -m pplc simulate --config my.yaml`` rejects the same mistakes.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import yaml

from pplc.io import UserInputError

SCHEMA_DIR = Path(__file__).resolve().parent.parent / "workflow" / "schemas"
CONFIG_SCHEMA = SCHEMA_DIR / "config.schema.yaml"


def _registry():
    from referencing import Registry, Resource

    resources = []
    for path in SCHEMA_DIR.glob("*.schema.yaml"):
        schema = yaml.safe_load(path.read_text())
        resources.append((path.name, Resource.from_contents(schema, default_specification=_draft())))
    return Registry().with_resources(resources)


def _draft():
    from referencing.jsonschema import DRAFT202012

    return DRAFT202012


def _with_defaults(validator_class):
    """A validator that fills in ``default`` values, as snakemake's validate does."""
    from jsonschema import validators

    validate_properties = validator_class.VALIDATORS["properties"]

    def set_defaults(validator, properties, instance, schema):
        if isinstance(instance, dict):
            for name, sub in properties.items():
                if isinstance(sub, dict) and "default" in sub:
                    instance.setdefault(name, json.loads(json.dumps(sub["default"])))
        yield from validate_properties(validator, properties, instance, schema)

    return validators.extend(validator_class, {"properties": set_defaults})


def validate_config(config: dict, source="config") -> dict:
    """Validate ``config`` in place (defaults filled in); raise UserInputError naming the key."""
    from jsonschema import Draft202012Validator

    schema = yaml.safe_load(CONFIG_SCHEMA.read_text())
    validator = _with_defaults(Draft202012Validator)(schema, registry=_registry())
    errors = sorted(validator.iter_errors(config), key=lambda e: list(e.absolute_path))
    if errors:
        err = errors[0]
        path = [str(p) for p in err.absolute_path]
        if err.validator == "additionalProperties" and isinstance(err.instance, dict):
            extra = sorted(set(err.instance) - set(err.schema.get("properties", {})))
            key = ".".join(path + extra[:1])
            raise UserInputError(f"unknown config key '{key}'", file=source)
        key = ".".join(path) or "(top level)"
        raise UserInputError(f"invalid config key '{key}': {err.message}", file=source)
    return config


def load_config(path) -> dict:
    path = Path(path)
    try:
        config = yaml.safe_load(path.read_text()) or {}
    except FileNotFoundError:
        raise UserInputError("config file not found", file=path) from None
    except yaml.YAMLError as exc:
        raise UserInputError(f"not valid YAML ({exc.__class__.__name__})", file=path) from None
    if not isinstance(config, dict):
        raise UserInputError("config must be a mapping", file=path)
    return validate_config(config, source=path)


def config_hash(config: dict) -> str:
    """A short, stable hash of a configuration (tag of every MLflow run)."""
    blob = json.dumps(config, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:12]
