"""COLMAP databases that threaded steps write with the same bytes as one thread would.

Threaded feature extraction and matching compute each image's features and each pair's matches
on their own, so the rows are the same whatever the threads; only the order in which they reach
SQLite, and so the file's page layout, differs. Rewriting the file with VACUUM INTO copies every
table in key order into a fresh file, which then depends on the rows alone (tests/test_sfm_threads.py).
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
