"""The map step's fallback: judging a model by the alignment, and when a global model replaces it."""

import numpy as np
import pandas as pd
import pycolmap
from visrssi.testing.sfm_toy import (ALIGN_SETTINGS, FOUR, SURVEY, TRACK, TWO_PARTS, write_keyframes,
                                     write_locations, write_model)

from visrssi.sfm.align import read_locations
from visrssi.sfm.mapping import (better_aligned, judge, longest_gap_s, second_mapper_reason, unplaced_reason,
                                 with_global_fallback)

MAX_GAP_S = 5


def judged(tmp_path, references, **model):
    rec = pycolmap.Reconstruction(write_model(tmp_path / "sparse", references, **model))
    locations = read_locations(write_locations(tmp_path / "locations.txt", SURVEY))
    return judge("incremental", rec, locations, pd.read_parquet(write_keyframes(tmp_path / "k.parquet")), "s01",
                 ALIGN_SETTINGS)


def test_a_model_in_two_parts_is_judged_by_its_aligned_keyframes_parts_and_agreeing_references(tmp_path):
    verdict = judged(tmp_path, sorted(SURVEY), **TWO_PARTS)
    assert (verdict["aligned_keyframes"], verdict["parts"], verdict["inliers"]) == (12, 2, 6)


def test_a_model_that_does_not_align_aligns_no_keyframe(tmp_path):
    verdict = judged(tmp_path, FOUR[:2])
    assert verdict["aligned_keyframes"] == 0 and "only 2 reference images" in verdict["error"]
    assert judge("global", None, {}, pd.DataFrame(), "s01", ALIGN_SETTINGS)["aligned_keyframes"] == 0


def test_a_global_model_replaces_the_incremental_one_only_with_more_references_agreeing():
    incremental = {"aligned_keyframes": 110, "parts": 1, "inliers": 5}
    # default twin s04: all keyframes, 7 references agree
    assert better_aligned({"aligned_keyframes": 150, "parts": 1, "inliers": 7}, incremental)
    # default twin s03: more keyframes, but a bent model that fewer references agree with
    assert not better_aligned({"aligned_keyframes": 146, "parts": 1, "inliers": 4}, incremental)
    assert not better_aligned({"aligned_keyframes": 100, "parts": 1, "inliers": 8}, incremental)
    assert not better_aligned({"aligned_keyframes": 150, "parts": 1, "inliers": 5}, incremental)
    assert better_aligned({"aligned_keyframes": 60, "parts": 1, "inliers": 6},
                          {"aligned_keyframes": 60, "parts": 2, "inliers": 6})
    assert better_aligned(incremental, {"aligned_keyframes": 0, "error": "does not align"})


def toy_models(folder, references, **model):
    return {0: pycolmap.Reconstruction(write_model(folder, references, **model))}


def fallback(tmp_path, incremental, map_globally):
    locations = read_locations(write_locations(tmp_path / "locations.txt", SURVEY))
    keyframes = pd.read_parquet(write_keyframes(tmp_path / "k.parquet"))
    return with_global_fallback(incremental, map_globally, locations, keyframes, "s01", ALIGN_SETTINGS,
                                lambda verdict: second_mapper_reason(verdict, 12, MAX_GAP_S))


def test_an_incremental_model_that_aligns_whole_is_kept_without_mapping_globally(tmp_path):
    def map_globally():
        raise AssertionError("global mapping ran")
    mapper, _, verdicts = fallback(tmp_path, toy_models(tmp_path / "inc", sorted(SURVEY)), map_globally)
    assert mapper == "incremental" and len(verdicts) == 1 and verdicts[0]["second_mapper"] is None


def test_a_model_that_lacks_a_few_keyframes_is_kept_without_a_second_mapper(tmp_path):
    # The last 2 of 12 keyframes are missing: a 2-s stretch that the poses step bridges.
    def map_globally():
        raise AssertionError("global mapping ran")
    mapper, _, verdicts = fallback(tmp_path, toy_models(tmp_path / "inc", sorted(SURVEY), track_world=TRACK[:10]),
                                   map_globally)
    assert mapper == "incremental" and len(verdicts) == 1
    assert (verdicts[0]["aligned_keyframes"], verdicts[0]["longest_gap_s"], verdicts[0]["second_mapper"]) == (10, 2, None)


def test_a_missing_stretch_longer_than_the_poses_gap_maps_globally_and_says_why(tmp_path):
    ran = []
    def map_globally():
        ran.append(True)
        return toy_models(tmp_path / "global", sorted(SURVEY))
    _, _, verdicts = fallback(tmp_path, toy_models(tmp_path / "inc", sorted(SURVEY), track_world=TRACK[:6]),
                              map_globally)
    assert ran and [v["aligned_keyframes"] for v in verdicts] == [6, 12]
    assert "6.0 s missing, longer than poses.max_gap_s=5" in verdicts[0]["second_mapper"]


def test_the_longest_gap_is_what_interpolation_or_the_session_ends_would_have_to_bridge():
    t = np.arange(10.0)
    assert longest_gap_s(t, np.ones(10, bool)) == 0
    assert longest_gap_s(t, np.zeros(10, bool)) == np.inf
    # keyframes 3-5 missing: bridged from 2 to 6; the first one missing: 1 s from the start
    assert longest_gap_s(t, np.array([0, 1, 1, 0, 0, 0, 1, 1, 1, 1], bool)) == 4
    assert longest_gap_s(t, np.array([1, 1, 1, 1, 1, 1, 1, 0, 0, 0], bool)) == 3


def test_a_global_model_in_one_piece_replaces_an_incremental_one_in_two_parts(tmp_path):
    incremental = toy_models(tmp_path / "inc", sorted(SURVEY), **TWO_PARTS)
    whole = toy_models(tmp_path / "global", sorted(SURVEY))
    mapper, models, verdicts = fallback(tmp_path, incremental, lambda: whole)
    assert mapper == "global" and models is whole
    # As many references agree with either; the one rigid model wins over the one with a joint.
    assert [(v["mapper"], v["parts"], v["inliers"]) for v in verdicts] == [("incremental", 2, 6), ("global", 1, 6)]


def test_a_chunk_is_mapped_globally_only_where_its_references_cannot_place_it(tmp_path):
    # A chunk missing a stretch longer than the poses step bridges stays incremental (the merge
    # registers the stretch afresh); one that holds too few references to align maps globally too.
    locations = read_locations(write_locations(tmp_path / "locations.txt", SURVEY))
    keyframes = pd.read_parquet(write_keyframes(tmp_path / "k.parquet"))
    ran = []

    def map_globally():
        ran.append(True)
        return toy_models(tmp_path / f"global{len(ran)}", sorted(SURVEY))

    short = toy_models(tmp_path / "short", sorted(SURVEY), track_world=TRACK[:6])
    mapper, models, verdicts = with_global_fallback(short, map_globally, locations, keyframes, "s01", ALIGN_SETTINGS,
                                                    unplaced_reason)
    assert (mapper, models, ran, verdicts[0]["second_mapper"]) == ("incremental", short, [], None)
    unplaced = toy_models(tmp_path / "unplaced", FOUR[:2])
    mapper, _, verdicts = with_global_fallback(unplaced, map_globally, locations, keyframes, "s01", ALIGN_SETTINGS,
                                               unplaced_reason)
    assert mapper == "global" and ran == [True] and "only 2 reference images" in verdicts[0]["second_mapper"]
