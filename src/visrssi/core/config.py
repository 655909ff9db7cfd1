"""Load and validate the pipeline configuration against its JSON schema, filling in defaults."""

from __future__ import annotations

import copy
import hashlib
import json
import os
from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import Any

import yaml

from visrssi.core.paths import CONFIG_SCHEMA, DEFAULT_CONFIG


class ConfigError(ValueError):
    """The configuration breaks its schema. The message is one line naming the key."""


def _with_defaults(validator_class):
    """Extend a validator so that `default` values fill in missing keys while validating."""
    import jsonschema

    validate_properties = validator_class.VALIDATORS["properties"]

    def fill_defaults(validator, properties, instance, schema):
        if isinstance(instance, dict):
            for name, subschema in properties.items():
                if "default" in subschema and name not in instance:
                    instance[name] = copy.deepcopy(subschema["default"])
        yield from validate_properties(validator, properties, instance, schema)

    return jsonschema.validators.extend(validator_class, {"properties": fill_defaults})


# jsonschema is imported on first use: a Snakemake start whose config was checked before reads the
# result back instead (validate_once), and its import is a tenth of a second of every start.
@cache
def _validator_class():
    import jsonschema

    return _with_defaults(jsonschema.Draft202012Validator)


# libyaml's loader reads the schema in about 12 ms instead of 170: it is read on every Snakemake start
_SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def load_schema(path: Path = CONFIG_SCHEMA) -> dict:
    with open(path) as f:
        return yaml.load(f, Loader=_SafeLoader)


def _describe(error) -> str:
    """A jsonschema.ValidationError as one line naming the key."""
    key = ".".join(str(p) for p in error.absolute_path) or "<top level>"
    if error.validator == "additionalProperties":
        allowed = sorted(error.schema.get("properties", {}))
        extra = sorted(set(error.instance) - set(allowed))
        where = f"{key}." if error.absolute_path else ""
        return f"config key '{where}{extra[0]}' is not known (allowed here: {', '.join(allowed)})"
    return f"config key '{key}': {error.message}"


def validate(config: Mapping[str, Any], schema: dict | None = None) -> dict:
    """Return a validated deep copy of `config` with defaults filled in, or raise ConfigError."""
    import jsonschema

    resolved = copy.deepcopy(dict(config))
    validator = _validator_class()(schema if schema is not None else load_schema())
    errors = sorted(validator.iter_errors(resolved), key=lambda e: list(e.absolute_path))
    if errors:
        raise ConfigError(_describe(jsonschema.exceptions.best_match(errors)))
    return resolved


def validate_once(config: Mapping[str, Any], cache_dir: Path) -> dict:
    """validate(config) against the project schema, kept under `cache_dir` by the content of the
    config, the schema and this module, so that each Snakemake start (every `dvc repro` stage's
    too) checks a config only the first time it sees it. A config that is not plain JSON data is
    checked every time."""
    try:
        text = json.dumps(config, sort_keys=True)
    except TypeError:
        return validate(config)
    digest = hashlib.sha256(text.encode() + CONFIG_SCHEMA.read_bytes() + Path(__file__).read_bytes())
    path = Path(cache_dir) / f"config-{digest.hexdigest()[:16]}.json"
    if path.is_file():
        return json.loads(path.read_text())
    resolved = validate(config)
    kept = json.dumps(resolved)
    if json.loads(kept) == resolved:  # only what reads back the same
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_name(f"{path.name}.{os.getpid()}")
        partial.write_text(kept)
        partial.replace(path)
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
