"""Parse a session's gateway POSTs (payloads.jsonl) into a tidy readings table and a quarantine.

`decode` reads the lines and bodies into typed columns; `checks` decides what is kept and what is
quarantined (`reasons`), and reports the reconciled counts.
"""

from visrssi.parse.checks import (IMAGES_SCHEMA, QUARANTINE_SCHEMA, READINGS_SCHEMA, ParseResult, ParseSettings,
                                  SessionError, load_session_span, parse_lines, parse_session, write_result)
from visrssi.parse.decode import read_lines, to_utc_ns
from visrssi.parse.reasons import *  # noqa: F403 (the reason names are part of the parser's interface)
