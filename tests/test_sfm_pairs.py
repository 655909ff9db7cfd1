"""The pair list: references matched with the keyframes most like them, loop closures outside the
sequential overlap, and the old every-keyframe pairs where the session is short."""

from dataclasses import replace

import numpy as np
import pandas as pd

from visrssi.core import config
from visrssi.sfm.matching import image_pairs, keyframe_names
from visrssi.sfm.settings import MatchSettings

REFS = ["reference/images/r1.jpg", "reference/images/r2.jpg"]
SETTINGS = replace(MatchSettings.from_config(config.validate({})), overlap=3, reference_pairs=2, loop_pairs=1,
                   others="interpolate")


def keyframes(count: int) -> pd.DataFrame:
    # Listed out of time order: the pairs follow time, not the table.
    order = np.arange(count)[::-1]
    return pd.DataFrame({"image": [f"images/{i:06d}.jpg" for i in order], "t": order * 10**9,
                         "usable": True, "keyframe": True})


def test_references_and_loops_follow_the_ranking():
    table = keyframes(12)
    names = keyframe_names(table, "s01")
    assert names[0].endswith("000000.jpg") and names[-1].endswith("000011.jpg")
    similar = {name: [] for name in names}
    # r1 looks most like keyframes 7 and 2 (and a reference, which is passed over); keyframe 0 like
    # 1 (inside the overlap, passed over), then 9 and 10.
    similar |= {REFS[0]: [REFS[1], names[7], names[2], names[5]], REFS[1]: [names[4], names[5]],
                names[0]: [names[1], names[9], names[10]], names[9]: [names[0]]}
    pairs = image_pairs(table, "s01", REFS, SETTINGS, similar)
    assert [(a, b) for a, b in pairs if a == REFS[0] and b in names] == [(REFS[0], names[2]), (REFS[0], names[7])]
    loops = [(a, b) for a, b in pairs if a in names and b in names and names.index(b) - names.index(a) > 3]
    assert loops == [(names[0], names[9])]
    assert len(pairs) == len(set(pairs))


def test_a_short_session_matches_each_reference_with_every_keyframe():
    table = keyframes(2)
    names = keyframe_names(table, "s01")
    pairs = image_pairs(table, "s01", REFS, replace(SETTINGS, loop_pairs=0), {})
    assert [(a, b) for a, b in pairs if a == REFS[1]] == [(REFS[1], names[0]), (REFS[1], names[1])]
