"""The twin's world description and the robot's walk through it."""

from dataclasses import replace

import numpy as np
import pytest

from visrssi.core import config
from visrssi.twin.settings import TwinSessionSettings
from visrssi.twin.trajectory import RoutePlan, coverage, explore, patrol_waypoints, walk
from visrssi.twin.world import WorldError, load_world

ROBOT = TwinSessionSettings.from_config(config.load()).robot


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


PATROL = replace(ROBOT, walk="patrol")


@pytest.fixture(scope="module")
def plan(world):
    return RoutePlan(world, ROBOT.radius_m + ROBOT.clearance_m)


@pytest.fixture(scope="module", params=["explore", "patrol"])
def long_walk(world, plan, request):
    return walk(world, 1800.0, replace(ROBOT, walk=request.param), np.random.default_rng(3), 7, plan)


def test_trajectory_never_enters_an_obstacle(world, long_walk):
    points = np.column_stack([long_walk.x, long_walk.y])
    assert world.clearance(points).min() >= ROBOT.radius_m
    # The clearance itself: zero inside a box, the gap to a known wall outside.
    assert world.clearance(np.array([[2.0, 1.7]]))[0] == 0.0  # on desk-1
    assert world.clearance(np.array([[3.0, 0.5]]))[0] == pytest.approx(0.5)


def test_trajectory_moves_like_the_robot(long_walk):
    assert long_walk.speed.max() <= ROBOT.speed_max_m_s + 1e-9
    assert np.degrees(np.abs(long_walk.yaw_rate)).max() <= ROBOT.max_turn_rate_deg_s + 1e-6
    moving = long_walk.speed[long_walk.speed > 0.05]
    assert 0.25 <= moving.mean() <= 0.5
    # Positions follow from speed and heading: no teleporting.
    step = np.hypot(np.diff(long_walk.x), np.diff(long_walk.y))
    assert step.max() <= ROBOT.speed_max_m_s * 0.1 + 1e-9


def test_thirty_minutes_of_exploring_cover_most_of_the_floor(world, plan):
    exploring = explore(world, 1800.0, ROBOT, np.random.default_rng(3), plan)
    assert coverage(world, exploring) >= 0.8


def test_patrol_repeats_its_stops_and_pauses_there(world, plan):
    settings = PATROL.patrol
    stops = patrol_waypoints(plan, settings.waypoints, settings.jitter_m, np.random.default_rng([7, 0x9A7]))
    patrol = walk(world, 1800.0, PATROL, np.random.default_rng(3), 7, plan)
    points = np.column_stack([patrol.x, patrol.y])
    # Arrival means within 0.25 m of a node near the jittered stop.
    near = np.linalg.norm(points[:, None] - stops[None], axis=2) < settings.jitter_m * np.sqrt(2) + 0.5
    visits = (np.diff(near.astype(int), axis=0) == 1).sum(axis=0)
    assert np.all(visits >= 3), f"visits per stop: {visits}"
    # The stops lie in different parts of the floor, and the robot covers less of it than exploring.
    assert np.linalg.norm(stops[:, None] - stops[None], axis=2)[np.triu_indices(len(stops), 1)].min() >= 1.5
    assert coverage(world, patrol) < coverage(world, explore(world, 1800.0, ROBOT, np.random.default_rng(3), plan))
    # Pauses: the robot stands still at stops far longer than without them (pivots also stand still).
    unpaused = walk(world, 1800.0, replace(PATROL, patrol=replace(settings, pause_prob=0.0)), np.random.default_rng(3),
                    7, plan)
    assert np.mean(patrol.speed == 0.0) >= np.mean(unpaused.speed == 0.0) + 0.02


def test_patrol_stops_are_fixed_per_site_and_the_walk_per_seed(world, plan):
    first, again = (walk(world, 300.0, PATROL, np.random.default_rng(5), 7, plan) for _ in range(2))
    assert np.array_equal(first.x, again.x) and np.array_equal(first.yaw, again.yaw)
    other_session = walk(world, 300.0, PATROL, np.random.default_rng(6), 7, plan)
    assert not np.array_equal(first.x, other_session.x)
    settings = PATROL.patrol
    stops = [patrol_waypoints(plan, settings.waypoints, settings.jitter_m, np.random.default_rng([s, 0x9A7]))
             for s in (7, 7, 8)]
    assert np.array_equal(stops[0], stops[1]) and not np.array_equal(stops[0], stops[2])


def test_too_many_patrol_stops_name_the_setting(plan):
    with pytest.raises(ValueError, match="twin.robot.patrol.waypoints"):
        patrol_waypoints(plan, 100000, 0.3, np.random.default_rng(0))
