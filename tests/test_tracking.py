"""The map-aware tracker: particles never cross a wall nor outrun the platform, and it is causal."""

import json

import numpy as np
import pandas as pd

from visrssi.testing.models_toy import write_toy_dataset
from visrssi.core import config
from visrssi.locate.live import LiveLocator
from visrssi.locate.model import LocatingModel
from visrssi.models.catalogue import MODEL_FILES
from visrssi.models.job import ModelJob
from visrssi.models.run import main
from visrssi.models.tracking import Tracker, crosses_wall, track, wall_segments
from visrssi.models.settings import TrackSettings

SETTINGS = TrackSettings.from_config(config.validate({}))
WALL_AT_X5 = wall_segments([[[5.0, -100.0], [5.0, 100.0]]])


def test_a_move_across_a_wall_is_detected_and_one_beside_it_is_not():
    start = np.array([[4.0, 0.0], [4.0, 0.0], [6.0, 1.0]])
    end = np.array([[6.0, 0.0], [4.9, 3.0], [7.0, 2.0]])
    assert crosses_wall(start, end, WALL_AT_X5).tolist() == [True, False, False]


def test_no_particle_passes_a_wall_even_when_every_estimate_lies_behind_it():
    tracker = Tracker(SETTINGS, WALL_AT_X5, measurement_sd_m=np.array([0.05, 0.05]), seed=0)
    tracker.update(0, [4.0, 0.0])
    for second in range(1, 30):
        filtered = tracker.update(second * 10**9, [8.0, 0.0])
        assert (tracker.particles[:, 0] < 5.0).all() and filtered[0] < 5.0
    assert filtered[0] > 4.5  # it moved as far towards the estimates as the wall lets it


def test_the_track_never_moves_faster_than_the_platforms_top_speed():
    tracker = Tracker(SETTINGS, wall_segments([]), measurement_sd_m=np.array([0.05, 0.05]), seed=0)
    tracker.update(0, [0.0, 0.0])
    start_max = tracker.particles[:, 0].max()
    for second in range(1, 6):
        filtered = tracker.update(second * 10**9, [50.0, 0.0])
        assert filtered[0] <= start_max + second * SETTINGS.max_speed_m_s + 1e-9
    assert filtered[0] > 3.0  # it does follow, at close to the top speed


def test_tracking_is_causal_and_seeded():
    rng = np.random.default_rng(1)
    keys = pd.DataFrame({"session": "s01", "beacon": "b1", "t": np.arange(40) * 10**9, "segment": 0})
    estimates = np.cumsum(rng.normal(0, 0.3, (40, 2)), axis=0)
    changed = estimates.copy()
    changed[25:] += 5.0
    sd = np.array([0.5, 0.5])
    first, again, other = (track(keys, e, SETTINGS, WALL_AT_X5, sd) for e in (estimates, estimates, changed))
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(first[:25], other[:25])
    assert not np.allclose(first[25:], other[25:])


def test_tracks_of_different_beacons_are_filtered_apart_in_time_order():
    keys = pd.DataFrame({"session": "s01", "beacon": ["b2", "b1", "b2", "b1"], "t": [10**9, 0, 0, 10**9],
                         "segment": 0})
    estimates = np.array([[0.2, 0.0], [10.0, 10.0], [0.0, 0.0], [10.2, 10.0]])
    out = track(keys, estimates, SETTINGS, wall_segments([]), np.array([0.3, 0.3]))
    assert np.linalg.norm(out - estimates, axis=1).max() < 1.0  # mixed up, b1 could not reach (10, 10)


def test_a_model_trained_with_tracking_on_gives_the_locator_a_tracker_that_knows_the_walls(tmp_path):
    dataset = write_toy_dataset(tmp_path, segments=4, seconds=40)
    site = json.loads(dataset["site"].read_text())
    site["floor_plan"] = {"walls": [[[5.0, -100.0], [5.0, 100.0]]], "obstacles": []}
    dataset["site"].write_text(json.dumps(site))
    folders = {}
    for enabled in (False, True):
        settings = config.validate({"track": {"enabled": enabled}})
        folder = folders[enabled] = tmp_path / str(enabled)
        metrics = main(ModelJob.from_config(settings, "knn"), dataset,
                       {key: folder / file for key, file in MODEL_FILES.items()})
        assert metrics["tracked"]["val"]["mean_m"] > 0
    assert LocatingModel(folders[False]).tracker(seed=0) is None
    tracker = LocatingModel(folders[True]).tracker(seed=0)
    np.testing.assert_array_equal(tracker.walls, WALL_AT_X5)
    np.testing.assert_allclose(tracker.sd, metrics["tracked"]["measurement_sd_m"], atol=1e-4)
    assert tracker.settings == TrackSettings.from_config(settings)
    # The live locator filters each beacon's positions as they come exactly as the offline track does.
    locator = LiveLocator.__new__(LiveLocator)
    locator.model, locator.trackers = LocatingModel(folders[True]), {}
    t = np.arange(12) * 10**9
    estimates = np.column_stack([np.linspace(2.0, 9.0, 12), np.zeros(12)])
    live = np.vstack([locator._tracked(["b1"] * 4, t[i:i + 4], estimates[i:i + 4]) for i in range(0, 12, 4)])
    keys = pd.DataFrame({"session": "s", "beacon": "b1", "t": t, "segment": 0})
    np.testing.assert_allclose(live, track(keys, estimates, tracker.settings, tracker.walls, tracker.sd))
