"""On a tiny twin that comes back to the same places and whose references stand in a line (a
corridor survey): retrieval finds loop-closure pairs, and the planar prior aligns the model that a
3-D Sim3 cannot."""

import json

import numpy as np
import pandas as pd
import pycolmap
import pytest
from conftest import project_copy, run

from visrssi import config
from visrssi.paths import REPO_ROOT
from visrssi.sfm.align import AlignmentError, align_model, read_locations
from visrssi.sfm.names import in_session

CORRIDOR_CONFIG = REPO_ROOT / "tests" / "configs" / "corridor.yaml"
ALIGN_KEYS = ("align.min_common_images", "align.max_error_m", "align.max_outlier_fraction", "align.max_speed_m_s",
              "align.min_kept_fraction", "align.planar_prior")


@pytest.fixture(scope="module")
def corridor_run(tmp_path_factory):
    root = project_copy(tmp_path_factory.mktemp("corridor"), CORRIDOR_CONFIG)
    run(["snakemake", "--cores", "2", "results/sfm/s01/audit.json"], root)
    return root


def verified_pairs(database) -> dict[frozenset, int]:
    db = pycolmap.Database.open(database)
    try:
        names = {image.image_id: image.name for image in db.read_all_images()}
        pair_ids, inliers = db.read_two_view_geometry_num_inliers()
    finally:
        db.close()
    return {frozenset(names[i] for i in pycolmap.pair_id_to_image_pair(pair_id)): count
            for pair_id, count in zip(pair_ids, inliers) if count > 0}


@pytest.mark.e2e
def test_retrieval_finds_a_verified_loop_closure_where_the_walk_comes_back(corridor_run):
    cfg = config.load(corridor_run / "config.yaml")
    sfm = corridor_run / "results/sfm/s01"
    keyframes = pd.read_parquet(sfm / "keyframes.parquet")
    order = {f"sessions/s01/{image}": i for i, image in enumerate(keyframes.loc[keyframes["keyframe"], "image"])}
    truth = pd.read_parquet(corridor_run / "data/raw/truth/s01.parquet").set_index("image")
    verified = verified_pairs(sfm / "database.db")
    loops = []
    for line in (sfm / "pairs.txt").read_text().splitlines():
        a, b = line.split()
        if a in order and b in order and abs(order[a] - order[b]) > cfg["sfm"]["overlap"]:
            loops.append((a, b))
    assert loops, "no loop-closure pair was proposed"
    closed = [(a, b) for a, b in loops if verified.get(frozenset((a, b)), 0) >= 30]
    assert closed, "no proposed loop-closure pair verified"
    # A verified loop closure joins two visits of the same place: their true camera centres are close.
    distance = [np.hypot(*(truth.loc[in_session("s01", a), ["x", "y"]].to_numpy(float)
                           - truth.loc[in_session("s01", b), ["x", "y"]].to_numpy(float))) for a, b in closed]
    assert np.median(distance) < 2.0


@pytest.mark.e2e
def test_references_in_a_line_align_with_the_planar_prior_and_fail_clearly_without(corridor_run):
    cfg = config.load(corridor_run / "config.yaml")
    settings = config.select(cfg, *ALIGN_KEYS)
    assert settings["align.planar_prior"]
    audit = json.loads((corridor_run / "results/sfm/s01/audit.json").read_text())
    assert audit["registered_keyframe_fraction"] >= 0.75
    assert audit["error_2d"]["median_m"] <= 0.15
    rec = pycolmap.Reconstruction(corridor_run / "results/sfm/s01/sparse")
    locations = read_locations(corridor_run / "data/raw/reference/locations.txt")
    keyframes = pd.read_parquet(corridor_run / "results/sfm/s01/keyframes.parquet")
    with pytest.raises(AlignmentError, match=r"stand in a line.*align\.planar_prior: true"):
        align_model(rec, locations, keyframes, "s01", dict(settings, **{"align.planar_prior": False}))
