"""Sessions in a changed site (twin.changes): a gateway moved or off, a box added."""

import json

import numpy as np
import pytest

from visrssi.core import config
from visrssi.twin import changes, radio, writer
from visrssi.twin.settings import TwinSessionSettings
from visrssi.twin.world import check_changes, load_world


def session_settings(changes_block, duration_s=20.0):
    cfg = config.load(overrides={"twin": {"render": False, "duration_s": duration_s, "seed": 3,
                                          "changes": changes_block}})
    return writer.TwinSessionSettings.from_config(cfg)


MOVE = {"session": "s03", "kind": "move_gateway", "gateway": "gw2", "by_m": [3.0, 0.0]}


def test_a_move_applies_to_its_session_only_and_site_json_keeps_the_survey():
    settings = session_settings([MOVE])
    moved, other = writer.Twin(settings, "s03"), writer.Twin(settings, "s02")
    surveyed = writer.Twin(settings)
    assert moved.world.gateways[1].position[:2].tolist() == [9.5, 0.05]
    assert other.world.gateways[1].position[:2].tolist() == [6.5, 0.05]
    assert surveyed.site_json()["gateways"][1]["position"][:2] == [6.5, 0.05]
    truth = moved.changes_truth()
    assert truth == [{"session": "s03", "kind": "move_gateway", "gateway": "gw2", "from": [6.5, 0.05, 2.45],
                      "to": [9.5, 0.05, 2.45], "moved_m": 3.0}]
    # the radio follows: the moved gateway's walls are computed from where it now hangs
    assert not np.allclose(moved.radio.wall_loss[1], other.radio.wall_loss[1])
    assert np.allclose(moved.radio.wall_loss[0], other.radio.wall_loss[0])
    assert np.allclose(moved.radio.p1m, other.radio.p1m)


def test_a_moved_gateway_keeps_the_share_of_its_shadowing_that_its_move_allows():
    decorrelation = 3.0
    settings = session_settings([MOVE, {**MOVE, "session": "s04"}, {**MOVE, "session": "s05", "by_m": [1.0, 0.0]}])
    surveyed, far, again, near = (writer.Twin(settings, s).radio.shadow for s in ("s02", "s03", "s04", "s05"))
    assert np.array_equal(far[[0, 2, 3, 4]], surveyed[[0, 2, 3, 4]])  # the other gateways keep theirs
    assert np.array_equal(far, again)  # the same move, the same field
    for field, moved_m in ((far, 3.0), (near, 1.0)):
        kept = np.corrcoef(field[1].ravel(), surveyed[1].ravel())[0, 1]
        assert kept == pytest.approx(np.exp(-moved_m / decorrelation), abs=0.1)
        assert field[1].std() == pytest.approx(surveyed[1].std(), rel=0.25)


def test_a_gateway_switched_off_uploads_nothing_that_session(tmp_path):
    settings = session_settings([{"session": "s01", "kind": "gateway_off", "gateway": "gw4"}])
    plan = writer.plan_session(writer.Twin(settings, "s01"), "s01")
    assert 3 not in set(plan.uploads.gateway) and 3 not in set(plan.receptions.gateway)
    assert {0, 1, 2, 4} <= set(plan.receptions.gateway)
    writer.write_session(settings, "s01", tmp_path)
    recorded = json.loads((tmp_path / "truth" / "changes" / "s01.json").read_text())
    assert recorded["changes"] == [{"session": "s01", "kind": "gateway_off", "gateway": "gw4"}]


def test_a_box_added_attenuates_the_rays_through_it_by_its_wall_class():
    door = {"name": "door", "min": [7.0, 0.0], "max": [7.1, 5.0], "z": [0, 2.1], "material": "plaster"}
    spec = load_world("office-160m2").spec
    world = load_world("office-160m2", changes=[{"session": "s01", "kind": "add_box", "box": door}])
    settings = TwinSessionSettings.from_config(config.validate({})).radio
    before = radio.wall_loss_maps(load_world("office-160m2"), settings)
    after = radio.wall_loss_maps(world, settings)
    # gw2 stands at x 6.5 on the south wall: the floor just east of the new partition is 3.4 dB quieter
    east = (slice(75, 80), slice(5, 30))
    assert np.allclose(after[1][east] - before[1][east], 3.4)
    assert len(world.boxes) == len(spec["boxes"]) + 1


@pytest.mark.parametrize("change, message", [
    ({**MOVE, "gateway": "gw9"}, "no gateway 'gw9'"),
    ({**MOVE, "by_m": [0.0, -3.0]}, "outside the"),
    ({"session": "s01", "kind": "add_box", "box": {"name": "x"}}, "box needs"),
])
def test_a_change_that_does_not_fit_the_world_names_the_entry(change, message):
    with pytest.raises(changes.ChangeError, match=message):
        changes.apply(load_world("office-160m2").spec, [change])


def test_the_schema_rejects_an_unknown_kind():
    with pytest.raises(config.ConfigError):
        config.validate({"twin": {"changes": [{"session": "s01", "kind": "flood"}]}})


def test_changes_for_a_recorded_build_or_a_missing_session_are_refused():
    twin = config.validate({"twin": {"changes": [MOVE]}})["twin"]
    with pytest.raises(changes.ChangeError, match="only a twin build applies .source: recorded"):
        check_changes("recorded", twin, ["s01"])
    with pytest.raises(changes.ChangeError, match="names session 's03'.*its sessions: s01, s02.*raise twin.sessions"):
        check_changes("twin", twin, ["s01", "s02"])
    check_changes("twin", twin, ["s01", "s02", "s03"])
