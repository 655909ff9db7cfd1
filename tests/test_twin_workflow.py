"""The twin as the workflow's default source: its rules write the raw contract and parse accepts it."""

import json

import pandas as pd
import pytest


pytestmark = pytest.mark.e2e


def test_twin_output_is_parsed_as_if_recorded(tiny_run):
    root = tiny_run.root
    site = json.loads((root / "data" / "raw" / "site.json").read_text())
    for session in ("s01", "s02"):
        raw = root / "data" / "raw" / "sessions" / session
        assert (raw / "session.json").is_file() and len(list((raw / "images").glob("*.jpg"))) >= 38
        report = json.loads((root / "results" / "parse" / f"{session}.json").read_text())
        assert report["lines"]["quarantined"] == 0
        # Only the foreign devices, which site.json does not list, are set aside.
        reasons = {k for k, v in report["readings"]["by_reason"].items() if v}
        assert reasons <= {"unknown_beacon"}
        readings = pd.read_parquet(root / "results" / "readings" / f"{session}.parquet")
        assert set(readings["gateway"]) == {g["mac"] for g in site["gateways"]}
    assert (root / "data" / "raw" / "reference" / "locations.txt").read_text().count("\n") >= 5
