"""Load and validate the pipeline configuration against its JSON schema, filling in defaults."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from visrssi.core.paths import CONFIG_SCHEMA, DEFAULT_CONFIG


class ConfigError(ValueError):
    """The configuration breaks its schema. The message is one line naming the key."""


def _with_defaults(validator_class):
    """Extend a validator so that `default` values fill in missing keys while validating."""
    validate_properties = validator_class.VALIDATORS["properties"]

    def fill_defaults(validator, properties, instance, schema):
        if isinstance(instance, dict):
            for name, subschema in properties.items():
                if "default" in subschema and name not in instance:
                    instance[name] = copy.deepcopy(subschema["default"])
        yield from validate_properties(validator, properties, instance, schema)

    return jsonschema.validators.extend(validator_class, {"properties": fill_defaults})


_Validator = _with_defaults(jsonschema.Draft202012Validator)


# libyaml's loader reads the schema in about 12 ms instead of 170: it is read on every Snakemake start
_SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def load_schema(path: Path = CONFIG_SCHEMA) -> dict:
    with open(path) as f:
        return yaml.load(f, Loader=_SafeLoader)


def _describe(error: jsonschema.ValidationError) -> str:
    key = ".".join(str(p) for p in error.absolute_path) or "<top level>"
    if error.validator == "additionalProperties":
        allowed = sorted(error.schema.get("properties", {}))
        extra = sorted(set(error.instance) - set(allowed))
        where = f"{key}." if error.absolute_path else ""
        return f"config key '{where}{extra[0]}' is not known (allowed here: {', '.join(allowed)})"
    return f"config key '{key}': {error.message}"


def validate(config: Mapping[str, Any], schema: dict | None = None) -> dict:
    """Return a validated deep copy of `config` with defaults filled in, or raise ConfigError."""
    resolved = copy.deepcopy(dict(config))
    validator = _Validator(schema if schema is not None else load_schema())
    errors = sorted(validator.iter_errors(resolved), key=lambda e: list(e.absolute_path))
    if errors:
        raise ConfigError(_describe(jsonschema.exceptions.best_match(errors)))
    return resolved


def load(path: Path | str = DEFAULT_CONFIG, overrides: Mapping[str, Any] | None = None) -> dict:
    """Read a YAML config file, apply nested overrides, validate and fill defaults."""
    with open(path) as f:
        config = yaml.safe_load(f) or {}
    if overrides:
        config = merge(config, overrides)
    return validate(config)


def merge(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict:
    """Deep-merge `overrides` into a copy of `base` (dicts merge, everything else replaces)."""
    merged = copy.deepcopy(dict(base))
    for key, value in overrides.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def select(config: Mapping[str, Any], *keys: str) -> dict[str, Any]:
    """The values of dotted config keys, keyed by the dotted key.

    Rules pass this as their `settings` param: Snakemake then reruns a job when exactly these
    values change, and the DVC generator turns the keys into that stage's `params`.
    """
    out = {}
    for key in keys:
        node: Any = config
        for part in key.split("."):
            node = node[part]
        out[key] = copy.deepcopy(node)
    return out
