"""The twin's world description and the robot's walk through it."""

import numpy as np
import pytest

from visrssi import config

from visrssi.twin.trajectory import FloorPlan, coverage, explore
from visrssi.twin.world import WorldError, load_world

ROBOT = config.load()["twin"]["robot"]


@pytest.fixture(scope="module")
def world():
    return load_world("office-160m2")


def test_default_world_matches_the_original_site(world):
    assert (world.width, world.depth, world.height) == (16.0, 10.0, 3.0)
    assert len(world.gateways) == 5
    for gw in world.gateways:
        near_wall = min(gw.position[0], world.width - gw.position[0], gw.position[1], world.depth - gw.position[1])
        assert near_wall < 0.1 and 2.3 <= gw.position[2] <= 2.7
    assert len(world.statics) == 7 and len(world.targets) == 3
    assert len({b.advertising_interval_ms for b in world.targets}) == 3
    assert len(world.reference_poses) >= 5
    classes = set(world.wall_class_index())
    assert {1, 2} <= classes  # light partitions and heavy walls both present
    plain = [m for m in world.materials.values() if m.get("shapes_per_m2", 0) < 1 and m.get("noise", 1) < 0.05]
    assert plain, "some surfaces must be low-texture"


def test_overrides_replace_parts_of_the_world():
    moved = load_world("office-160m2", {"interference": {"radius_m": 1.0}, "camera_height_m": 1.0})
    assert moved.interference_radius == 1.0 and moved.camera_height == 1.0
    assert len(moved.gateways) == 5


def test_inconsistent_world_names_the_entry(world):
    spec = dict(world.spec)
    spec["boxes"] = spec["boxes"] + [{"name": "odd-box", "min": [1, 1], "max": [2, 2], "z": [0, 1],
                                      "material": "unobtainium"}]
    from visrssi.twin.world import World

    with pytest.raises(WorldError, match="odd-box"):
        World(spec, "test")
    with pytest.raises(WorldError, match="no such world"):
        load_world("no-such-office")


def test_wall_crossings_count_the_partition_between_rooms(world):
    # From the open area into the meeting room the ray crosses the meeting room's south partition.
    crossed = world.wall_crossings(np.array([[2.0, 5.0]]), np.array([[2.0, 8.0]]))[0]
    names = {world.boxes[i].name for i in np.nonzero(crossed)[0]}
    assert "meeting-south" in names and "pillar-1" not in names


@pytest.fixture(scope="module")
def long_walk(world):
    return explore(world, 1800.0, ROBOT, np.random.default_rng(3), FloorPlan(world, 0.45))


def test_trajectory_never_enters_an_obstacle(world, long_walk):
    points = np.column_stack([long_walk.x, long_walk.y])
    assert world.clearance(points).min() >= ROBOT["radius_m"]
    # The clearance itself: zero inside a box, the gap to a known wall outside.
    assert world.clearance(np.array([[2.0, 1.7]]))[0] == 0.0  # on desk-1
    assert world.clearance(np.array([[3.0, 0.5]]))[0] == pytest.approx(0.5)


def test_trajectory_moves_like_the_robot(long_walk):
    assert long_walk.speed.max() <= ROBOT["speed_max_m_s"] + 1e-9
    assert np.degrees(np.abs(long_walk.yaw_rate)).max() <= ROBOT["max_turn_rate_deg_s"] + 1e-6
    moving = long_walk.speed[long_walk.speed > 0.05]
    assert 0.25 <= moving.mean() <= 0.5
    # Positions follow from speed and heading: no teleporting.
    step = np.hypot(np.diff(long_walk.x), np.diff(long_walk.y))
    assert step.max() <= ROBOT["speed_max_m_s"] * 0.1 + 1e-9


def test_thirty_minutes_cover_most_of_the_floor(world, long_walk):
    assert coverage(world, long_walk) >= 0.8
