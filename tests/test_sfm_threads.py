"""Features and matching on 1 and on 2 threads write the same database bytes (the tiny twin's s01)."""

import filecmp
import sqlite3

import pytest

from visrssi.core import config
from visrssi.sfm import features, matching
from visrssi.sfm.settings import FeatureSettings, MatchSettings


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
        features.main(raw_dir=raw, session="s01", keyframes_path=keyframes, database=out / "features.db",
                      settings=FeatureSettings.from_config(cfg), num_threads=threads)
        matching.main(features_db=out / "features.db", keyframes_path=keyframes, session="s01",
                      database=out / "database.db", pairs_path=out / "pairs.txt",
                      settings=MatchSettings.from_config(cfg), num_threads=threads)
    one, two = tmp_path / "1", tmp_path / "2"
    assert rows(one / "database.db") == rows(two / "database.db")
    assert len(rows(one / "database.db")["two_view_geometries"]) > 100
    for name in ("features.db", "database.db", "pairs.txt"):
        assert filecmp.cmp(one / name, two / name, shallow=False), name
