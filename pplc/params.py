"""Stage parameters: one dataclass per stage is the single source of defaults, types, ranges and docs.

A stage declares its parameters once, as a frozen dataclass whose fields are
made with :func:`param` (a leaf) or :func:`section` (a nested dataclass)::

    @dataclass(frozen=True)
    class Params:
        max_interp_s: int = param(30, "NaN gaps up to this many seconds are interpolated", minimum=0)
        mic_backend: Literal["pplc", "minepy"] = param("pplc", "pplc.mic (exact, faster) or minepy")

From that one declaration come:

- :func:`parse` — a plain mapping (``--params`` JSON, a config section) to a
  ``Params``: missing keys take the defaults; an unknown key, a wrong type or a
  value out of range raises :class:`~pplc.io.UserInputError` with one line
  naming the key;
- :func:`schema` — the JSON schema (draft 2020-12) of the config section,
  from which ``workflow/schemas/config.schema.yaml`` is generated
  (``python -m pplc.config``);
- :func:`as_dict` — the parameters as plain JSON values (tuples as lists).

Where a value comes from in ``config.yaml`` is part of the declaration:
``config=`` names its dotted path (default ``<section>.<field>``; e.g. the
top-level ``train_fraction``, or ``data.target`` for a role column), or
``None`` for a value that only the rule knows (a wildcard such as ``arch``).
``job=False`` marks a key of the config section that belongs to the rule, not
to the job (``threads``, the list of ``archs``): it is validated with the rest
but not passed to ``run``.

Supported field types: ``bool``, ``int``, ``float``, ``str``, ``Literal[...]``,
``X | None``, ``tuple[X, ...]`` (a list in YAML/JSON) and nested dataclasses.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from typing import Any, Literal, Union

from pplc.io import UserInputError

_MISSING = dataclasses.MISSING


def param(
    default,
    doc: str,
    *,
    minimum: float | None = None,
    maximum: float | None = None,
    exclusive_minimum: float | None = None,
    exclusive_maximum: float | None = None,
    min_items: int | None = None,
    unique_items: bool = False,
    min_length: int | None = None,
    config: str | None | type(_MISSING) = _MISSING,
    job: bool = True,
):
    """A leaf parameter with its default, a one-line doc and its range (inclusive unless exclusive_)."""
    meta = {
        "doc": doc,
        "minimum": minimum,
        "maximum": maximum,
        "exclusive_minimum": exclusive_minimum,
        "exclusive_maximum": exclusive_maximum,
        "min_items": min_items,
        "unique_items": unique_items,
        "min_length": min_length,
        "config": config,
        "job": job,
    }
    if isinstance(default, list):
        default = tuple(default)
    return dataclasses.field(default=default, metadata=meta)


def section(cls, doc: str, *, config: str | None | type(_MISSING) = _MISSING):
    """A nested group of parameters (a dataclass), e.g. the plant's ``vessel.pipeline``."""
    return dataclasses.field(default_factory=cls, metadata={"doc": doc, "config": config, "job": True})


def fields(cls) -> list[dataclasses.Field]:
    return list(dataclasses.fields(cls))


@functools.cache
def _hints(cls) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def config_path(f: dataclasses.Field, section_name: str) -> str | None:
    """Dotted config path of a field (``None``: not from the config)."""
    path = f.metadata.get("config", _MISSING)
    return f"{section_name}.{f.name}" if path is _MISSING else path


def job_fields(cls) -> list[dataclasses.Field]:
    """The fields a job receives (``job=False`` keys belong to the rule)."""
    return [f for f in fields(cls) if f.metadata.get("job", True)]


# --------------------------------------------------------------------------- #
# parsing
# --------------------------------------------------------------------------- #
def _optional(tp) -> tuple[Any, bool]:
    """(inner type, whether None is allowed) of ``X | None``."""
    if typing.get_origin(tp) in (Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(tp)) == 2:
            return args[0], True
        raise TypeError(f"unsupported union {tp}")
    return tp, False


def _type_name(tp) -> str:
    tp, nullable = _optional(tp)
    if typing.get_origin(tp) is Literal:
        name = "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    elif typing.get_origin(tp) is tuple:
        name = f"a list of {_type_name(typing.get_args(tp)[0])}s"
    else:
        name = {bool: "a boolean", int: "an integer", float: "a number", str: "a string"}.get(tp, str(tp))
    return name + (" or null" if nullable else "")


def _bad(key: str, tp, value) -> UserInputError:
    return UserInputError(f"parameter '{key}' must be {_type_name(tp)}, got {value!r}")


def _check_range(key: str, meta: dict, value) -> None:
    lo, hi = meta.get("minimum"), meta.get("maximum")
    xlo, xhi = meta.get("exclusive_minimum"), meta.get("exclusive_maximum")
    if lo is not None and value < lo:
        raise UserInputError(f"parameter '{key}' = {value!r} is below its minimum {lo}")
    if hi is not None and value > hi:
        raise UserInputError(f"parameter '{key}' = {value!r} is above its maximum {hi}")
    if xlo is not None and value <= xlo:
        raise UserInputError(f"parameter '{key}' = {value!r} must be greater than {xlo}")
    if xhi is not None and value >= xhi:
        raise UserInputError(f"parameter '{key}' = {value!r} must be less than {xhi}")


def _leaf(key: str, tp, meta: dict, value):
    """Check and convert one value of type ``tp``."""
    inner, nullable = _optional(tp)
    if value is None:
        if nullable:
            return None
        raise _bad(key, tp, value)
    origin = typing.get_origin(inner)
    if origin is Literal:
        if value not in typing.get_args(inner):
            raise _bad(key, tp, value)
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise _bad(key, tp, value)
        item_tp = typing.get_args(inner)[0]
        items = tuple(_leaf(f"{key}[{i}]", item_tp, meta, v) for i, v in enumerate(value))
        if meta.get("min_items") is not None and len(items) < meta["min_items"]:
            raise UserInputError(f"parameter '{key}' needs at least {meta['min_items']} item(s)")
        if meta.get("unique_items") and len(set(items)) != len(items):
            raise UserInputError(f"parameter '{key}' has repeated items: {list(items)}")
        return items
    if inner is bool:
        if not isinstance(value, bool):
            raise _bad(key, tp, value)
        return value
    if inner is str:
        if not isinstance(value, str):
            raise _bad(key, tp, value)
        if meta.get("min_length") is not None and len(value) < meta["min_length"]:
            raise UserInputError(f"parameter '{key}' must have at least {meta['min_length']} character(s)")
        return value
    if inner in (int, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _bad(key, tp, value)
        if inner is int:
            if isinstance(value, float) and not value.is_integer():
                raise _bad(key, tp, value)
            value = int(value)
        else:
            value = float(value)
            if not math.isfinite(value):
                raise _bad(key, tp, value)
        _check_range(key, meta, value)
        return value
    raise TypeError(f"unsupported parameter type {tp} of '{key}'")


def parse(cls, values: dict | None, where: str = ""):
    """A ``cls`` from a plain mapping; one-line :class:`UserInputError` naming a bad key."""
    values = {} if values is None else values
    prefix = f"{where}." if where else ""
    if not isinstance(values, dict):
        raise UserInputError(f"parameters '{where or 'params'}' must be a mapping, got {values!r}")
    known = {f.name: f for f in fields(cls)}
    for key in values:
        if key not in known:
            raise UserInputError(f"unknown parameter '{prefix}{key}' (known: {', '.join(known)})")
    hints = _hints(cls)
    kwargs = {}
    for name, f in known.items():
        if name not in values:
            continue
        tp = hints[name]
        if dataclasses.is_dataclass(tp):
            kwargs[name] = parse(tp, values[name], f"{prefix}{name}")
        else:
            kwargs[name] = _leaf(f"{prefix}{name}", tp, f.metadata, values[name])
    return cls(**kwargs)


def as_dict(params) -> dict:
    """Plain JSON values (tuples become lists), nested sections as dicts."""

    def plain(v):
        if dataclasses.is_dataclass(v):
            return {f.name: plain(getattr(v, f.name)) for f in fields(v)}
        if isinstance(v, tuple):
            return [plain(x) for x in v]
        return v

    return plain(params)


# --------------------------------------------------------------------------- #
# JSON schema
# --------------------------------------------------------------------------- #
def _leaf_schema(tp, meta: dict) -> dict:
    inner, nullable = _optional(tp)
    origin = typing.get_origin(inner)
    if origin is Literal:
        out = {"type": "string", "enum": list(typing.get_args(inner))}
    elif origin is tuple:
        out = {"type": "array", "items": _leaf_schema(typing.get_args(inner)[0], meta)}
        if meta.get("min_items") is not None:
            out["minItems"] = meta["min_items"]
        if meta.get("unique_items"):
            out["uniqueItems"] = True
        return out  # ranges apply to the items
    else:
        out = {"type": {bool: "boolean", int: "integer", float: "number", str: "string"}[inner]}
        if meta.get("min_length") is not None:
            out["minLength"] = meta["min_length"]
        for key, name in (
            ("minimum", "minimum"),
            ("maximum", "maximum"),
            ("exclusive_minimum", "exclusiveMinimum"),
            ("exclusive_maximum", "exclusiveMaximum"),
        ):
            if meta.get(key) is not None:
                out[name] = meta[key]
    if nullable:
        out["type"] = [out["type"], "null"]
    return out


def schema(cls, doc: str | None = None, section_name: str | None = None) -> dict:
    """JSON schema of ``cls`` as a config section (unknown keys rejected, defaults filled in).

    With ``section_name``, fields whose config path is elsewhere (a top-level
    key, ``data.*``) or nowhere (a wildcard) are left out: they are not keys of
    this section.
    """
    hints = _hints(cls)
    props = {}
    for f in fields(cls):
        if section_name is not None and config_path(f, section_name) != f"{section_name}.{f.name}":
            continue
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            props[f.name] = schema(tp, f.metadata.get("doc", ""))
            continue
        leaf = _leaf_schema(tp, f.metadata)
        leaf["default"] = as_dict(f.default) if isinstance(f.default, tuple) else f.default
        leaf["description"] = f.metadata.get("doc", "")
        props[f.name] = leaf
    return {
        "type": "object",
        "description": (doc if doc is not None else (cls.__doc__ or "")).strip(),
        "additionalProperties": False,
        "default": {},
        "properties": props,
    }


def help_line(f: dataclasses.Field, cls) -> str:
    """One line for ``--help``: the doc, the type and range, the default."""
    meta, tp = f.metadata, _hints(cls)[f.name]
    rng = []
    for key, sym in (
        ("minimum", ">="),
        ("exclusive_minimum", ">"),
        ("maximum", "<="),
        ("exclusive_maximum", "<"),
    ):
        if meta.get(key) is not None:
            rng.append(f"{sym} {meta[key]}")
    default = as_dict(f.default) if isinstance(f.default, tuple) else f.default
    text = (
        f"{meta.get('doc', '')} ({_type_name(tp)}{'; ' + ', '.join(rng) if rng else ''}; default {default!r})"
    )
    return text.replace("%", "%%")
