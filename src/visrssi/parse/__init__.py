"""Parse a session's gateway POSTs (payloads.jsonl) into a tidy readings table and a quarantine.

`decode` reads the lines and bodies into typed columns; `checks` decides what is kept and what is
quarantined (`reasons`); `step` runs the two over a session and reports the reconciled counts;
`writer` holds the tables' schemas and writes them.
"""

from importlib import import_module

from visrssi.parse.reasons import *  # noqa: F403 (the reason names are part of the parser's interface)
from visrssi.parse.settings import ParseSettings  # noqa: F401 (part of the interface)

# The parser's interface, imported on first use (PEP 562): the rule files import the package for
# ParseSettings at every Snakemake start, and the steps' modules import pandas and pyarrow.
_INTERFACE = {
    "read_lines": "decode", "to_utc_ns": "decode",
    "ParseResult": "step", "SessionError": "step", "load_session_span": "step", "parse_lines": "step",
    "parse_session": "step",
    "IMAGES_SCHEMA": "writer", "QUARANTINE_SCHEMA": "writer", "READINGS_SCHEMA": "writer", "write_result": "writer",
}


def __getattr__(name: str):
    if name not in _INTERFACE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f"{__name__}.{_INTERFACE[name]}"), name)
