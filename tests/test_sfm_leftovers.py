"""Keyframes a model lacks are registered into it, against the tiny twin's real database and model."""

import shutil

import numpy as np
import pandas as pd
import pycolmap
import pytest

from visrssi.core import config
from visrssi.sfm import mapping
from visrssi.sfm.names import database_images, in_database, is_reference
from visrssi.sfm.settings import MapSettings


@pytest.mark.e2e
def test_keyframes_taken_out_of_a_model_register_back_where_they_were(tiny_run, tmp_path):
    sfm = tiny_run.path("results/sfm/s01")
    database = shutil.copyfile(sfm / "database.db", tmp_path / "database.db")
    keyframes = pd.read_parquet(sfm / "keyframes.parquet")
    keyframe_names = [in_database("s01", i) for i in keyframes.loc[keyframes["keyframe"], "image"]]
    names = keyframe_names + [n for n in database_images(database) if is_reference(n)]
    before = pycolmap.Reconstruction(sfm / "sparse")
    centre = {before.image(i).name: before.image(i).projection_center() for i in before.reg_image_ids()}
    taken = keyframe_names[20:23]
    rec = pycolmap.Reconstruction(before)
    for name in taken:
        rec.deregister_frame(rec.find_image_with_name(name).frame_id)
    completed, report = mapping.register_leftovers(rec, database, tiny_run.path("data/raw"), tmp_path / "work",
                                                   MapSettings.from_config(config.load(tiny_run.path("config.yaml"))),
                                                   1, names, keyframe_names)
    assert (report["missing"], report["registered"]) == (3, 3)
    # Back within 5 % of the distance between neighbouring keyframes; the rest held where they were.
    step = np.median([np.linalg.norm(centre[a] - centre[b]) for a, b in zip(keyframe_names, keyframe_names[1:])
                      if a in centre and b in centre])
    for name in taken:
        assert np.linalg.norm(completed.find_image_with_name(name).projection_center() - centre[name]) < 0.05 * step
    kept = keyframe_names[0]
    np.testing.assert_allclose(completed.find_image_with_name(kept).projection_center(), centre[kept], atol=1e-9)


def test_a_complete_model_is_left_as_it_is(tmp_path):
    rec = pycolmap.Reconstruction()
    assert mapping.register_leftovers(rec, tmp_path / "none.db", tmp_path, tmp_path, None, 1, [], [])[1] == {
        "missing": 0, "registered": 0, "seconds": 0.0}
