"""The planar motion prior: references in a line (a corridor) align through the floor plane of the
camera centres, and fail with an error that says what is missing without it."""

from dataclasses import replace

import numpy as np
import pytest

from visrssi.sfm import align
from visrssi.sfm.align import AlignmentError
from visrssi.testing.sfm_toy import ALIGN_SETTINGS, aligned_centres, write_keyframes, write_locations, write_model

# Three references along a corridor wall (one line, one height), and a walk that turns a corner.
IN_LINE = {"r1.jpg": [1.0, 1.0, 1.2], "r2.jpg": [5.0, 1.0, 1.2], "r3.jpg": [9.0, 1.0, 1.2]}
CORNER = np.array([[1.0 + 0.4 * i, 3.0, 1.2] for i in range(6)] + [[3.0, 3.4 + 0.4 * i, 1.2] for i in range(6)])
STRAIGHT = np.array([[1.0 + 0.4 * i, 3.0, 1.2] for i in range(12)])
PRIOR = ALIGN_SETTINGS
NO_PRIOR = replace(ALIGN_SETTINGS, planar_prior=False)


def run_align(tmp_path, track, settings, survey=IN_LINE):
    sparse = write_model(tmp_path / "sparse", list(survey), survey=survey, track_world=track, level=True)
    return align.main(sparse_dir=sparse, locations_path=write_locations(tmp_path / "locations.txt", survey),
                      keyframes_path=write_keyframes(tmp_path / "k.parquet"), session="s01",
                      aligned_dir=tmp_path / "aligned", report_path=tmp_path / "align.json", settings=settings)


def test_references_in_a_line_align_through_the_floor_plane_with_the_prior(tmp_path):
    report = run_align(tmp_path, CORNER, PRIOR)
    assert report["scale"] == pytest.approx(2.0, rel=1e-6)
    assert report["rmse_m"] < 1e-6 and report["kept_keyframe_fraction"] == 1.0
    centres = aligned_centres(tmp_path)
    np.testing.assert_allclose(np.array([centres[i] for i in range(len(CORNER))]), CORNER, atol=1e-6)


def test_two_references_are_enough_with_the_prior(tmp_path):
    two = {name: IN_LINE[name] for name in ("r1.jpg", "r3.jpg")}
    report = run_align(tmp_path, CORNER, replace(PRIOR, min_common_images=2), survey=two)
    assert report["rmse_m"] < 1e-6
    centres = aligned_centres(tmp_path)
    np.testing.assert_allclose(np.array([centres[i] for i in range(len(CORNER))]), CORNER, atol=1e-6)


def test_references_in_a_line_without_the_prior_say_so_instead_of_blaming_locations(tmp_path):
    expected = (r"session s01: the 3 registered reference images .*stand in a line.*survey a reference image away "
                r"from that line.*align\.planar_prior: true")
    with pytest.raises(AlignmentError, match=expected) as error:
        run_align(tmp_path, CORNER, NO_PRIOR)
    assert "locations.txt" not in str(error.value)


def test_the_prior_needs_a_track_that_turns(tmp_path):
    with pytest.raises(AlignmentError, match=r"stand in a line.*planar prior cannot fix it: the 12 registered camera "
                                             r"centres lie in a line"):
        run_align(tmp_path, STRAIGHT, PRIOR)
