"""site.json: the optional floor plan, as the twin writes it and as users supply it."""

import json
import re

import pytest

from visrssi.contract.site import SiteError, load_site
from visrssi.twin.world import load_world

GATEWAY = {"mac": "AC:23:3F:C0:01:EA", "name": "gw1"}


def write_site(tmp_path, **extra):
    path = tmp_path / "site.json"
    path.write_text(json.dumps({"site": "flat", "gateways": [GATEWAY], **extra}))
    return path


def test_a_site_without_a_floor_plan_has_none(tmp_path):
    assert load_site(write_site(tmp_path)).floor_plan is None


def test_a_supplied_floor_plan_reads_back_as_written(tmp_path):
    plan = {"walls": [[[0, 0], [8.1, 0], [8.1, 7], [0, 0]]], "obstacles": [[1, 1, 2, 1.5]]}
    site = load_site(write_site(tmp_path, floor_plan=plan))
    assert site.floor_plan.walls == (((0.0, 0.0), (8.1, 0.0), (8.1, 7.0), (0.0, 0.0)),)
    assert site.floor_plan.obstacles == ((1.0, 1.0, 2.0, 1.5),)
    assert site.floor_plan.as_json() == {"walls": [[[0.0, 0.0], [8.1, 0.0], [8.1, 7.0], [0.0, 0.0]]],
                                         "obstacles": [[1.0, 1.0, 2.0, 1.5]]}


@pytest.mark.parametrize("plan, names", [
    ({"walls": [[[0, 0]]]}, "floor_plan.walls[0]"),
    ({"walls": [[[0, 0], [1, "a"]]]}, "floor_plan.walls[0]"),
    ({"obstacles": [[2, 0, 1, 1]]}, "floor_plan.obstacles[0]"),
    ([], "'floor_plan' must be an object"),
])
def test_a_broken_floor_plan_names_the_file_and_the_key(tmp_path, plan, names):
    path = write_site(tmp_path, floor_plan=plan)
    with pytest.raises(SiteError, match=re.escape(names)) as err:
        load_site(path)
    assert str(path) in str(err.value)


def test_the_twin_world_gives_its_outline_and_every_box():
    world = load_world("office-160m2")
    plan = world.floor_plan()
    assert plan.walls[0][0] == plan.walls[0][-1] == (0.0, 0.0)
    assert (world.width, world.depth) in plan.walls[0]
    assert len(plan.obstacles) == len(world.boxes)
