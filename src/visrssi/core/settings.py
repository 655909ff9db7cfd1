"""A step's settings: a frozen dataclass read from the config keys its rule selects (docs/config.md).

    @dataclass(frozen=True)
    class WindowSettings(StepSettings):
        section: ClassVar[str] = "window"
        seconds: float                                     # reads window.seconds
        max_gap_s: float = config_key("interpolate.max_gap_s")

    settings=settings_of(WindowSettings)                    # the rule's param (common.smk)
    WindowSettings.from_selected(snakemake.params.settings)   # in the rule's script
    WindowSettings.from_config(config)                       # anywhere else, from a whole config

The fields carry no defaults: the schema is the only source of defaults and checks, and a key the
rule does not select is an error here rather than a silent default.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

from visrssi.core.config import select


def config_key(dotted: str) -> Any:
    """A field read from `dotted` instead of `<section>.<field name>`."""
    return field(metadata={"config_key": dotted})


def nested(settings_class: type[StepSettings]) -> Any:
    """A field holding another step's whole settings object, read from that class's own keys
    (the map step judges a model by the alignment's check, so it holds AlignSettings)."""
    return field(metadata={"nested": settings_class})


def block(block_class: type[Block], key: str | None = None) -> Any:
    """A field holding one mapping of its section (`train.augment`), or of dotted `key` elsewhere in
    the config, as a frozen dataclass of its own."""
    return field(metadata={"block": block_class, **({"config_key": key} if key else {})})


def lookup(selected: Mapping[str, Any], key: str, owner: str) -> Any:
    """The value of dotted `key` inside the selected keys, which may hold it or a section above it."""
    for prefix, value in selected.items():
        if key == prefix or key.startswith(prefix + "."):
            for part in key[len(prefix):].split(".")[1:]:
                value = value[part]
            return value
    raise KeyError(f"{owner} reads config key '{key}', which its rule does not select; "
                   f"add it to the rule's settings(...)")


def _frozen(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


def _value(f, value: Any) -> Any:
    """A field's value as read: a block becomes its dataclass, a list a tuple."""
    return f.metadata["block"].from_mapping(value) if "block" in f.metadata else _frozen(value)


@dataclass(frozen=True)
class Block:
    """A nested block of settings (`train.augment`, `twin.camera`): a frozen dataclass built from one
    mapping of the validated config, whose fields carry no defaults either."""

    @classmethod
    def from_mapping(cls, value: Mapping[str, Any]):
        return cls(**{f.name: _value(f, value[f.name]) for f in fields(cls)})


@dataclass(frozen=True)
class StepSettings:
    """Base of every step's settings. `section` names the config section its fields live in
    (None: the top level, as in the collector's own settings file)."""

    section: ClassVar[str | None] = None

    @classmethod
    def config_keys(cls, section: str | None = None) -> list[str]:
        """The dotted key of each field. `section` replaces the class's own, for a class that
        serves several sections of one shape (`models.<name>`)."""
        return list(dict.fromkeys(key for keys in cls._field_keys(section).values() for key in keys))

    @classmethod
    def rule_keys(cls, config: Mapping[str, Any], wildcards: Mapping[str, str] | None = None) -> list[str]:
        """The keys a rule selects for this class under a whole validated `config` and a job's
        `wildcards`: its config_keys, unless what it reads depends on a value (the filter reads
        only the chosen method's block)."""
        return cls.config_keys()

    @classmethod
    def _field_keys(cls, section: str | None) -> dict[str, list[str]]:
        section = section or cls.section
        prefix = f"{section}." if section else ""
        return {f.name: (f.metadata["nested"].config_keys() if "nested" in f.metadata
                         else [f.metadata.get("config_key", prefix + f.name)]) for f in fields(cls)}

    @classmethod
    def from_selected(cls, selected: Mapping[str, Any], section: str | None = None):
        """From a rule's `settings(...)` param (dotted key -> value); lists become tuples."""
        keys = cls._field_keys(section)
        return cls(**{f.name: (f.metadata["nested"].from_selected(selected) if "nested" in f.metadata
                               else _value(f, lookup(selected, keys[f.name][0], cls.__name__)))
                      for f in fields(cls)})

    @classmethod
    def from_config(cls, config: Mapping[str, Any], section: str | None = None):
        """From a whole validated config (tests, benchmarks, the command line)."""
        keys = cls.config_keys(section) if section else cls.rule_keys(config)
        return cls.from_selected(select(config, *keys), section)
