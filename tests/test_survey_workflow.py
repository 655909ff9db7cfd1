"""The survey rules in the workflow: drift detection on radio-only twins of 4 and 3 sessions, and
coverage, waypoints and the dataset card on the tiny twin's full build."""

import json
import re

import pandas as pd
import pytest
import yaml

from visrssi.contract.site import load_site
from visrssi.dataset.contract import SPLITS, dataset_columns, rssi_columns

from visrssi.testing.project import benchmarks, built_copy, project_copy, run

pytestmark = pytest.mark.e2e

DRIFT = "results/survey/drift_sessions.csv"
# Radio-only twins labelled with their true poses: drift needs windows and positions, not SfM.
# Sessions of 300 s, the length at which benchmarks/drift_detector.py measures the detector (its
# shares over 10 seeds are in docs/measurements/dataset.md): the walk must visit the same cells in
# every session, and shorter sessions share too few to test a 3-m move.
RADIO_ONLY = {"source": "twin", "poses": {"source": "truth"}}
MOVED = {"session": "s03", "kind": "move_gateway", "gateway": "gw2", "by_m": [3.0, 0.0]}


def drift_run(tmp_path, twin):
    config = tmp_path / "config.yaml"
    config.write_text(yaml.safe_dump({**RADIO_ONLY, "twin": {"render": False, "duration_s": 300.0, **twin}}))
    root = project_copy(tmp_path / "project", config)
    run(["snakemake", "--cores", "2", DRIFT], root)
    return pd.read_csv(root / DRIFT, keep_default_na=False), json.loads((root / "results/survey/drift.json").read_text())


def flagged(table):
    return {(r.session, r.gateway) for r in table.itertuples() if r.flag}


def test_a_gateway_moved_3_m_in_session_3_is_flagged_there_and_nowhere_else(tmp_path):
    table, summary = drift_run(tmp_path, {"seed": 3, "sessions": 4, "changes": [MOVED]})
    assert len(table) == 5 * 4  # the office twin has 5 gateways
    assert flagged(table) == {("s03", "gw2")}
    assert summary["flags"][0]["flag"] == "shape" and summary["noise"]["tests"] == 20
    print(table.to_string(), summary["noise"])


def test_three_unchanged_sessions_raise_no_flag(tmp_path):
    table, summary = drift_run(tmp_path, {"seed": 11, "sessions": 3})
    assert len(table) == 5 * 3 and (table["dof"] > 0).all()  # every gateway tested in every session
    assert flagged(table) == set()
    print(table.to_string(), summary["noise"])


def test_coverage_counts_add_up_to_each_split(tiny_run):
    coverage = pd.read_csv(tiny_run.path("results/dataset/coverage.csv"))
    split = json.loads(tiny_run.path("results/dataset/split.json").read_text())
    for name in SPLITS:
        rows = len(pd.read_parquet(tiny_run.path(f"results/split/{name}.parquet")))
        assert coverage[name].sum() == split["rows"][name] == rows
    assert coverage["unvisited"].sum() > 0  # a 60-s walk leaves most of the office unvisited


def test_waypoints_and_the_dataset_card_come_with_the_build(tiny_run):
    waypoints = pd.read_csv(tiny_run.path("results/survey/waypoints.csv"))
    assert len(waypoints) == 20 and waypoints["reason"].iloc[0] == "unvisited"
    assert waypoints["x"].between(0, 16).all() and waypoints["y"].between(0, 10).all()
    card = tiny_run.path("results/dataset/README.md").read_text()
    front = yaml.safe_load(card.split("---")[1])
    assert front["license"] == "" and {s["split"] for s in front["configs"][0]["data_files"]} == set(SPLITS)
    for section in ("Dataset Details", "Uses", "Out-of-Scope Use", "Dataset Structure", "Dataset Creation",
                    "Personal and Sensitive Information", "Bias, Risks, and Limitations", "Citation",
                    "Dataset Card Authors", "Dataset Card Contact"):
        assert f"# {section}\n" in card, section
    assert "@misc{" in card and "_to be filled in by the publisher_" in card
    split = json.loads(tiny_run.path("results/dataset/split.json").read_text())
    assert f"{sum(split['rows'].values())} rows" in card
    for figure in ("coverage.png", "cell_errors.png", "waypoints.png", "drift.png"):
        assert tiny_run.path(f"results/report/{figure}").read_bytes()[:4] == b"\x89PNG", figure


def test_the_dataset_folder_loads_through_its_cards_configs_as_the_hub_reads_it(tiny_run, tmp_path, monkeypatch):
    """What a user of the published folder does: `datasets.load_dataset` on it, offline."""
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_DATASETS_OFFLINE", "1")
    import datasets

    folder = tiny_run.path("results/dataset")
    card = (folder / "README.md").read_text()
    front = yaml.safe_load(card.split("---")[1])
    split = json.loads((folder / "split.json").read_text())
    site = load_site(folder / "site" / "site.json")
    columns = dataset_columns(site.gateway_names)
    documented = re.findall(r"^\| `([^`]+)` \|", card, flags=re.MULTILINE)  # the Data Fields table
    assert documented == columns
    (config,) = front["configs"]
    loaded = datasets.load_dataset(str(folder), config["config_name"], cache_dir=str(tmp_path / "cache"))
    assert set(loaded) == set(SPLITS)
    for name in SPLITS:
        assert loaded[name].column_names == columns and loaded[name].num_rows == split["rows"][name] > 0
        table = loaded[name].to_pandas()
        for gateway in site.gateway_names:  # a filled value averages no reading, a measured one at least one
            filled = table[f"filled_rssi_{gateway}"]
            assert (table.loc[filled, f"count_{gateway}"] == 0).all()
            assert (table.loc[~filled, f"count_{gateway}"] >= 1).all()
        assert set(table["beacon"]) <= set(site.target_beacons)
        paper = pd.read_csv(folder / "csv" / f"{name}.csv")
        assert list(paper.columns) == rssi_columns(site.gateway_names) + ["x", "y"] and len(paper) == len(table)
    # the site ships inside: the floor plan, the gateways' positions and the reference survey
    assert site.floor_plan.walls and all(g.position for g in site.gateways)
    assert len((folder / "site" / "reference_locations.txt").read_text().splitlines()) >= 3
    # every link resolves inside the folder, so it can be published on its own
    links = re.findall(r"\]\(([^)]+)\)", card)
    assert links and "../" not in card and "results/" not in card
    for link in links:
        target = (folder / link).resolve()
        assert target.is_relative_to(folder.resolve()) and target.exists(), link
    # and the folder holds only what the card describes: no working copy of the pipeline
    published = {(folder / link).resolve() for link in links} | {(folder / "README.md").resolve()}
    assert {p.resolve() for p in folder.rglob("*") if p.is_file()} <= published


def raw_macs(root) -> set[str]:
    """Every MAC of the recording (gateways and beacons), in the spellings a file could hold it."""
    site = load_site(root / "data/raw/site.json")
    macs = {g.mac for g in site.gateways} | {b.mac for b in site.beacons}
    colons = {":".join(m[i:i + 2] for i in range(0, 12, 2)) for m in macs}
    return {form for mac in macs | colons for form in (mac, mac.lower())}


def macs_in(path, macs: set[str]) -> set[str]:
    """The MACs that a file holds (a Parquet table read back, since its pages are compressed)."""
    text = pd.read_parquet(path).to_csv() if path.suffix == ".parquet" else path.read_bytes().decode("latin-1")
    return {mac for mac in macs if mac in text}


def test_with_pseudonymised_macs_no_recorded_mac_is_left_in_the_dataset_folder(tiny_run, tmp_path):
    """The tiny build's export and card rerun with `publish.pseudonymise_macs` on, and nothing else:
    the folder can then be uploaded as it stands."""
    root = built_copy(tiny_run, tmp_path / "project")
    key = tmp_path / "mac-key"
    key.write_text("0123456789abcdef0123456789abcdef\n")
    publish = tmp_path / "publish.yaml"
    publish.write_text(yaml.safe_dump({"publish": {"pseudonymise_macs": True, "mac_key_file": str(key)}}))
    before = benchmarks(root)
    run(["snakemake", "--cores", "2", "--configfile", "config.yaml", str(publish), "--allowed-rules", "export",
         "dataset_card", "--forcerun", "export", "--", "results/dataset/README.md"], root)
    reran = {path for path, mtime in benchmarks(root).items() if before.get(path) != mtime}
    assert reran == {"results/benchmarks/export/export.tsv", "results/benchmarks/dataset_card/dataset_card.tsv"}
    macs = raw_macs(root)
    assert macs_in(root / "results/split/train.parquet", macs)  # the working copies keep them, outside
    folder = root / "results/dataset"
    for path in (p for p in folder.rglob("*") if p.is_file()):
        assert not macs_in(path, macs), path
    assert "Pseudonymised: **yes**" in (folder / "README.md").read_text()
    beacons = set(pd.read_parquet(folder / "data/train.parquet")["beacon"])
    assert beacons and beacons <= set(load_site(folder / "site/site.json").target_beacons)
