"""The chunk plan of a long session, made before the DAG from its length and camera rate, and the
DAG it gives: one map job per chunk, merged by the session's map job."""

import json

import pytest

from visrssi.provenance import dag
from visrssi.sfm.chunks import Recording, plan, recorded, twin_recording
from visrssi.sfm.mapping import choose_mapper
from visrssi.sfm.settings import KeyframeSettings, MapSettings
from visrssi.testing.project import REPO_ROOT, defaults


def chunks_of(duration_s, camera_hz=1.0, keyframes=None, **sfm):
    return plan(Recording(duration_s, int(duration_s * camera_hz)), keyframes or defaults(KeyframeSettings),
                defaults(MapSettings, **{"mapper": "chunks", **sfm}))


def test_a_session_that_fits_one_chunk_is_mapped_whole():
    assert chunks_of(150) == [] and chunks_of(300) == []
    assert all(chunks_of(1800, mapper=mapper) == [] for mapper in ("auto", "incremental", "global"))


@pytest.mark.parametrize("duration_s", [301, 900, 1800, 7200])
def test_chunks_cover_the_session_each_bounded_and_overlapping_the_next(duration_s):
    chunks = chunks_of(duration_s)  # 1 keyframe a second: 300 keyframes a chunk, 50 shared
    assert len(chunks) >= 2
    assert chunks[0].start_s == 0 and chunks[-1].end_s == pytest.approx(duration_s, abs=0.01)
    assert all(c.end_s - c.start_s <= 300 + 1e-6 for c in chunks)
    assert all(a.end_s - b.start_s == pytest.approx(50, abs=0.01) for a, b in zip(chunks, chunks[1:]))
    assert len({c.name for c in chunks}) == len(chunks)


def test_the_plan_follows_the_keyframe_rate_not_the_camera_rate():
    # A 5 Hz camera with a keyframe every 2 s picks 0.5 keyframes a second: 900 s hold 450 of them.
    sparse = defaults(KeyframeSettings, interval_s=2.0)
    assert len(chunks_of(900, camera_hz=5.0, keyframes=sparse)) == 2
    # Motion selection may take every image: 4,500 of them.
    motion = defaults(KeyframeSettings, select="motion")
    assert all(c.end_s - c.start_s <= 60 + 1e-6 for c in chunks_of(900, camera_hz=5.0, keyframes=motion))


def test_a_recorded_session_is_planned_from_its_session_json_and_images(tmp_path):
    (tmp_path / "images").mkdir()
    for k in range(901):
        (tmp_path / "images" / f"{k:06d}.jpg").touch()
    meta = {"session": "r1", "start_time": "2026-12-01T10:00:00Z", "end_time": "2026-12-01T10:15:00Z"}
    (tmp_path / "session.json").write_text(json.dumps(meta))
    assert recorded(tmp_path) == Recording(900.0, 901)
    (tmp_path / "session.json").write_text(json.dumps({**meta, "end_time": None}))
    assert recorded(tmp_path) == Recording(0.0, 901)  # still recording: mapped whole
    (tmp_path / "session.json").unlink()
    assert recorded(tmp_path) == Recording(0.0, 901)  # parse names the missing file


def test_the_twin_is_planned_from_its_config():
    assert twin_recording({"duration_s": 900.0, "camera_hz": 5.0}) == Recording(900.0, 4501)


@pytest.mark.parametrize("mapper, keyframes, expected", [
    ("auto", 1000, "incremental"), ("auto", 1001, "global"), ("incremental", 5000, "incremental"),
    ("global", 10, "global"), ("chunks", 200, "incremental")])
def test_a_session_mapped_whole_picks_its_mapper_by_its_keyframes(mapper, keyframes, expected):
    assert choose_mapper(defaults(MapSettings, mapper=mapper, global_above=1000), keyframes) == expected


def test_a_long_sessions_chunks_are_jobs_of_their_own_merged_by_its_map_job(tmp_path):
    long = tmp_path / "long.yaml"
    long.write_text(json.dumps({"twin": {"sessions": 2, "duration_s": 900.0}, "sfm": {"mapper": "chunks"}}))
    with dag.loaded_workflow(REPO_ROOT, configfiles=[REPO_ROOT / "config.yaml", long]) as workflow:
        jobs = list(workflow.dag.jobs)
        chunk_jobs = sorted((j.wildcards_dict["session"], j.wildcards_dict["chunk"])
                            for j in jobs if j.rule.name == "map_chunk")
        merge = next(j for j in jobs if j.rule.name == "map" and j.wildcards_dict["session"] == "s01")
        merge_inputs, merge_spans = {str(f) for f in merge.input}, merge.params.chunks
    planned = chunks_of(900)
    assert len(planned) == 4  # (900 - 50) / (300 - 50) s, rounded up
    assert chunk_jobs == [(s, c.name) for s in ("s01", "s02") for c in planned]
    assert merge_inputs >= {f"results/sfm/s01/chunks/{c.name}" for c in planned}
    assert merge_spans == [[c.name, c.start_s, c.end_s] for c in planned]
