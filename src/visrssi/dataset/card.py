"""The dataset card that goes with the exported dataset (results/dataset/README.md).

It follows the Hugging Face dataset-card layout (YAML metadata, then Dataset Description, Dataset
Structure, Dataset Creation, Considerations, Additional Information; huggingface.co/docs/hub/
datasets-cards), whose sections map onto Gebru et al.'s "Datasheets for Datasets" (2021). Every
number comes from the pipeline's own reports, and the counts are checked against each other: the
parse report's readings, the split's rows and the coverage grid's windows.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from visrssi.dataset.contract import SPLITS
from visrssi.dataset.io import read_json
from visrssi.core.settings import StepSettings, config_key
from visrssi.contract.site import Site, load_site


@dataclass(frozen=True)
class CardSettings(StepSettings):
    source: str = config_key("source")
    poses_source: str = config_key("poses.source")
    window_s: float = config_key("window.seconds")
    cell_m: float = config_key("coverage.cell_m")
    drift_cell_m: float = config_key("drift.cell_m")
    significance: float = config_key("drift.significance")


class CardError(ValueError):
    """The reports the card is built from do not reconcile; the message says which counts differ."""


def _size_category(rows: int) -> str:
    """The Hugging Face hub's size bucket for a row count."""
    for limit, name in ((1_000, "n<1K"), (10_000, "1K<n<10K"), (100_000, "10K<n<100K"),
                        (1_000_000, "100K<n<1M"), (10_000_000, "1M<n<10M")):
        if rows < limit:
            return name
    return "n>10M"


def _table(frame: pd.DataFrame) -> str:
    header = "| " + " | ".join(map(str, frame.columns)) + " |"
    rule = "|" + "|".join("---" for _ in frame.columns) + "|"
    body = ["| " + " | ".join("" if pd.isna(v) else str(v) for v in row) + " |"
            for row in frame.itertuples(index=False)]
    return "\n".join([header, rule, *body])


def session_rows(parse: Mapping[str, dict], stats: dict, poses: Mapping[str, pd.DataFrame]) -> pd.DataFrame:
    """Per session: raw lines and readings (accepted, quarantined), images, label sources and the
    dataset pairs per split."""
    rows = []
    for session in sorted(parse):
        report, pairs = parse[session], stats["sessions"].get(session, {})
        sources = poses[session]["source"].value_counts().to_dict() if session in poses else {}
        rows.append({
            "session": session,
            "POST lines": report["lines"]["total"],
            "lines quarantined": report["lines"]["quarantined"],
            "readings": report["readings"]["total"],
            "readings accepted": report["readings"]["accepted"],
            "readings quarantined": report["readings"]["quarantined"],
            "images": pairs.get("images", 0),
            "registered": pairs.get("registered_images", 0),
            "label sources": ", ".join(f"{k} {v}" for k, v in sorted(sources.items())),
            **{f"{name} pairs": pairs.get("pairs_per_split", {}).get(name, 0) for name in SPLITS},
            "seconds": pairs.get("seconds", 0),
        })
    return pd.DataFrame(rows)


def check_counts(sessions: pd.DataFrame, parse: Mapping[str, dict], split: dict, coverage: pd.DataFrame) -> None:
    """Raise CardError unless the reports agree: parse accounts for every line and reading, the
    sessions' pairs add up to the split's rows, and the coverage grid holds every labelled row."""
    problems = [f"{s}: parse report does not reconcile (lines or readings lost)"
                for s, r in parse.items() if not r["reconciles"]]
    for name in SPLITS:
        pairs = int(sessions[f"{name} pairs"].sum())
        if pairs != split["rows"][name]:
            problems.append(f"{name}: sessions hold {pairs} pairs, split.json {split['rows'][name]}")
        if int(coverage[name].sum()) != split["rows"][name]:
            problems.append(f"{name}: coverage grid holds {int(coverage[name].sum())} windows, "
                            f"split.json {split['rows'][name]}")
    if problems:
        raise CardError("dataset card: the reports disagree: " + "; ".join(problems)
                        + "; rebuild with `snakemake --cores 2 all`")


def _audit_rows(audits: list[dict]) -> pd.DataFrame:
    return pd.DataFrame([{
        "session": a["session"], "against": a["reference"],
        "registered keyframes": f"{a['registered_keyframe_fraction']:.1%}",
        "labelled images": f"{a['labelled_fraction']:.1%}",
        "median error (m)": f"{a['error_2d']['median_m']:.3f}", "p95 error (m)": f"{a['error_2d']['p95_m']:.3f}",
        "meets targets": "yes" if a["meets_targets"] else "no",
    } for a in audits])


def render(site: Site, sessions: pd.DataFrame, split: dict, coverage: pd.DataFrame, drift: pd.DataFrame,
           audits: list[dict], settings: CardSettings) -> str:
    rows = int(sum(split["rows"].values()))
    gateways = ", ".join(g.name for g in site.gateways)
    free = coverage[coverage["free"]]
    flags = drift[drift["flag"].fillna("") != ""]
    label_how = {"sfm": "Structure-from-Motion (pycolmap) on the robot's camera images, scaled to metres "
                        "by surveyed reference images (Sim3 alignment)",
                 "truth": "the synthetic twin's true camera poses (no SfM)",
                 "trajectory": "the robot's own localisation (trajectory file)"}[settings.poses_source]
    flag_text = ("No gateway's radio map changed beyond the between-session noise of the site."
                 if flags.empty else _table(flags[["session", "gateway", "flag", "mean_shift_db", "mean_shift_se_db",
                                                   "offset_p", "chi2", "dof", "shape_p"]].round(6)))
    audit_text = (_table(_audit_rows(audits)) if audits else
                  "The labels were not audited (no ground truth or independent trajectory for them).")
    split_table = pd.DataFrame([{"split": name, "rows": split["rows"][name],
                                 "share": f"{split['achieved'][name]:.1%}", "file": f"csv/{name}.csv"}
                                for name in SPLITS])
    return f"""---
pretty_name: "VisRSSI BLE fingerprints, {site.name}"
license: ""  # fill in before publishing, e.g. cc-by-4.0 (huggingface.co/docs/hub/repositories-licenses)
task_categories:
  - tabular-regression
tags:
  - indoor-positioning
  - ble
  - rssi-fingerprinting
size_categories:
  - {_size_category(rows)}
configs:
  - config_name: default
    data_files:
{chr(10).join(f'      - split: {name}{chr(10)}        path: csv/{name}.csv' for name in SPLITS)}
---

# Dataset Card for VisRSSI BLE fingerprints, {site.name}

## Dataset Description

- **Licence:** _to be filled in by the publisher_ (the `license` field above)
- **Built with:** VisRSSI, after Puglisi et al., "Visual RSSI Fingerprinting", SIGMAP 2022
- **Source:** {"synthetic twin (simulated radio and camera, with ground truth)" if settings.source == "twin"
               else "recorded by the robot and the site's BLE gateways"}

### Dataset Summary

BLE RSSI fingerprints labelled with floor positions: {rows} rows, one per target beacon and
{settings.window_s:g}-s window, from {len(sessions)} session(s) at site `{site.name}` with
{len(site.gateways)} gateways ({gateways}). Each row holds the mean RSSI per gateway in the window and the
beacon's position (x, y in metres, site frame).

## Dataset Structure

### Data Fields

`session`, `beacon`, `t` (window centre, ns since the epoch, UTC), `segment` (gap-free run), `x`, `y`
(metres), `rssi_<gateway>` (dBm), `filled_rssi_<gateway>` (true where interpolated, not measured),
`count_<gateway>` (readings in the window), `filled_x`, `filled_y`.

### Data Splits

Split method: `{split['method']}`; Bhattacharyya coefficient of the label histograms:
{", ".join(f"{pair} {v['coefficient']:.3f}" for pair, v in split['bhattacharyya'].items())}.

{_table(split_table)}

## Dataset Creation

### Source Data, per session

The counts reconcile: every raw line and reading is accepted or quarantined with a reason
(results/parse/&lt;session&gt;.json), and the sessions' pairs add up to each split's rows.

{_table(sessions)}

### Annotations: label source and audit

Positions come from {label_how}.

{audit_text}

## Coverage

On a {settings.cell_m:g} m grid over the floor plan, {int((free['windows'] > 0).sum())} of
{len(free)} free cells hold labelled windows; {int(free['unvisited'].sum())} were never reached and
{int(free['thin'].sum())} are thinly covered (coverage.csv; the report draws them, and
../survey/waypoints.csv proposes where to drive next).

## Drift between sessions

Each session against the others at the same places ({settings.drift_cell_m:g} m cells), gateway by
gateway (../survey/drift_sessions.csv). A (session, gateway) is flagged `shape` when its map changed
shape beyond the site's between-session noise (chi-square test, dispersion estimated from all
sessions), `offset` when its mean shift against every other session exceeds the spread of the
site's mean shifts, both at a family-wise significance of {settings.significance:g}, and `silent`
when the gateway was not heard at all.

{flag_text}

## Considerations for Using the Data

- Positions are labels with the error given under *Annotations*, not survey truth.
- Cells never reached carry no fingerprint: a model cannot be expected to work there.
- A flagged gateway's fingerprints changed between sessions; pooling those sessions mixes two radio
  maps.

## Additional Information

### Licensing Information

_To be filled in by the publisher._

### Citation Information

Puglisi, M. et al., "Visual RSSI Fingerprinting", SIGMAP 2022 (the method this dataset follows).
"""


def main(site: str, parse: list[str], poses: list[str], split: str, stats: str, coverage: str, drift: str,
         audits: list[str], card: str, settings: CardSettings) -> None:
    parse_reports = {r["session"]: r for r in map(read_json, parse)}
    pose_tables = {Path(p).stem: pd.read_parquet(p, columns=["source"]) for p in poses}
    split_report, coverage_table = read_json(split), pd.read_csv(coverage)
    sessions = session_rows(parse_reports, read_json(stats), pose_tables)
    check_counts(sessions, parse_reports, split_report, coverage_table)
    text = render(load_site(site), sessions, split_report, coverage_table,
                  pd.read_csv(drift, keep_default_na=False, na_values=[""]), [read_json(a) for a in audits],
                  settings)
    Path(card).write_text(text)
