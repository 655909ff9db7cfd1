"""Parse a session's gateway POSTs (payloads.jsonl) into a tidy readings table.

Every raw line and every reading in it ends in exactly one place: the readings table, or the
quarantine table with a reason. `ParseResult.report` reconciles the counts.

The hot path decodes each line and its body once (unavoidable with JSON); everything after that
works on whole columns with pandas/numpy.
"""

from __future__ import annotations

import contextlib
import gc
import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from visrssi.site import MAC, Site, load_site, normalise_mac, read_metadata

log = logging.getLogger(__name__)

# Line-level reasons: the whole POST is quarantined with its verbatim text.
LINE_NOT_JSON = "line_not_json"
LINE_BAD_FIELDS = "line_bad_fields"
BODY_NOT_JSON = "body_not_json"
BODY_NOT_ARRAY = "body_not_array"
NO_GATEWAY_ELEMENT = "no_gateway_element"
UNKNOWN_GATEWAY = "unknown_gateway"
DUPLICATE_POST = "duplicate_post"
DUPLICATE_SEQ = "duplicate_seq"
# Reading-level reasons: one element of an otherwise good body.
READING_NOT_OBJECT = "reading_not_object"
MISSING_FIELD = "missing_field"
MISTYPED_FIELD = "mistyped_field"
BAD_MAC = "bad_mac"
RSSI_OUT_OF_RANGE = "rssi_out_of_range"
BAD_TIMESTAMP = "bad_timestamp"
OUTSIDE_SESSION = "timestamp_outside_session"
UNKNOWN_BEACON = "unknown_beacon"

LINE_REASONS = (LINE_NOT_JSON, LINE_BAD_FIELDS, BODY_NOT_JSON, BODY_NOT_ARRAY, NO_GATEWAY_ELEMENT,
                UNKNOWN_GATEWAY, DUPLICATE_POST, DUPLICATE_SEQ)
READING_REASONS = (READING_NOT_OBJECT, MISSING_FIELD, MISTYPED_FIELD, BAD_MAC, RSSI_OUT_OF_RANGE,
                   BAD_TIMESTAMP, OUTSIDE_SESSION, UNKNOWN_BEACON)

READING_FIELDS = ("timestamp", "type", "mac", "rssi")

# One encoder for every quarantined element (json.dumps with options builds a new one per call).
_compact_json = json.JSONEncoder(separators=(",", ":")).encode

READINGS_SCHEMA = {"session": "string", "seq": "int64", "gateway": "string", "beacon": "string",
                   "t": "int64", "rssi": "int16", "image": "string", "received_at": "int64"}
QUARANTINE_SCHEMA = {"session": "string", "line": "int64", "seq": "Int64", "element": "int64",
                     "reason": "string", "detail": "string", "raw": "string"}
IMAGES_SCHEMA = {"image": "string", "t": "int64", "posts": "int64", "exists": "bool", "readable": "bool"}


class SessionError(ValueError):
    """A session's metadata is missing or broken."""


@dataclass(frozen=True)
class ParseSettings:
    rssi_min_dbm: int = -110
    rssi_max_dbm: int = 0
    session_slack_s: float = 5.0


@dataclass
class ParseResult:
    readings: pd.DataFrame
    quarantine: pd.DataFrame
    images: pd.DataFrame
    report: dict


NAT = np.iinfo(np.int64).min
_INFERRED = {str: "string", int: "integer"}


def is_type(values: pd.Series, kind: type) -> np.ndarray:
    """Per value: is it exactly of `kind` (so bool is not int)? One C pass when the column is clean."""
    if pd.api.types.infer_dtype(values, skipna=False) == _INFERRED[kind]:
        return np.ones(len(values), dtype=bool)
    return values.map(type).to_numpy() == kind


def valid_macs(values: pd.Series) -> pd.Series:
    """Normalised MACs, None where invalid. Works on the few distinct values, not every reading."""
    codes, uniques = pd.factorize(values)
    normalised = [normalise_mac(u) if type(u) is str else None for u in uniques]
    lookup = np.array([m if m and MAC.fullmatch(m) else None for m in normalised] + [None], dtype=object)
    return pd.Series(lookup[codes], index=values.index)


def to_utc_ns(values: pd.Series) -> np.ndarray:
    """ISO-8601 strings (with or without milliseconds) to UTC ns; anything else becomes NaT (min int)."""
    text = values.where(is_type(values, str))
    try:  # Arrow's C++ parser, when every time carries its zone ("Z" or "+00:00"), as gateways send
        stamps = pa.array(text, type=pa.string(), from_pandas=True).cast(pa.timestamp("ns", tz="UTC"))
        return stamps.fill_null(pa.scalar(NAT, pa.timestamp("ns", tz="UTC"))).to_numpy().view("int64")
    except pa.ArrowInvalid:  # some time is naive or malformed: pandas reads naive as UTC, coerces the rest
        parsed = pd.to_datetime(text, format="ISO8601", utc=True, errors="coerce")
        return parsed.dt.as_unit("ns").to_numpy(dtype="datetime64[ns]").view("int64")


def load_session_span(path: Path | str) -> tuple[int, int | None]:
    """(start, end) of a session in UTC ns from session.json; end is None while still recording."""
    path = Path(path)
    meta = read_metadata(path, SessionError, "session.json not found; each session folder needs one")
    if not isinstance(meta, dict) or not isinstance(meta.get("start_time"), str):
        raise SessionError(f"{path}: needs an ISO-8601 'start_time' (see docs/data-format.md)")
    start, end = to_utc_ns(pd.Series([meta["start_time"], meta.get("end_time")], dtype=object))
    if start == NAT:
        raise SessionError(f"{path}: start_time '{meta['start_time']}' is not an ISO-8601 time")
    if meta.get("end_time") is not None and end == NAT:
        raise SessionError(f"{path}: end_time '{meta['end_time']}' is not an ISO-8601 time")
    return int(start), (None if end == NAT else int(end))


class _Quarantine:
    """Collects quarantined lines and readings as columns."""

    def __init__(self, session: str):
        self.session = session
        self.columns: dict[str, list] = {k: [] for k in QUARANTINE_SCHEMA if k != "session"}

    def add_line(self, line: int, seq, reason: str, detail: str, raw: str) -> None:
        for key, value in zip(("line", "seq", "element", "reason", "detail", "raw"),
                              (line, seq, -1, reason, detail, raw)):
            self.columns[key].append(value)

    def add_readings(self, frame: pd.DataFrame) -> None:
        for key in self.columns:
            self.columns[key].extend(frame[key].tolist())

    def frame(self) -> pd.DataFrame:
        df = pd.DataFrame(self.columns)
        df.insert(0, "session", self.session)
        return df.astype(QUARANTINE_SCHEMA)


def _line_fields(record) -> str | None:
    """Why a decoded line is not a usable POST record, or None when it is."""
    if not isinstance(record, dict):
        return "the line is not a JSON object"
    if type(record.get("seq")) is not int:
        return "'seq' must be an integer"
    if not isinstance(record.get("received_at"), str):
        return "'received_at' must be an ISO-8601 string"
    if not isinstance(record.get("body"), str):
        return "'body' must be the request body as a string"
    if record.get("image") is not None and not isinstance(record["image"], str):
        return "'image' must be a string or null"
    return None


def _gateway_of(body: list) -> str | None:
    head = body[0] if body else None
    if isinstance(head, dict) and head.get("type") == "Gateway" and isinstance(head.get("mac"), str):
        return normalise_mac(head["mac"])
    return None


def _reading_reasons(elements: dict[str, pd.Series], is_object: np.ndarray, settings: ParseSettings,
                     site: Site, span: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray, pd.Series]:
    """Per reading: the index of its reason in READING_REASONS plus one (0 = accepted), a detail,
    the parsed t and the normalised beacon MAC. The first reason that applies wins."""
    n = len(is_object)
    reason = np.zeros(n, dtype=np.int8)
    detail = np.full(n, None, dtype=object)

    def flag(mask, why, what):
        if not mask.any():
            return
        new = mask & (reason == 0)
        reason[new] = READING_REASONS.index(why) + 1
        detail[new] = what if isinstance(what, str) else np.asarray(what, dtype=object)[new]

    flag(~is_object, READING_NOT_OBJECT, "the element is not a JSON object")
    expected = {"timestamp": str, "type": str, "mac": str, "rssi": int}
    well_typed = {name: is_type(elements[name], kind) for name, kind in expected.items()}
    for name, ok in well_typed.items():
        if not ok.all():
            flag(elements[name].isna().to_numpy(), MISSING_FIELD, f"no '{name}'")
    for name, ok in well_typed.items():
        what = "an integer (dBm)" if name == "rssi" else "a string"
        flag(~ok, MISTYPED_FIELD, f"'{name}' must be {what}")

    beacon = valid_macs(elements["mac"])
    flag(beacon.isna().to_numpy(), BAD_MAC, "'mac' must be 12 hex digits")

    rssi = pd.to_numeric(elements["rssi"].where(well_typed["rssi"]), errors="coerce")
    out_of_range = ((rssi < settings.rssi_min_dbm) | (rssi > settings.rssi_max_dbm)).to_numpy()
    if out_of_range.any():
        flag(out_of_range, RSSI_OUT_OF_RANGE,
             "rssi " + rssi.astype("string").fillna("") +
             f" dBm outside [{settings.rssi_min_dbm}, {settings.rssi_max_dbm}]")

    t = to_utc_ns(elements["timestamp"])
    flag(t == NAT, BAD_TIMESTAMP, "'timestamp' is not an ISO-8601 time")
    start, end = span
    flag((t < start) | (t > end), OUTSIDE_SESSION, "timestamp outside the session's span")

    known = {b.mac for b in site.beacons}
    flag(~beacon.isin(known).to_numpy(), UNKNOWN_BEACON, "beacon MAC not listed in site.json")
    return reason, detail, t, beacon


def _image_checks(images: pd.DataFrame, session_dir: Path) -> pd.DataFrame:
    """Cheap integrity check per named image: present, non-empty, JPEG start and end markers."""
    exists, readable = [], []
    for name in images["image"]:
        path = session_dir / name
        ok_file = path.is_file()
        exists.append(ok_file)
        ok = False
        if ok_file and path.stat().st_size > 4:
            with open(path, "rb") as f:
                head = f.read(2)
                f.seek(-2, 2)
                ok = head == b"\xff\xd8" and f.read(2) == b"\xff\xd9"
        readable.append(ok)
    return images.assign(exists=exists, readable=readable)


@contextlib.contextmanager
def _gc_paused():
    """Decoding creates millions of small objects and no cycles; collecting them mid-way only costs."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def parse_lines(lines: list[str], session: str, site: Site, session_span: tuple[int, int | None],
                settings: ParseSettings = ParseSettings(), session_dir: Path | None = None) -> ParseResult:
    """Parse the text lines of one payloads.jsonl. `session_dir` enables the image checks."""
    with _gc_paused():
        return _parse_lines(lines, session, site, session_span, settings, session_dir)


def _parse_lines(lines, session, site, session_span, settings, session_dir) -> ParseResult:
    quarantine = _Quarantine(session)
    gateways = {g.mac for g in site.gateways}
    seen_bodies: set[tuple[str, str]] = set()
    seen_seqs: set[int] = set()
    kept_lines: tuple[list, ...] = ([], [], [], [], [])
    kept_bodies = []
    line_reasons: dict[str, int] = dict.fromkeys(LINE_REASONS, 0)

    for number, raw in enumerate(lines, start=1):
        def reject(reason, detail, seq=None):
            line_reasons[reason] += 1
            quarantine.add_line(number, seq, reason, detail, raw)

        try:
            record = json.loads(raw)
        except json.JSONDecodeError as err:
            reject(LINE_NOT_JSON, f"line {number} is not JSON: {err.msg} at column {err.colno}")
            continue
        problem = _line_fields(record)
        if problem:
            reject(LINE_BAD_FIELDS, problem, record.get("seq") if isinstance(record, dict)
                   and type(record.get("seq")) is int else None)
            continue
        seq = record["seq"]
        try:
            body = json.loads(record["body"])
        except json.JSONDecodeError as err:
            reject(BODY_NOT_JSON, f"body is not JSON: {err.msg} at column {err.colno}", seq)
            continue
        if not isinstance(body, list):
            reject(BODY_NOT_ARRAY, f"body is a JSON {type(body).__name__}, not an array", seq)
            continue
        gateway = _gateway_of(body)
        if gateway is None:
            reject(NO_GATEWAY_ELEMENT, "element 0 must be the gateway ({'type': 'Gateway', 'mac': ...})", seq)
            continue
        if gateway not in gateways:
            reject(UNKNOWN_GATEWAY, f"gateway {gateway} is not listed in site.json", seq)
            continue
        if seq in seen_seqs:
            reject(DUPLICATE_SEQ, f"seq {seq} was already used by an earlier line", seq)
            continue
        fingerprint = (gateway, record["body"])
        if fingerprint in seen_bodies:
            reject(DUPLICATE_POST, f"the same body from gateway {gateway} was already received", seq)
            continue
        seen_seqs.add(seq)
        seen_bodies.add(fingerprint)
        for column, value in zip(kept_lines, (number, seq, gateway, record["received_at"], record.get("image"))):
            column.append(value)
        kept_bodies.append(body)

    posts = pd.DataFrame({name: pd.Series(values, dtype=object) for name, values in
                          zip(("line", "seq", "gateway", "received_at", "image"), kept_lines)})
    posts = posts.astype({"line": "int64", "seq": "int64"})
    posts["received_at"] = to_utc_ns(posts["received_at"])
    bad_time = posts["received_at"] == NAT
    for row in posts[bad_time].itertuples():
        line_reasons[LINE_BAD_FIELDS] += 1
        quarantine.add_line(row.line, row.seq, LINE_BAD_FIELDS, "'received_at' is not an ISO-8601 time",
                            lines[row.line - 1])
    keep = ~bad_time.to_numpy()
    posts = posts[keep].reset_index(drop=True)
    kept_bodies = [b for b, k in zip(kept_bodies, keep) if k]

    start, end = session_span
    if end is None:  # still recording, or the collector died: the last arrival bounds the session
        end = int(posts["received_at"].max()) if len(posts) else start
    slack = int(settings.session_slack_s * 1e9)
    span = (start - slack, end + slack)

    counts = np.fromiter((len(b) - 1 for b in kept_bodies), dtype=np.int64, count=len(kept_bodies))
    elements = [e for b in kept_bodies for e in b[1:]]
    try:  # fast path: every element is an object
        columns = {name: [e.get(name) for e in elements] for name in READING_FIELDS}
        is_object = np.ones(len(elements), dtype=bool)
    except AttributeError:
        is_object = np.fromiter((type(e) is dict for e in elements), dtype=bool, count=len(elements))
        objects = [e if ok else {} for e, ok in zip(elements, is_object)]
        columns = {name: [e.get(name) for e in objects] for name in READING_FIELDS}
    frame = {name: pd.Series(values, dtype=object) for name, values in columns.items()}
    post_index = np.repeat(np.arange(len(posts)), counts)
    element_index = np.arange(len(elements)) - np.repeat(np.cumsum(counts) - counts, counts) + 1
    reason, detail, t, beacon = _reading_reasons(frame, is_object, settings, site, span)

    accepted = reason == 0
    rejected = ~accepted
    if rejected.any():
        idx = post_index[rejected]
        quarantine.add_readings(pd.DataFrame({
            "line": posts["line"].to_numpy()[idx], "seq": posts["seq"].to_numpy()[idx],
            "element": element_index[rejected],
            "reason": np.asarray(READING_REASONS, dtype=object)[reason[rejected] - 1],
            "detail": detail[rejected],
            "raw": [_compact_json(elements[i]) for i in np.flatnonzero(rejected)],
        }))
    idx = post_index[accepted]
    readings = pd.DataFrame({
        "session": session,
        "seq": posts["seq"].to_numpy()[idx],
        "gateway": posts["gateway"].to_numpy()[idx],
        "beacon": beacon[accepted].to_numpy(),
        "t": t[accepted],
        "rssi": pd.to_numeric(frame["rssi"][accepted]).to_numpy(),
        "image": posts["image"].to_numpy()[idx],
        "received_at": posts["received_at"].to_numpy()[idx],
    }).astype(READINGS_SCHEMA)

    codes, names = pd.factorize(posts["image"])  # posts without an image get code -1
    named = codes >= 0
    first_seen = np.full(len(names), np.iinfo(np.int64).max)
    np.minimum.at(first_seen, codes[named], posts["received_at"].to_numpy()[named])
    images = (pd.DataFrame({"image": np.asarray(names, dtype=object), "t": first_seen,
                            "posts": np.bincount(codes[named], minlength=len(names))})
              .sort_values(["t", "image"]).reset_index(drop=True))
    if session_dir is not None:
        images = _image_checks(images, session_dir)
    else:
        images = images.assign(exists=True, readable=True)
    images = images.astype(IMAGES_SCHEMA)

    reading_reasons = dict(zip(READING_REASONS, np.bincount(reason, minlength=len(READING_REASONS) + 1)[1:]))
    quarantined_lines = sum(line_reasons.values())
    report = {
        "session": session,
        "lines": {"total": len(lines), "accepted": len(posts), "quarantined": quarantined_lines,
                  "by_reason": line_reasons},
        "readings": {"total": len(elements), "accepted": int(accepted.sum()),
                     "quarantined": int(rejected.sum()),
                     "by_reason": {k: int(v) for k, v in reading_reasons.items()}},
        "images": {"named": len(images), "missing": images.loc[~images["exists"], "image"].tolist(),
                   "unreadable": images.loc[images["exists"] & ~images["readable"], "image"].tolist(),
                   "posts_without_image": int(posts["image"].isna().sum())},
        "reconciles": (len(posts) + quarantined_lines == len(lines)
                       and int(accepted.sum()) + int(rejected.sum()) == len(elements)),
    }
    return ParseResult(readings=readings, quarantine=quarantine.frame(), images=images, report=report)


def read_lines(path: Path) -> list[str]:
    """The lines of payloads.jsonl; undecodable bytes are kept (escaped) so they can be quarantined."""
    with open(path, encoding="utf-8", errors="backslashreplace", newline="\n") as f:
        return [line.rstrip("\r\n") for line in f if line.strip()]


def parse_session(payloads: Path | str, session_json: Path | str, site_json: Path | str,
                  settings: ParseSettings = ParseSettings(), session: str | None = None) -> ParseResult:
    payloads = Path(payloads)
    site = load_site(site_json)
    span = load_session_span(session_json)
    session = session or payloads.parent.name
    result = parse_lines(read_lines(payloads), session, site, span, settings, session_dir=payloads.parent)
    report = result.report
    log.info("%s: %d lines (%d quarantined), %d readings (%d quarantined)", payloads,
             report["lines"]["total"], report["lines"]["quarantined"],
             report["readings"]["total"], report["readings"]["quarantined"])
    for kind in ("missing", "unreadable"):
        if report["images"][kind]:
            log.warning("%s: %d images %s, their readings are kept (positions get interpolated): %s",
                        payloads.parent, len(report["images"][kind]), kind,
                        ", ".join(report["images"][kind][:10]))
    return result


def write_result(result: ParseResult, readings: Path | str, quarantine: Path | str,
                 images: Path | str, report: Path | str) -> None:
    for frame, path in ((result.readings, readings), (result.quarantine, quarantine),
                        (result.images, images)):
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        frame.to_parquet(path, index=False)
    Path(report).parent.mkdir(parents=True, exist_ok=True)
    Path(report).write_text(json.dumps(result.report, indent=2) + "\n")
