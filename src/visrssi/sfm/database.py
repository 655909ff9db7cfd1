"""COLMAP databases whose bytes depend on their rows alone, not on the threads that wrote them.

Threaded steps write their rows to SQLite in completion order, and so with another page layout
each time. Rewriting the file with VACUUM INTO copies every table in key order into a fresh file,
which then depends on the rows alone (tests/test_sfm_threads.py).
"""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path


def rewrite_in_key_order(database: Path | str) -> None:
    """Replace `database` by a fresh copy of it whose bytes depend only on its rows."""
    database = Path(database)
    fresh = database.with_name(database.name + ".rewrite")
    fresh.unlink(missing_ok=True)
    connection = sqlite3.connect(database)
    try:
        connection.execute("VACUUM INTO ?", (str(fresh),))
    finally:
        connection.close()
    os.replace(fresh, database)
