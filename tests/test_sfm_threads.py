"""Features and matching on 1 and on 2 threads write the same database bytes (the tiny twin's s01)."""

import filecmp
import sqlite3

import pytest
from test_sfm_workflow import MATCH_KEYS

from visrssi import config
from visrssi.sfm import features, matching

FEATURE_KEYS = ("sfm.max_num_features", "sfm.first_octave", "keyframes.others")


def rows(database):
    connection = sqlite3.connect(database)
    try:
        return {table: connection.execute(f"SELECT * FROM {table} ORDER BY rowid").fetchall()
                for table in ("images", "keypoints", "descriptors", "matches", "two_view_geometries")}
    finally:
        connection.close()


@pytest.mark.e2e
def test_one_and_two_threads_give_byte_identical_databases(tiny_run, tmp_path):
    cfg = config.load(tiny_run.path("config.yaml"))
    raw, keyframes = tiny_run.path("data/raw"), tiny_run.path("results/sfm/s01/keyframes.parquet")
    for threads in (1, 2):
        out = tmp_path / str(threads)
        out.mkdir()
        features.extract(raw, "s01", keyframes, out / "features.db", config.select(cfg, *FEATURE_KEYS), threads)
        matching.match(out / "features.db", keyframes, "s01", out / "database.db", out / "pairs.txt",
                       config.select(cfg, *MATCH_KEYS), threads)
    one, two = tmp_path / "1", tmp_path / "2"
    assert rows(one / "database.db") == rows(two / "database.db")
    assert len(rows(one / "database.db")["two_view_geometries"]) > 100
    for name in ("features.db", "database.db", "pairs.txt"):
        assert filecmp.cmp(one / name, two / name, shallow=False), name
