"""On a tiny twin that comes back to the same places and whose references stand in a line (a
corridor survey): retrieval finds loop-closure pairs, and the planar prior aligns the model that a
3-D Sim3 cannot."""

import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pycolmap
import pytest

from visrssi.core import config
from visrssi.sfm.align import AlignmentError, align_model, read_locations
from visrssi.sfm.matching import verified_pairs
from visrssi.sfm.names import in_session
from visrssi.sfm.settings import AlignSettings
from visrssi.testing.project import REPO_ROOT, project_copy, run

CORRIDOR_CONFIG = REPO_ROOT / "tests" / "configs" / "corridor.yaml"


@pytest.fixture(scope="module")
def corridor_run(tmp_path_factory):
    root = project_copy(tmp_path_factory.mktemp("corridor"), CORRIDOR_CONFIG)
    run(["snakemake", "--cores", "2", "results/sfm/s01/audit.json"], root)
    return root


def revisits(truth: pd.DataFrame, names: list[str], min_apart: int) -> set[frozenset]:
    """Keyframe pairs (database names) more than `min_apart` keyframes apart whose true cameras stand
    within 1 m of each other and face within 30 degrees: the same place, seen again."""
    true = truth.loc[truth["kind"] == "image"].set_index("image")
    xy = true.loc[[in_session("s01", n) for n in names], ["x", "y"]].to_numpy()
    yaw = true.loc[[in_session("s01", n) for n in names], "yaw"].to_numpy()
    return {frozenset((names[i], names[j])) for i in range(len(names)) for j in range(i + min_apart + 1, len(names))
            if np.hypot(*(xy[i] - xy[j])) < 1.0 and abs(np.angle(np.exp(1j * (yaw[i] - yaw[j])))) < np.radians(30)}


@pytest.mark.e2e
def test_retrieval_finds_a_verified_loop_closure_where_the_walk_comes_back(corridor_run):
    overlap = config.load(corridor_run / "config.yaml")["sfm"]["overlap"]
    sfm = corridor_run / "results/sfm/s01"
    keyframes = pd.read_parquet(sfm / "keyframes.parquet")
    names = [f"sessions/s01/{image}" for image in keyframes.loc[keyframes["keyframe"], "image"]]
    same_place = revisits(pd.read_parquet(corridor_run / "data/raw/truth/s01.parquet"), names, overlap)
    assert same_place, "the twin's walk no longer comes back to a place: the test needs one"
    proposed = {frozenset(line.split()) for line in (sfm / "pairs.txt").read_text().splitlines()}
    verified = verified_pairs(sfm / "database.db")[1]
    closed = [pair for pair in same_place & proposed if verified.get(pair, 0) >= 30]
    assert closed, "no loop-closure pair between two visits of the same place was matched and verified"


@pytest.mark.e2e
def test_references_in_a_line_align_with_the_planar_prior_and_fail_clearly_without(corridor_run):
    cfg = config.load(corridor_run / "config.yaml")
    settings = AlignSettings.from_config(cfg)
    assert settings.planar_prior
    audit = json.loads((corridor_run / "results/sfm/s01/audit.json").read_text())
    assert audit["registered_keyframe_fraction"] >= 0.75
    assert audit["error_2d"]["median_m"] <= 0.15
    rec = pycolmap.Reconstruction(corridor_run / "results/sfm/s01/sparse")
    locations = read_locations(corridor_run / "data/raw/reference/locations.txt")
    keyframes = pd.read_parquet(corridor_run / "results/sfm/s01/keyframes.parquet")
    with pytest.raises(AlignmentError, match=r"stand in a line.*align\.planar_prior: true"):
        align_model(rec, locations, keyframes, "s01", replace(settings, planar_prior=False))
