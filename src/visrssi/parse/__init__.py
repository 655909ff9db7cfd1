"""Parse a session's gateway POSTs (payloads.jsonl) into a tidy readings table and a quarantine.

`decode` reads the lines and bodies into typed columns; `checks` decides what is kept and what is
quarantined (`reasons`); `step` runs the two over a session and reports the reconciled counts;
`writer` holds the tables' schemas and writes them.
"""

from visrssi.parse.decode import read_lines, to_utc_ns
from visrssi.parse.reasons import *  # noqa: F403 (the reason names are part of the parser's interface)
from visrssi.parse.step import ParseResult, ParseSettings, SessionError, load_session_span, parse_lines, parse_session
from visrssi.parse.writer import IMAGES_SCHEMA, QUARANTINE_SCHEMA, READINGS_SCHEMA, write_result
