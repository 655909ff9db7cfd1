"""The registered keyframes of a session as a track in time: which of them form pieces a robot
could have driven.

A model that grew across a weak joint (a few shared points where the robot faced a plain or a
close wall) can hold two parts at different scales. After alignment the wrong part's camera
centres then jump further between consecutive keyframes than the robot can drive. Linking each
registered keyframe to its next few when the distance between them is drivable splits the track
into pieces at such jumps; a single misplaced keyframe stays a piece of its own, because its
neighbours link past it.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

# A keyframe links to this many registered keyframes after it, so that one misplaced keyframe
# (or a few unregistered ones) between two right ones does not cut the track.
LINK_NEIGHBOURS = 3


def drivable_pieces(t_s: np.ndarray, centres: np.ndarray, max_speed_m_s: float, tolerance_m: float,
                    neighbours: int = LINK_NEIGHBOURS) -> np.ndarray:
    """Piece label of each camera centre (rows sorted by time `t_s`, seconds; `centres` n x 3).

    Two centres at most `neighbours` rows apart are linked when the distance between them is at
    most `max_speed_m_s` times their time apart plus `tolerance_m` (registration noise); the
    pieces are the connected groups, labelled 0, 1, ... in order of their first keyframe.
    """
    t_s, centres = np.asarray(t_s, dtype=float), np.asarray(centres, dtype=float)
    n = len(t_s)
    first, second = [], []
    for k in range(1, neighbours + 1):
        i = np.arange(max(n - k, 0))
        reach = max_speed_m_s * (t_s[i + k] - t_s[i]) + tolerance_m
        drivable = np.linalg.norm(centres[i + k] - centres[i], axis=1) <= reach
        first.append(i[drivable]), second.append(i[drivable] + k)
    first, second = np.concatenate(first), np.concatenate(second)
    links = coo_matrix((np.ones(len(first)), (first, second)), shape=(n, n))
    return connected_components(links, directed=False)[1]


def runs(names: list[str], flags: np.ndarray) -> list[list[str]]:
    """The runs of consecutive rows whose flag is set, as [first name, last name] (for reports)."""
    out = []
    for row, flag in enumerate(flags):
        if flag and row and flags[row - 1]:
            out[-1][1] = names[row]
        elif flag:
            out.append([names[row], names[row]])
    return out
