"""`visrssi locate`: a model folder replays its own input chain on payloads, without config.yaml."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import yaml

from visrssi.core import config as pipeline_config
from visrssi.dataset import filters, interpolate, normalize, window
from visrssi.locate.model import LocatingModel
from visrssi.locate.offline import locate, read_metadata, sha256
from visrssi.models.evaluate import euclidean_errors
from visrssi.models.folder import ModelFolderError
from visrssi.models.sequences import build_windows
from visrssi.models.train import predict
from visrssi.parse import parse_session, write_result
from visrssi.parse.settings import ParseSettings
from visrssi.sfm.poses import truth_poses
from visrssi.testing.project import built_copy, run
from visrssi.twin import writer
from visrssi.twin.settings import TwinSessionSettings

# The tiny twin's test segments are shorter than the recurrent models' 15-20 s windows, so no test
# window of theirs has the full history that locate gives; those are compared on s03 below.
SHORT_WINDOW_MODELS = ["knn", "geometric", "mlp"]
KEYS = ["session", "beacon", "t"]


def same_window_errors(model: LocatingModel, located: pd.DataFrame, located_rows: pd.DataFrame,
                       evaluated: pd.DataFrame, evaluated_rows: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """The errors of both on the samples whose input windows are the same, row for row."""
    mine, theirs = model.windows(located_rows), model.windows(evaluated_rows)
    index = {tuple(k): i for i, k in enumerate(mine.keys[KEYS].itertuples(index=False))}
    pairs = [(index[tuple(k)], j) for j, k in enumerate(theirs.keys[KEYS].itertuples(index=False))
             if tuple(k) in index and np.array_equal(mine.features[index[tuple(k)]], theirs.features[j])]
    assert len(pairs) >= 0.5 * len(theirs), f"only {len(pairs)} of {len(theirs)} windows are the same"
    mine_rows, their_rows = map(list, zip(*pairs))
    by_key = located.set_index(KEYS)["error_m"]
    keys = [tuple(k) for k in theirs.keys[KEYS].iloc[their_rows].itertuples(index=False)]
    return by_key.loc[keys].to_numpy(), evaluated["error_m"].to_numpy()[their_rows]


@pytest.mark.e2e
@pytest.mark.parametrize("name", SHORT_WINDOW_MODELS)
def test_locate_gives_the_test_errors_of_evaluation_on_the_same_windows(tiny_run, name):
    """The test split's samples were never trained on; locate sees their whole session, unsplit."""
    folder = tiny_run.path(f"results/models/{name}")
    model = LocatingModel(folder)
    test = pd.read_parquet(tiny_run.path("results/normalized/test.parquet"))
    evaluated = pd.read_parquet(folder / "predictions.parquet")
    for session in test["session"].unique():
        located = locate(folder, tiny_run.path(f"data/raw/sessions/{session}/payloads.jsonl"),
                         poses=tiny_run.path(f"results/poses/{session}.parquet"))
        rows = model.input_rows(pd.read_parquet(tiny_run.path(f"results/readings/{session}.parquet")), session,
                                pd.read_parquet(tiny_run.path(f"results/poses/{session}.parquet"))).table
        # The chain is the pipeline's: the same rows as results/filled/, z-scored with norm.json.
        filled = normalize.apply(pd.read_parquet(tiny_run.path(f"results/filled/{session}.parquet")),
                                 model.recorded.norm)
        pd.testing.assert_frame_equal(rows, filled)
        mine, theirs = same_window_errors(model, located.positions, rows, evaluated[evaluated["session"] == session],
                                          test[test["session"] == session])
        np.testing.assert_allclose(mine, theirs, atol=1e-5)
    if name in ("knn", "geometric"):  # one-step models: every test sample's window is the same
        assert len(mine) == (test["session"] == session).sum()


@pytest.mark.e2e
def test_on_a_session_never_trained_on_locate_matches_the_pipelines_own_chain(tiny_run, tmp_path):
    """A new twin session (s03) through the dataset rules' functions with config.yaml's settings,
    then evaluated, against `visrssi locate` with nothing but the model folder."""
    config = pipeline_config.load(tiny_run.path("config.yaml"), {"twin": {"render": False}})
    raw = tmp_path / "raw"
    writer.write_session(TwinSessionSettings.from_config(config), "s03", raw)
    parsed = parse_session(raw / "sessions/s03/payloads.jsonl", raw / "sessions/s03/session.json",
                           tiny_run.path("data/raw/site.json"), ParseSettings.from_config(config))
    out = {k: tmp_path / f"{k}.parquet" for k in ("readings", "quarantine", "images")}
    write_result(parsed, **out, report=tmp_path / "parse.json")
    truth_poses(raw / "truth/s03.parquet", out["images"]).to_parquet(tmp_path / "poses.parquet", index=False)
    window.main(readings=str(out["readings"]), poses=str(tmp_path / "poses.parquet"),
                site=str(tiny_run.path("data/raw/site.json")), output=str(tmp_path / "windows.parquet"),
                session="s03", settings=window.WindowSettings.from_config(config))
    interpolate.main(windows=str(tmp_path / "windows.parquet"), output=str(tmp_path / "filled.parquet"),
                     report=str(tmp_path / "fill.json"), settings=interpolate.InterpolateSettings.from_config(config))
    norm = json.loads(tiny_run.path("results/normalized/norm.json").read_text())
    table = normalize.apply(pd.read_parquet(tmp_path / "filled.parquet"), norm)

    folder = tiny_run.path("results/models/per_gateway_lstm")
    checkpoint = LocatingModel(folder)
    windows = build_windows(table, config["models"]["per_gateway_lstm"]["window_s"])
    evaluated = euclidean_errors(predict(checkpoint.localiser, windows), windows.labels)

    located = locate(folder, raw / "sessions/s03/payloads.jsonl", poses=tmp_path / "poses.parquet").positions
    assert len(located) == len(windows) > 100
    pd.testing.assert_frame_equal(located[KEYS + ["segment"]], windows.keys.astype(located[KEYS + ["segment"]].dtypes))
    np.testing.assert_allclose(located["error_m"].to_numpy(), evaluated, atol=1e-5)


@pytest.mark.e2e
def test_a_model_folder_from_an_older_config_still_locates_as_it_was_trained(tiny_run, tmp_path):
    """Train knn under other window and gap settings, change config.yaml back: locate follows the folder."""
    root = built_copy(tiny_run, tmp_path / "project")
    current = (root / "config.yaml").read_text()
    older = yaml.safe_load(current)
    older.update({"window": {"seconds": 2, "agg": "max"}, "interpolate": {"max_gap_s": 4}})
    (root / "config.yaml").write_text(yaml.safe_dump(older))
    run(["snakemake", "--cores", "2", "results/models/knn/settings.json"], root)
    (root / "config.yaml").write_text(current)

    folder = root / "results/models/knn"
    recorded = json.loads((folder / "settings.json").read_text())["inputs"]
    assert recorded["window"]["agg"] == "max" and recorded["interpolate"]["max_gap_s"] == 4
    evaluated = pd.read_parquet(folder / "predictions.parquet")
    for session, expected in evaluated.groupby("session"):
        located = locate(folder, root / f"data/raw/sessions/{session}/payloads.jsonl",
                         poses=root / f"results/poses/{session}.parquet").positions.set_index(KEYS)
        np.testing.assert_allclose(located.loc[expected.set_index(KEYS).index, "error_m"].to_numpy(),
                                   expected["error_m"].to_numpy(), atol=1e-5)
        assert (np.diff(np.sort(located.index.get_level_values("t").unique())) == 2_000_000_000).all()


@pytest.mark.e2e
def test_the_command_writes_positions_with_the_model_and_input_hashes(tiny_run, tmp_path):
    payloads = tiny_run.path("data/raw/sessions/s01/payloads.jsonl")
    folder = tiny_run.path("results/models/knn")
    for output in (tmp_path / "positions.parquet", tmp_path / "positions.csv"):
        result = subprocess.run([sys.executable, "-m", "visrssi.cli", "locate", str(folder), str(payloads),
                                 "-o", str(output)], capture_output=True, text=True)
        assert result.returncode == 0, result.stderr
        table = pd.read_parquet(output) if output.suffix == ".parquet" else pd.read_csv(output)
        assert set(table["beacon"]) == set(LocatingModel(folder).site.target_beacons)
        assert {"x_pred", "y_pred"} <= set(table.columns) and "error_m" not in table.columns
        meta = read_metadata(output)
        assert meta["model"] == "knn" and meta["inputs"]["payloads"]["sha256"] == sha256(payloads)
        assert meta["model_files"]["settings.json"] == sha256(folder / "settings.json")


def test_a_folder_without_settings_json_is_refused_by_name(tmp_path):
    (tmp_path / "model.pt").write_bytes(b"")
    with pytest.raises(ModelFolderError, match=r"settings\.json not found.*retrain"):
        LocatingModel(tmp_path)


@pytest.mark.e2e
def test_a_model_trained_on_filtered_rssi_is_fed_filtered_rssi(tiny_run, tmp_path):
    """settings.json's filter goes through the filter rule's own function before windowing."""
    folder = built_copy(tiny_run, tmp_path / "project") / "results/models/knn"
    defaults = pipeline_config.load(tiny_run.path("config.yaml"))
    settings = json.loads((folder / "settings.json").read_text())
    settings["inputs"]["filter"] = {"method": "kalman", "causal": True, "kalman": defaults["filter"]["kalman"]}
    (folder / "settings.json").write_text(json.dumps(settings))
    model = LocatingModel(folder)
    readings, poses = (tiny_run.path(f"results/{kind}/s01.parquet") for kind in ("readings", "poses"))
    rows = model.input_rows(pd.read_parquet(readings), "s01", pd.read_parquet(poses)).table

    filters.main(readings=str(readings), output=str(tmp_path / "filtered.parquet"),
                 settings=filters.FilterSettings.from_config(pipeline_config.merge(defaults, {"filter": {
                     "method": "kalman", "causal": True}})))
    window.main(readings=str(tmp_path / "filtered.parquet"), poses=str(poses),
                site=str(tiny_run.path("data/raw/site.json")), output=str(tmp_path / "windows.parquet"),
                session="s01", settings=window.WindowSettings.from_config(defaults))
    interpolate.main(windows=str(tmp_path / "windows.parquet"), output=str(tmp_path / "filled.parquet"),
                     report=str(tmp_path / "fill.json"), settings=interpolate.InterpolateSettings.from_config(defaults))
    pd.testing.assert_frame_equal(rows, normalize.apply(pd.read_parquet(tmp_path / "filled.parquet"), model.recorded.norm))
    unfiltered = LocatingModel(tiny_run.path("results/models/knn")).input_rows(
        pd.read_parquet(readings), "s01", pd.read_parquet(poses)).table
    assert not np.allclose(rows["rssi_gw1"].to_numpy()[:50], unfiltered["rssi_gw1"].to_numpy()[:50])


@pytest.mark.e2e
@pytest.mark.parametrize("args, message", [
    (["results/models/knn", "data/raw/sessions/s09/payloads.jsonl"],
     "visrssi locate: data/raw/sessions/s09/payloads.jsonl: no such payloads file; give a session's payloads.jsonl"),
    (["results/models/knn", "data/raw/sessions/s01/payloads.jsonl", "--poses", "results/poses/s09.parquet"],
     "visrssi locate: results/poses/s09.parquet: no such poses table"),
])
def test_a_missing_input_of_the_command_is_named_in_one_line(tiny_run, args, message):
    result = subprocess.run([sys.executable, "-m", "visrssi.cli", "locate", *args], cwd=tiny_run.root,
                            capture_output=True, text=True)
    assert result.returncode == 1 and result.stderr.startswith(message) and result.stderr.count("\n") == 1
    assert "Traceback" not in result.stderr and "ERROR" not in result.stderr
