"""The configuration: its schema, generated from the stages' ``Params``, and its validation.

``config.yaml`` has a few workflow-wide keys (:class:`WorkflowParams`), the
``data:`` source, and one section per stage whose keys are the fields of that
stage's ``Params`` (:mod:`pplc.params`). The JSON schema is built here in
memory from those dataclasses, so validation needs no file from the
repository (a non-editable install works); ``workflow/schemas/*.schema.yaml``
are the same schema written out for Snakemake's report and readers::

    python -m pplc.config > workflow/schemas/config.schema.yaml   # rewrites it

and ``tests/test_config.py`` keeps the files and the dataclasses in sync.
Snakemake validates the config at start-up through :func:`validate_config`
(``workflow/rules/common.smk``), the CLI through :func:`load_config`; both
fill in the defaults and reject a bad key with one line naming it.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import yaml

from pplc import params as P
from pplc.io import UserInputError


@dataclass(frozen=True)
class WorkflowParams:
    """Workflow-wide keys of config.yaml."""

    results: str = P.param(
        "results", "Output root; every stage writes under it, MLflow's sqlite store too.", min_length=1
    )
    experiment: str = P.param("pplc", "MLflow experiment name.", min_length=1)
    seed: int = P.param(0, "Seed of every learning stage.", minimum=0)
    window: int = P.param(
        7,
        "History length: the dynamics model's input is a window of this many codes, one per second "
        "(source Fig. 5).",
        minimum=1,
        maximum=600,
    )
    train_fraction: float = P.param(
        0.8,
        "Chronological split; the first share of rows trains, the rest is held out (decided by ingest).",
        exclusive_minimum=0,
        exclusive_maximum=1,
    )


def shared(name: str):
    """A stage field that takes the workflow-wide key ``name`` (same type, default and doc)."""
    f = {f.name: f for f in dataclasses.fields(WorkflowParams)}[name]
    meta = dict(f.metadata)
    return P.param(
        f.default,
        meta.pop("doc"),
        **{k: v for k, v in meta.items() if k not in ("config", "job")},
        config=name,
    )


_CHANNEL = {"type": "string", "minLength": 1}
_DATA_SCHEMA = {
    "description": "`plant` simulates logs with the embedded dredger; a mapping names a "
    "user's log file and the roles of its channels.",
    "default": "plant",
    "oneOf": [
        {"type": "string", "enum": ["plant"]},
        {
            "type": "object",
            "additionalProperties": False,
            "required": ["path", "timestamp", "target", "action", "safety"],
            "properties": {
                "path": {
                    "type": "string",
                    "minLength": 1,
                    "description": "CSV or Parquet file of monitoring logs.",
                },
                "timestamp": {**_CHANNEL, "description": "Timestamp column."},
                "target": {**_CHANNEL, "description": "Slurry concentration channel (the target)."},
                "action": {**_CHANNEL, "description": "Swing-speed channel (the action)."},
                "channels": {
                    "type": "string",
                    "description": "Optional channel table CSV (name, unit, alarm_low, alarm_high, ...).",
                },
                "safety": {
                    "type": "object",
                    "additionalProperties": False,
                    "required": ["density", "cutter_current", "pump_current", "vacuum", "velocity"],
                    "properties": {
                        c: dict(_CHANNEL)
                        for c in ("density", "cutter_current", "pump_current", "vacuum", "velocity")
                    },
                },
            },
        },
    ],
}

SCHEMA_HEADER = """\
# JSON schema (draft 2020-12) of config.yaml. GENERATED from the stages' Params
# dataclasses (pplc/params.py, pplc/config.py): do not edit; regenerate with
#   python -m pplc.config
# (tests/test_config.py checks that this file and the dataclasses agree).
"""


def _sections() -> dict[str, type]:
    """Config section -> the Params holding its keys, in DAG order (``plant``: simulate's nested one)."""
    from pplc import stages

    out: dict[str, type] = {}
    for stage in stages.all_stages():
        hints = P._hints(stage.params)
        for f in P.fields(stage.params):
            path = P.config_path(f, stage.section)
            if path is None:
                continue
            if path.split(".")[0] == stage.section:
                out.setdefault(stage.section, stage.params)
            elif "." not in path and dataclasses.is_dataclass(hints[f.name]):
                out[path] = hints[f.name]
    return out


def config_schema(plant_ref: str | None = None) -> dict:
    """The JSON schema of config.yaml; ``plant_ref`` refers to a separate plant schema file."""
    props: dict = {}
    wf = P.schema(WorkflowParams)["properties"]
    props.update({k: wf[k] for k in ("results", "experiment", "seed")})
    props["data"] = copy.deepcopy(_DATA_SCHEMA)
    for name, cls in _sections().items():
        if plant_ref and name == "plant":
            props[name] = {"$ref": plant_ref}
        elif name == "plant":
            props[name] = P.schema(cls)
        else:
            props[name] = P.schema(cls, section_name=name)
        if name == "ingest":  # window and train_fraction sit after the ingest section, as in config.yaml
            props.update({k: wf[k] for k in ("window", "train_fraction")})
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "description": "Configuration of a PPLC run (config.yaml). Unknown keys are rejected.",
        "type": "object",
        "additionalProperties": False,
        "properties": props,
    }


def schema_yaml() -> str:
    """The text of ``workflow/schemas/config.schema.yaml``."""
    return SCHEMA_HEADER + yaml.safe_dump(
        config_schema(plant_ref="plant.schema.yaml"), sort_keys=False, width=100, allow_unicode=True
    )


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

    validator = _with_defaults(Draft202012Validator)(config_schema())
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


def get_path(config: dict, path: str, default=None):
    """``config`` at a dotted ``path`` (``data.safety.density``), or ``default`` where it stops."""
    node = config
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            return default
        node = node[key]
    return node


def job_params(config: dict, stage_name: str, **wildcards) -> dict:
    """The parameters one job of ``stage_name`` receives, gathered from the (validated) config.

    Every job field is looked up at its config path; a path the config does not
    reach (``data.target`` when ``data: plant``) leaves the default; a field
    with no config path takes its value from ``wildcards``.
    """
    from pplc import stages

    stage = stages.get(stage_name)
    cls = stage.params
    out = {}
    for f in P.job_fields(cls):
        path = P.config_path(f, stage.section)
        if path is None:
            if f.name in wildcards:  # Snakemake's wildcards are strings
                value = wildcards[f.name]
                out[f.name] = int(value) if P._hints(cls)[f.name] is int else value
            continue
        missing = object()
        value = get_path(config, path, missing)
        if value is not missing:
            out[f.name] = value
    return out


def config_hash(config: dict) -> str:
    """A short, stable hash of a configuration (tag of every MLflow run)."""
    blob = json.dumps(config, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:12]


if __name__ == "__main__":  # pragma: no cover
    print(schema_yaml(), end="")
