"""The dataset card that goes with the exported dataset (results/dataset/README.md).

It follows the Hugging Face dataset-card template (YAML metadata with `configs` naming the data
files, then Dataset Details, Uses, Dataset Structure, Dataset Creation, Bias, Risks and Limitations,
Citation, Glossary, More Information, Card Authors and Contact; huggingface.co/docs/hub/
datasets-cards), whose sections map onto Gebru et al.'s "Datasheets for Datasets" (2021). Every
number comes from the pipeline's own reports and the published tables, and the counts are checked
against each other: the parse report's readings, the split's rows and the coverage grid's windows.
What only the publisher knows (licence, curators, contact) is marked for them to fill in. Every
link points at a file inside the dataset folder, so it can be uploaded as it stands.
"""

from __future__ import annotations

from collections.abc import Mapping
from datetime import datetime, timezone
from pathlib import Path

import pandas as pd

from visrssi.dataset.contract import GUARD, PARTS, SPLITS, gateway_names, rssi_columns
from visrssi.dataset.drift import format_p
from visrssi.dataset.io import read_json
from visrssi.contract.site import Site, load_site
from visrssi.dataset.settings import CardSettings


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
            **{f"{name} pairs": pairs.get("pairs_per_split", {}).get(name, 0) for name in PARTS},
            "seconds": pairs.get("seconds", 0),
        })
    return pd.DataFrame(rows)


def check_counts(sessions: pd.DataFrame, parse: Mapping[str, dict], split: dict, coverage: pd.DataFrame) -> None:
    """Raise CardError unless the reports agree: parse accounts for every line and reading, the
    sessions' pairs add up to the split's rows (the guard's too), and the coverage grid holds every
    row of the splits."""
    problems = [f"{s}: parse report does not reconcile (lines or readings lost)"
                for s, r in parse.items() if not r["reconciles"]]
    for name in PARTS:
        pairs = int(sessions[f"{name} pairs"].sum())
        if pairs != split["rows"][name]:
            problems.append(f"{name}: sessions hold {pairs} pairs, split.json {split['rows'][name]}")
        if name in SPLITS and int(coverage[name].sum()) != split["rows"][name]:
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


PUBLISHER = "_to be filled in by the publisher_"
DATA_DIR, CSV_DIR, SITE_DIR = "data", "csv", "site"


def data_file(split: str) -> str:
    """The Parquet table of `split` that the card's `configs` name, relative to the dataset folder."""
    return f"{DATA_DIR}/{split}.parquet"


def paper_csv(split: str) -> str:
    """The original work's 7-column CSV of `split`, beside the Parquet tables (not in `configs`: the
    hub reads one format per dataset)."""
    return f"{CSV_DIR}/{split}.csv"


def configs() -> list[dict]:
    return [{"config_name": "default", "data_files": [{"split": split, "path": data_file(split)} for split in SPLITS]}]


def _link(path: str) -> str:
    return f"[`{path}`]({path})"


def _front_matter(site: Site, rows: int) -> str:
    lines = [f'pretty_name: "VisRSSI BLE fingerprints, {site.name}"',
             'license: ""  # fill in before publishing, e.g. cc-by-4.0 (huggingface.co/docs/hub/repositories-licenses)',
             "task_categories:", "  - tabular-regression",
             "tags:", "  - indoor-positioning", "  - ble", "  - rssi-fingerprinting",
             "size_categories:", f"  - {_size_category(rows)}", "configs:"]
    for config in configs():
        lines += [f"  - config_name: {config['config_name']}", "    data_files:"]
        lines += [f"      - split: {f['split']}\n        path: {f['path']}" for f in config["data_files"]]
    return "\n".join(lines)


def _extent(values: pd.Series) -> str:
    return f"{values.min():.1f}-{values.max():.1f} m" if len(values) else ""


def field_rows(table: pd.DataFrame, pseudonymised: bool) -> pd.DataFrame:
    """Every column of the published tables: its type and what it holds."""
    described = {
        "session": "recording session id",
        "beacon": "target beacon, as its keyed-hash pseudonym (12 hex digits)" if pseudonymised
                  else "target beacon's MAC address (12 hex digits)",
        "t": "window centre, ns since the epoch (UTC)",
        "segment": "gap-free run of rows (same session, beacon and split), numbered across the dataset",
        "x": "beacon position, metres east in the site frame", "y": "beacon position, metres north in the site frame",
        "filled_x": "true where x was interpolated in time between labelled images",
        "filled_y": "true where y was interpolated in time between labelled images",
    }
    for gateway in gateway_names(table):
        described[f"rssi_{gateway}"] = f"mean RSSI of {gateway}'s readings in the window, dBm (as measured or filled)"
        described[f"filled_rssi_{gateway}"] = f"true where rssi_{gateway} was interpolated, not measured"
        described[f"count_{gateway}"] = f"readings of {gateway} in the window (0 where filled)"
    return pd.DataFrame([{"column": f"`{c}`", "type": str(table[c].dtype), "meaning": described[c]}
                         for c in table.columns])


def gateway_rows(site: Site, table: pd.DataFrame, floor_dbm: float) -> pd.DataFrame:
    """Per gateway: where it stands, how many rows measured or filled it, and the RSSI range."""
    rows = []
    for gateway in site.gateways:
        rssi, filled = table[f"rssi_{gateway.name}"], table[f"filled_rssi_{gateway.name}"].astype(bool)
        rows.append({
            "gateway": gateway.name,
            "position x, y, z (m)": ", ".join(f"{v:.2f}" for v in gateway.position) if gateway.position else "",
            "rows measured": int((~filled & rssi.notna()).sum()), "rows filled": int(filled.sum()),
            "min RSSI (dBm)": f"{rssi.min():.1f}", "max RSSI (dBm)": f"{rssi.max():.1f}",
            f"rows at the floor ({floor_dbm:g} dBm)": int((rssi <= floor_dbm + 0.5).sum()),
        })
    return pd.DataFrame(rows)


def split_rows(split: dict, tables: Mapping[str, pd.DataFrame], window_s: float) -> pd.DataFrame:
    """Per split, then the guard: rows, share of all rows, sessions, seconds, extent and file."""
    rows = []
    for name in PARTS:
        table = tables[name]
        rows.append({"split": name, "rows": split["rows"][name], "share": f"{split['achieved'][name]:.1%}",
                     "sessions": ", ".join(sorted(table["session"].unique())),
                     "seconds": f"{table['t'].nunique() * window_s:g}",
                     "x range": _extent(table["x"]), "y range": _extent(table["y"]),
                     "file": _link(data_file(name))})
    return pd.DataFrame(rows)


def drift_rows(drift: pd.DataFrame) -> pd.DataFrame:
    frame = drift[["session", "gateway", "cells", "mean_shift_db", "mean_shift_se_db", "shape_p", "offset_p",
                   "flag"]].copy()
    for column in ("mean_shift_db", "mean_shift_se_db"):
        frame[column] = frame[column].map(lambda v: "" if pd.isna(v) else f"{v:.2f}")
    for column in ("shape_p", "offset_p"):
        frame[column] = frame[column].map(format_p)
    return frame


def _hardware(settings: CardSettings) -> str:
    if settings.source != "twin":
        return (f"{PUBLISHER}: the gateways' and beacons' make and model, the beacons' transmit power "
                "and advertising interval, and the gateways' mounting height.")
    return (f"Simulated (the VisRSSI twin, docs/twin.md): gateways modelled on the Minew G1, uploading once per "
            f"{settings.upload_interval_s:g} s; beacons with an RSSI at 1 m of {settings.rssi_1m_dbm:g} dBm "
            f"(spread {settings.rssi_1m_spread_db:g} dB between gateways, {settings.tx_power_spread_db:g} dB "
            f"between beacons' transmit powers), receiver sensitivity {settings.sensitivity_dbm:g} dBm.")


def _floor_dbm(settings: CardSettings) -> float:
    """The lowest RSSI a row can hold: the twin's receiver sensitivity, else the parse step's bound."""
    return settings.sensitivity_dbm if settings.source == "twin" else settings.rssi_min_dbm


def _bibtex(site: Site, year: int) -> str:
    key = "".join(ch if ch.isalnum() else "_" for ch in site.name.lower())
    return f"""```bibtex
@misc{{visrssi_{key}_{year},
  title        = {{VisRSSI BLE fingerprints, {site.name}}},
  author       = {{TO BE FILLED IN by the publisher}},
  year         = {{{year}}},
  howpublished = {{TO BE FILLED IN: the dataset's URL or DOI}},
  note         = {{Built with VisRSSI after Puglisi et al., Visual RSSI Fingerprinting, SIGMAP 2022}}
}}
```"""


def render(site: Site, sessions: pd.DataFrame, split: dict, coverage: pd.DataFrame, drift: pd.DataFrame,
           audits: list[dict], tables: Mapping[str, pd.DataFrame], settings: CardSettings) -> str:
    rows = int(sum(split["rows"].values()))
    everything = pd.concat(list(tables.values()), ignore_index=True)
    gateways = ", ".join(g.name for g in site.gateways)
    free = coverage[coverage["free"]]
    flags = drift[drift["flag"].fillna("") != ""]
    twin = settings.source == "twin"
    floor = _floor_dbm(settings)
    year = datetime.fromtimestamp(int(everything["t"].min()) / 1e9, tz=timezone.utc).year
    label_how = {"sfm": "Structure-from-Motion (pycolmap) on the robot's camera images, scaled to metres "
                        "by surveyed reference images (Sim3 alignment)",
                 "truth": "the synthetic twin's true camera poses (no SfM)",
                 "trajectory": "the robot's own localisation (trajectory file)"}[settings.poses_source]
    tested = drift[drift["dof"] > 0]
    if tested.empty:
        flag_text = ("Untested: no session shares enough cells with the others (`drift.min_cells`), so "
                     "whether the radio map changed between sessions is not known.")
    elif flags.empty:
        flag_text = "No gateway's radio map changed beyond the between-session noise of the site."
    else:
        flag_text = "Flagged: " + ", ".join(f"{r.session}/{r.gateway} ({r.flag})" for r in flags.itertuples()) + "."
    drift_table = _table(drift_rows(drift)) if not tested.empty else ""
    audit_text = (_table(_audit_rows(audits)) if audits else
                  "The labels were not audited (no ground truth or independent trajectory for them).")
    test = tables["test"]
    filled_share = {g: float(everything[f"filled_rssi_{g}"].mean()) for g in site.gateway_names}
    most_filled = max(filled_share, key=filled_share.get)
    paper_columns = ", ".join(f"`{c}`" for c in rssi_columns(site.gateway_names) + ["x", "y"])
    pseudonyms = ("**yes**: every MAC address (the `beacon` column, the beacons and gateways in "
                  "`site/site.json`) is a keyed hash (HMAC-SHA256, first 12 hex digits) under a key kept by "
                  "the curators; the same device has the same pseudonym in every file"
                  if settings.pseudonymised else
                  "**no**: the `beacon` column and `site/site.json` hold the MAC addresses as broadcast "
                  "(set `publish.pseudonymise_macs` to replace them by keyed hashes)")
    return f"""---
{_front_matter(site, rows)}
---

# Dataset Card for VisRSSI BLE fingerprints, {site.name}

BLE RSSI fingerprints labelled with floor positions: {rows} rows, one per target beacon and
{settings.window_s:g}-s window, from {len(sessions)} session(s) at site `{site.name}` with
{len(site.gateways)} gateways ({gateways}).

## Dataset Details

### Dataset Description

Each row holds, per gateway, the mean RSSI of the beacon's adverts heard in the window (dBm), whether
that value was measured or interpolated, and how many readings it averages, with the beacon's position
(x, y in metres, site frame) and the session, beacon and time it comes from.
{"The data are synthetic: the VisRSSI twin simulates the radio (log-distance path loss, COST-231 wall losses, correlated shadowing, fading, gateway drift and drop-outs) and the robot's walk, with ground truth."
 if twin else "The data were recorded by a robot carrying the target beacons through the site's BLE gateways."}

- **Curated by:** {PUBLISHER}
- **Funded by:** {PUBLISHER}
- **Shared by:** {PUBLISHER}
- **License:** {PUBLISHER} (the `license` field above)
- **Built with:** VisRSSI, after Puglisi et al., "Visual RSSI Fingerprinting", SIGMAP 2022

### Dataset Sources

- **Repository:** {PUBLISHER} (where this folder is published)
- **Paper:** Puglisi et al., "Visual RSSI Fingerprinting", SIGMAP 2022 (the method)

## Uses

### Direct Use

Training and comparing fingerprint localisation (k-nearest neighbours, Gaussian processes, recurrent
networks over window sequences, trilateration from the gateways' positions in `site/site.json`) on this
site; studying RSSI filters, interpolation of missing readings and radio-map drift between sessions.

### Out-of-Scope Use

- Positioning in another building or floor: the fingerprints describe this site's radio map only.
- Height or 3-D positioning: the beacons ride a ground robot at one height.
- Tracking or identifying people: the beacons are the robot's own.
{"- Claims about real hardware: the radio is simulated." if twin else ""}

## Dataset Structure

The card's `configs` name the data files: one Parquet table per split with the columns below. Beside
them, `csv/` holds the same rows in the original work's layout (columns {paper_columns}; RSSI in dBm,
metres), without the flags, counts and keys.

### Data Fields

{_table(field_rows(tables["train"], settings.pseudonymised))}

### Data Splits

Split method: `{split['method']}`; Bhattacharyya coefficient of the label histograms:
{", ".join(f"{pair} {v['coefficient']:.3f}" for pair, v in split['bhattacharyya'].items())}. Rows at the
same moment are always in one split. The guard holds the training rows within {split['guard_s']:g} s of a
val or test row of their session (`split.guard_s`; 0 is off): a row a second away stands at nearly
the same spot, so no model trains on them, and val and test keep every row they were dealt.

{_table(split_rows(split, tables, settings.window_s))}

### Gateways and the RSSI floor

{_table(gateway_rows(site, everything, floor))}

A gateway hears nothing below {floor:g} dBm ({"the twin's receiver sensitivity" if twin else
"`parse.rssi_min_dbm`, the lowest reading accepted"}), so values at the floor mean "barely heard",
not "absent". A gateway heard in no reading of a window is filled by interpolation over gaps up to
the pipeline's `interpolate.max_gap_s` and flagged in `filled_rssi_<gateway>` ({most_filled}: the most
filled, {filled_share[most_filled]:.1%} of rows); longer gaps drop the window.

### Files

- `data/`: the tables the `configs` name: {", ".join(_link(data_file(n)) for n in SPLITS)}; and
  {_link(data_file(GUARD))}, the guard: {split["rows"][GUARD]} training rows within
  {split["guard_s"]:g} s of a val or test row, which no model trained on (`split.guard_s`).
- `csv/`: the original work's layout: {", ".join(_link(paper_csv(n)) for n in PARTS)}.
- `site/`: the site: {_link(f"{SITE_DIR}/site.json")} (floor plan: walls and obstacles; the gateways'
  positions and MACs; the beacons) and {_link(f"{SITE_DIR}/reference_locations.txt")} (the surveyed
  reference spots, `<image> X Y Z` in metres, that fix the labels' frame).
- {_link("coverage.csv")}: labelled windows per grid cell and split; {_link("split.json")}: the split's report;
  {_link("stats.json")}: pairs, images and seconds per session; {_link("split_histograms.png")} and
  {_link("rssi_maps.png")}: the splits and each gateway's RSSI on the floor plan.

## Dataset Creation

### Curation Rationale

A labelled BLE fingerprint dataset whose positions come from the robot's camera instead of a manual
survey, so a site can be fingerprinted by driving through it.

### Source Data

#### Data Collection and Processing

The gateways upload every advert they hear; readings are parsed and checked (every raw line and reading
is accepted or quarantined with a reason), filtered per (gateway, beacon) series, averaged per
{settings.window_s:g}-s window, interpolated over short gaps (flagged), and split in time.

{_table(sessions)}

#### Who are the source data producers?

{"The VisRSSI twin (simulation); no person is recorded." if twin else PUBLISHER + ": who drove the robot, where and when."}

### Annotations

#### Annotation process

Positions come from {label_how}.

{audit_text}

#### Who are the annotators?

No person: the labels are computed by the pipeline.

### Hardware and transmit power

{_hardware(settings)}

### Personal and Sensitive Information

The rows carry BLE MAC addresses: the target beacons' (the robot's own devices, not a person's); the
site file adds the gateways' and the site's beacons'. No camera image ships with the dataset.
Pseudonymised: {pseudonyms}.

## Bias, Risks, and Limitations

- {"Synthetic data: a model that does well here has met simulated radio, not a real building's." if twin
   else "One building, recorded over the sessions listed above: other days, crowds or furniture change the radio map."}
- The test split is {tables["test"]["t"].nunique() * settings.window_s:g} s of session(s)
  {", ".join(sorted(test["session"].unique()))}, covering x {_extent(test["x"])} and y {_extent(test["y"])}
  of the site: errors measured on it speak for those places only.
- Coverage: on a {settings.cell_m:g} m grid over the floor plan, {int((free['windows'] > 0).sum())} of
  {len(free)} free cells hold labelled windows; {int(free['unvisited'].sum())} were never reached and
  {int(free['thin'].sum())} are thinly covered ({_link("coverage.csv")}). A model cannot be expected to
  work where no fingerprint was taken.
- Positions are labels with the error given under *Annotations*, not survey truth.
- Drift between sessions (each session against the others at the same places, {settings.drift_cell_m:g} m
  cells, family-wise significance {settings.significance:g}): {flag_text} A flagged gateway's
  fingerprints changed between sessions; pooling those sessions mixes two radio maps.

{drift_table}

### Recommendations

Report errors per split and per session; keep the split (rows at one moment share a split); use the
`filled_rssi_*` flags and `count_*` to weigh or drop interpolated values.

## Citation

**BibTeX:**

{_bibtex(site, year)}

The method: Puglisi et al., "Visual RSSI Fingerprinting", SIGMAP 2022.

## Glossary

- **RSSI**: received signal strength indicator, dBm. **Window**: the {settings.window_s:g} s a row averages.
- **Filled**: interpolated in time between measured windows. **Segment**: a gap-free run of windows.

## More Information

Built by the VisRSSI pipeline (Snakemake + DVC); rebuilding it from its config and seed gives the
same files byte for byte.

## Dataset Card Authors

Generated by VisRSSI; {PUBLISHER}.

## Dataset Card Contact

{PUBLISHER}
"""


def main(site: str, parse: list[str], poses: list[str], split: str, stats: str, coverage: str, drift: str,
         audits: list[str], tables: Mapping[str, str], card: str, settings: CardSettings) -> None:
    parse_reports = {r["session"]: r for r in map(read_json, parse)}
    pose_tables = {Path(p).stem: pd.read_parquet(p, columns=["source"]) for p in poses}
    split_report, coverage_table = read_json(split), pd.read_csv(coverage)
    sessions = session_rows(parse_reports, read_json(stats), pose_tables)
    check_counts(sessions, parse_reports, split_report, coverage_table)
    text = render(load_site(site), sessions, split_report, coverage_table,
                  pd.read_csv(drift, keep_default_na=False, na_values=[""]), [read_json(a) for a in audits],
                  {name: pd.read_parquet(path) for name, path in tables.items()}, settings)
    Path(card).write_text(text)
