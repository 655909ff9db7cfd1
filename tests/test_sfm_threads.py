"""The image ranking that picks the pairs to match does not change from call to call (the tiny twin's
s01). That features on one and on two threads write the same bytes is checked with the rest of the
deterministic chain in tests/test_sfm_workflow.py."""

import shutil

import pytest

from visrssi.core import config
from visrssi.sfm.names import database_images
from visrssi.sfm.retrieval import build_vocabulary, most_similar
from visrssi.sfm.settings import MatchSettings


@pytest.mark.e2e
def test_image_ranking_is_the_same_on_every_call(tiny_run, tmp_path):
    """Ranking once gave another order in 4 of 8 repeats when pycolmap ran it on two threads."""
    cfg = config.load(tiny_run.path("config.yaml"))
    # pycolmap writes to a database it opens, so the ranking works on a copy of the built one
    features_db = shutil.copyfile(tiny_run.path("results/sfm/s01/features.db"), tmp_path / "features.db")
    vocabulary = tmp_path / "vocabulary.bin"
    build_vocabulary(features_db, vocabulary, MatchSettings.from_config(cfg).vocabulary_words, seed=0, num_threads=2)
    queries = database_images(features_db)
    rankings = [most_similar(features_db, vocabulary, queries, num_images=20) for _ in range(6)]
    assert all(len(ranked) == 20 for ranked in rankings[0].values())
    assert all(ranking == rankings[0] for ranking in rankings[1:])
