"""`visrssi locate MODEL_DIR PAYLOADS`: positions per target beacon and window of a recorded session.

No images and no config.yaml: the model folder's settings.json says how its input was built. With
`--poses` (a poses table, docs/artifacts.md) the windows are labelled exactly as the dataset chain
labels them, and each row also gets its true position and error.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import logging
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from visrssi.contract.site import SiteError
from visrssi.locate.model import LocatingModel
from visrssi.models.evaluate import predictions_table
from visrssi.models.folder import ModelFolderError
from visrssi.parse import SessionError, load_session_span, parse_lines, read_lines

log = logging.getLogger(__name__)

METADATA_KEY = b"visrssi"
FORMATS = (".parquet", ".csv")


@dataclass
class Located:
    positions: pd.DataFrame  # session, beacon, t, segment, x_pred, y_pred (+ x, y, error_m when labelled)
    metadata: dict


def sha256(path: Path | str) -> str:
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def positions_table(model: LocatingModel, rows: pd.DataFrame, labelled: bool) -> pd.DataFrame:
    windows = model.windows(rows)
    predicted = model.predict(windows)
    if labelled:
        return predictions_table(windows.keys, windows.labels, predicted)
    table = windows.keys.reset_index(drop=True).copy()
    table["x_pred"] = predicted[:, 0].astype("float32")
    table["y_pred"] = predicted[:, 1].astype("float32")
    return table


def locate(model_dir: Path | str, payloads: Path | str, session_json: Path | str | None = None,
           poses: Path | str | None = None, session: str | None = None) -> Located:
    model = LocatingModel(model_dir)
    payloads = Path(payloads)
    for path, what in ((payloads, "payloads file; give a session's payloads.jsonl, e.g. "
                                  "data/raw/sessions/s01/payloads.jsonl"),
                       (poses, "poses table; give one the pipeline wrote, e.g. results/poses/s01.parquet")):
        if path is not None and not Path(path).is_file():
            raise SessionError(f"{path}: no such {what}")
    session_json = Path(session_json) if session_json else payloads.parent / "session.json"
    session = session or payloads.parent.name
    parsed = parse_lines(read_lines(payloads), session, model.site, load_session_span(session_json),
                         model.parse_settings)
    pose_table = pd.read_parquet(poses) if poses else None
    rows = model.input_rows(parsed.readings, session, pose_table)
    positions = positions_table(model, rows.table, labelled=pose_table is not None)
    inputs = {"payloads": {"path": str(payloads), "sha256": sha256(payloads)},
              "session_json": {"path": str(session_json), "sha256": sha256(session_json)}}
    if poses:
        inputs["poses"] = {"path": str(poses), "sha256": sha256(poses)}
    metadata = {
        "model": model.name, "model_dir": str(model.folder),
        "model_files": {name: sha256(model.folder / name) for name in ("model.pt", "settings.json")},
        "inputs": inputs, "settings": model.recorded.inputs,
        "parse": {"lines": parsed.report["lines"], "readings": parsed.report["readings"]},
        "interpolate": {k: rows.fill_report[k] for k in ("windows", "kept", "dropped", "segments")},
    }
    log.info("%s: %d positions of %d beacons from %s (%s)", session, len(positions),
             positions["beacon"].nunique(), payloads, model.name)
    return Located(positions, metadata)


def write(located: Located, output: Path | str) -> None:
    """Parquet keeps the metadata in the file (key `visrssi`); CSV gets it beside, as <output>.json."""
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(located.metadata, indent=2, sort_keys=True)
    if output.suffix == ".csv":
        located.positions.to_csv(output, index=False)
        output.with_name(output.name + ".json").write_text(text + "\n")
        return
    table = pa.Table.from_pandas(located.positions, preserve_index=False)
    pq.write_table(table.replace_schema_metadata({**table.schema.metadata, METADATA_KEY: text.encode()}), output)


def read_metadata(path: Path | str) -> dict:
    path = Path(path)
    if path.suffix == ".csv":
        return json.loads(path.with_name(path.name + ".json").read_text())
    return json.loads(pq.read_schema(path).metadata[METADATA_KEY])


def _main(args: argparse.Namespace) -> int:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.output.suffix not in FORMATS:
        raise SystemExit(f"visrssi locate: {args.output}: the output must end in {' or '.join(FORMATS)}; "
                         "e.g. -o positions.parquet")
    try:
        located = locate(args.model_dir, args.payloads, args.session_json, args.poses, args.session)
    except (ModelFolderError, SessionError, SiteError) as err:
        raise SystemExit(f"visrssi locate: {err}") from None
    write(located, args.output)
    print(f"{args.output}: {len(located.positions)} positions ({located.metadata['model']})")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "locate", help="positions of the target beacons in a recorded session, from a trained model",
        description="Run a trained model folder on a session's payloads.jsonl (docs/locate.md).")
    parser.add_argument("model_dir", type=Path, help="a trained model folder, e.g. results/models/per_gateway_lstm")
    parser.add_argument("payloads", type=Path, help="the session's payloads.jsonl")
    parser.add_argument("-o", "--output", type=Path, default=Path("positions.parquet"),
                        help="positions table, .parquet or .csv (default: positions.parquet)")
    parser.add_argument("--session-json", type=Path, help="default: session.json beside the payloads")
    parser.add_argument("--poses", type=Path, help="a poses table to label the windows with (adds error_m)")
    parser.add_argument("--session", help="session id (default: the payloads' folder name)")
    parser.set_defaults(func=_main)
