"""Parse a session's gateway POSTs (payloads.jsonl) into a tidy readings table.

Every raw line and every reading in it ends in exactly one place: the readings table, or the
quarantine table with a reason. `ParseResult.report` reconciles the counts.

Decoding is the cost. Arrow's C++ JSON reader decodes the lines and their bodies straight into
typed columns of the four reading fields (vendor fields are skipped unread). The few lines it cannot
read exactly as `json.loads` would (not JSON, mistyped fields, ...) are decoded in Python and brought
into the same columns, so every check after decoding is shared and works on whole columns.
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
import pyarrow.compute as pc
import pyarrow.json as pj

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

# The fields a reading needs, with the JSON type each must have, in Python and in Arrow.
READING_FIELDS = {"timestamp": (str, pa.string()), "type": (str, pa.string()),
                  "mac": (str, pa.string()), "rssi": (int, pa.int64())}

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

# What Arrow reads of a line and of a body; fields not named here are skipped unread, and a value
# of another JSON type fails the read, so it never comes out coerced.
_LINE_TYPE = pa.struct([("seq", pa.int64()), ("received_at", pa.string()), ("image", pa.string()),
                        ("body", pa.large_string())])
_BODY_TYPE = pa.list_(pa.struct([(k, t) for k, (_, t) in READING_FIELDS.items()]))
# Each element of a body as columns: the fields (null where missing, null or mistyped), whether it is
# an object, and per field whether a value of the wrong JSON type was there.
_ELEMENTS_SCHEMA = pa.schema([("object", pa.bool_())] + [(k, t) for k, (_, t) in READING_FIELDS.items()]
                             + [(f"mistyped_{k}", pa.bool_()) for k in READING_FIELDS])
# Per decoded post; the body text stays in Arrow, where duplicates are found without hashing it in Python.
_POST_DTYPES = {"line": "int64", "seq": "int64", "received_at": object, "image": object, "body": "string",
                "elements": "int64"}


def to_utc_ns(text: pa.Array) -> np.ndarray:
    """ISO-8601 strings (with or without milliseconds) to UTC ns; nulls and anything else become NaT (min int)."""
    try:  # Arrow's C++ parser, when every time carries its zone ("Z" or "+00:00"), as gateways send
        stamps = text.cast(pa.timestamp("ns", tz="UTC"))
        return stamps.fill_null(pa.scalar(NAT, pa.timestamp("ns", tz="UTC"))).to_numpy().view("int64")
    except pa.ArrowInvalid:  # some time is naive or malformed: pandas reads naive as UTC, coerces the rest
        parsed = pd.to_datetime(text.to_numpy(zero_copy_only=False), format="ISO8601", utc=True, errors="coerce")
        return parsed.as_unit("ns").to_numpy(dtype="datetime64[ns]").view("int64")


def _strings(values, index) -> pd.api.extensions.ExtensionArray:
    """values[index] as a pandas "string" array, built in Arrow (far faster than from Python objects)."""
    return pd.array(pa.array(values, pa.large_string()).take(index), dtype="string")


def valid_macs(macs: pa.Array) -> pd.Series:
    """Normalised MACs, NA where invalid. Works on the few distinct values, not every reading."""
    encoded = macs.dictionary_encode()
    normalised = (normalise_mac(m) for m in encoded.dictionary.to_pylist())
    return pd.Series(_strings([m if MAC.fullmatch(m) else None for m in normalised], encoded.indices))


def load_session_span(path: Path | str) -> tuple[int, int | None]:
    """(start, end) of a session in UTC ns from session.json; end is None while still recording."""
    path = Path(path)
    meta = read_metadata(path, SessionError, "session.json not found; each session folder needs one")
    if not isinstance(meta, dict) or not isinstance(meta.get("start_time"), str):
        raise SessionError(f"{path}: needs an ISO-8601 'start_time' (see docs/data-format.md)")
    times = [meta["start_time"], meta.get("end_time")]
    start, end = to_utc_ns(pa.array([t if isinstance(t, str) else None for t in times], pa.string()))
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


def _ranges(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """The indices start..start+length-1 of every range, concatenated."""
    return np.repeat(starts - (np.cumsum(lengths) - lengths), lengths) + np.arange(lengths.sum())


def _posts(columns) -> pd.DataFrame:
    """The decoded posts, one row per line: line number, seq, received_at, image, body text and the
    number of body elements (the elements themselves live in a table of their own)."""
    return pd.DataFrame({k: pd.Series(v, dtype=dtype) for (k, dtype), v in zip(_POST_DTYPES.items(), columns)})


def _ndjson(rows: pa.LargeStringArray) -> pa.Buffer:
    """The bytes of consecutive string rows (each already ending in a newline), without copying."""
    offsets = np.frombuffer(rows.buffers()[1], np.int64)[rows.offset:rows.offset + len(rows) + 1]
    return rows.buffers()[2].slice(offsets[0], offsets[-1] - offsets[0])


def _read_rows(rows: pa.LargeStringArray, schema: pa.Schema) -> tuple[pa.Table, np.ndarray]:
    """The records of NDJSON rows that Arrow reads one to a row, and a mask of those rows. A chunk
    that fails is split in eighths and retried, so a few bad rows cost a few small re-reads."""
    try:  # on one thread: the parse rule declares one, and Snakemake runs sessions side by side
        table = pj.read_json(pa.BufferReader(_ndjson(rows)), read_options=pj.ReadOptions(use_threads=False),
                             parse_options=pj.ParseOptions(explicit_schema=schema,
                                                           unexpected_field_behavior="ignore"))
        if table.num_rows == len(rows):
            return table, np.ones(len(rows), dtype=bool)
    except pa.ArrowInvalid:
        pass
    if len(rows) <= 1:
        return schema.empty_table(), np.zeros(len(rows), dtype=bool)
    bounds = np.linspace(0, len(rows), min(len(rows), 8) + 1).astype(int)
    parts = [_read_rows(rows.slice(a, b - a), schema) for a, b in zip(bounds[:-1], bounds[1:])]
    return pa.concat_tables([t for t, _ in parts]), np.concatenate([ok for _, ok in parts])


def _framed(prefix: str, texts: pa.Array | pa.ChunkedArray, suffix: str) -> pa.LargeStringArray:
    """prefix + text + suffix for every text, as one array; a null text is framed as JSON null."""
    prefix, suffix, nothing = (pa.scalar(s, pa.large_string()) for s in (prefix, suffix, ""))
    framed = pc.binary_join_element_wise(prefix, texts, suffix, nothing,
                                         null_handling="replace", null_replacement="null")
    return framed.combine_chunks() if isinstance(framed, pa.ChunkedArray) else framed


def _arrow_read(texts: pa.Array | pa.ChunkedArray, kind: pa.DataType) -> tuple[pa.Array, np.ndarray]:
    """What Arrow reads from each JSON text as `kind`, for the texts it can read, and a mask of those.
    Each text is framed as {"v": <text>} on an NDJSON row of its own: a text that is not one whole
    JSON value then fails its row, or makes a second record that the count catches, instead of
    merging with its neighbours."""
    table, ok = _read_rows(_framed('{"v":', texts, "}\n"), pa.schema([("v", kind)]))
    return table["v"].combine_chunks(), ok


def _unlike_json_loads(texts: pa.Array, closing: str) -> np.ndarray:
    """Per text: might Arrow's reader (RapidJSON) take it although json.loads rejects it? That is the
    Inf and -NaN literals, and a value that ends with `closing` and goes on (`{...},"k":v` reads as
    more keys of the frame, see _arrow_read). Such a line takes the Python path; a false alarm only
    costs speed. Each pattern starts with a literal, so RE2 skips ahead rather than visiting every byte."""
    patterns = ("Inf", "NaN", rf'\{closing}\s*,\s*"')
    found = [pc.match_substring_regex(texts, p).fill_null(False).to_numpy(zero_copy_only=False) for p in patterns]
    return np.logical_or.reduce(found)


def _decode_with_arrow(lines: list[str]) -> tuple[pd.DataFrame, pa.Table]:
    """Posts and their body elements for the lines Arrow reads exactly as json.loads would. Every
    line is read, and the ones to leave to Python are dropped afterwards: cheaper than cutting them
    out of the text first."""
    try:
        texts = pa.array(lines, pa.large_string())
    except UnicodeEncodeError:  # a lone surrogate: json.loads reads it, UTF-8 cannot carry it
        return _posts([[]] * len(_POST_DTYPES)), _ELEMENTS_SCHEMA.empty_table()
    records, read = _arrow_read(texts, _LINE_TYPE)
    fields = dict(zip(_LINE_TYPE.names, records.flatten()))  # null where the line is JSON null
    lists, body_read = _arrow_read(fields["body"], _BODY_TYPE)
    is_array = np.zeros(len(records), dtype=bool)
    is_array[body_read] = lists.is_valid().to_numpy(zero_copy_only=False)  # JSON null is no array

    number = np.flatnonzero(read) + 1
    fast = (is_array & ~_unlike_json_loads(texts, "}")[number - 1] & ~_unlike_json_loads(fields["body"], "]")
            # a missing or null field is a quarantine reason, worded by the Python path
            & fields["seq"].is_valid().to_numpy(zero_copy_only=False)
            & fields["received_at"].is_valid().to_numpy(zero_copy_only=False))
    lists = lists.filter(fast[body_read])
    columns = [fields[k].filter(fast).to_numpy(zero_copy_only=False) for k in ("seq", "received_at", "image")]
    posts = _posts([number[fast], *columns, fields["body"].filter(fast), pc.list_value_length(lists).to_numpy()])
    elements = lists.flatten()
    mistyped = pa.array(np.zeros(len(elements), dtype=bool))
    return posts, pa.table([elements.is_valid(), *elements.flatten(), *[mistyped] * len(READING_FIELDS)],
                           schema=_ELEMENTS_SCHEMA)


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


def _element_columns(elements: list) -> pa.Table:
    """Python-decoded body elements as the columns Arrow's reader yields (see _ELEMENTS_SCHEMA)."""
    is_object = [type(e) is dict for e in elements]
    objects = [e if ok else {} for e, ok in zip(elements, is_object)]
    columns = {"object": is_object}
    for name, (kind, arrow_type) in READING_FIELDS.items():
        values = [e.get(name) for e in objects]
        typed = [type(v) is kind for v in values]  # exactly, so bool is no int
        kept = [v if ok else None for v, ok in zip(values, typed)]
        if kind is int:  # an int beyond int64 is out of any physical range anyway; clipped, Arrow holds it
            kept = [None if v is None else min(max(v, -2**63), 2**63 - 1) for v in kept]
        columns[name] = pa.array(kept, arrow_type)
        columns[f"mistyped_{name}"] = [v is not None and not ok for v, ok in zip(values, typed)]
    return pa.table(columns, schema=_ELEMENTS_SCHEMA)


def _decode_in_python(lines: list[str], numbers: np.ndarray) -> tuple[pd.DataFrame, pa.Table, list[tuple]]:
    """Posts and body elements of the given lines (1-based), decoded with json; and the lines that
    fail to decode, as (line, seq, reason, detail)."""
    columns: tuple[list, ...] = tuple([] for _ in _POST_DTYPES)
    elements, rejected = [], []
    for number in numbers.tolist():
        try:
            record = json.loads(lines[number - 1])
        except json.JSONDecodeError as err:
            rejected.append((number, None, LINE_NOT_JSON,
                             f"line {number} is not JSON: {err.msg} at column {err.colno}"))
            continue
        problem = _line_fields(record)
        if problem:
            seq = record.get("seq") if isinstance(record, dict) and type(record.get("seq")) is int else None
            rejected.append((number, seq, LINE_BAD_FIELDS, problem))
            continue
        seq = record["seq"]
        try:
            body = json.loads(record["body"])
        except json.JSONDecodeError as err:
            rejected.append((number, seq, BODY_NOT_JSON, f"body is not JSON: {err.msg} at column {err.colno}"))
            continue
        if not isinstance(body, list):
            rejected.append((number, seq, BODY_NOT_ARRAY, f"body is a JSON {type(body).__name__}, not an array"))
            continue
        for column, value in zip(columns, (number, seq, record["received_at"], record.get("image"),
                                           record["body"], len(body))):
            column.append(value)
        elements.extend(body)
    return _posts(columns), _element_columns(elements), rejected


def _decode(lines: list[str]) -> tuple[pd.DataFrame, pa.Table, list[tuple]]:
    """All decodable posts in line order with their elements (element 0 is the gateway's), and the
    lines that fail to decode. Arrow takes what it can; Python the rest."""
    posts, elements = _decode_with_arrow(lines)
    left = np.ones(len(lines), dtype=bool)
    left[posts["line"].to_numpy() - 1] = False
    if not left.any():
        return posts, elements, []
    more_posts, more_elements, rejected = _decode_in_python(lines, np.flatnonzero(left) + 1)
    posts = pd.concat([posts, more_posts], ignore_index=True)
    order = np.argsort(posts["line"].to_numpy(), kind="stable")
    counts = posts["elements"].to_numpy()
    starts = np.cumsum(counts) - counts
    elements = pa.concat_tables([elements, more_elements]).take(_ranges(starts[order], counts[order]))
    return posts.iloc[order].reset_index(drop=True), elements, rejected


def _gateways(posts: pd.DataFrame, elements: pa.Table) -> np.ndarray:
    """Per post: the normalised MAC of its gateway element (element 0), or None when there is none."""
    counts = posts["elements"].to_numpy()
    heads = elements.take((np.cumsum(counts) - counts)[counts > 0])
    head = iter(zip(*(heads[k].to_pylist() for k in ("object", "type", "mac"))))
    gateways = np.full(len(posts), None, dtype=object)
    for i in np.flatnonzero(counts).tolist():
        is_object, kind, mac = next(head)
        if is_object and kind == "Gateway" and mac is not None:
            gateways[i] = normalise_mac(mac)
    return gateways


def _check_posts(posts: pd.DataFrame, gateways: np.ndarray, site: Site) -> tuple[np.ndarray, list[tuple]]:
    """Which decoded posts are kept, and the others as (line, seq, reason, detail). A duplicate is
    judged against the posts kept before it, in arrival order."""
    known = {g.mac for g in site.gateways}
    seen_seqs: set[int] = set()
    seen_bodies: set[tuple[str, int]] = set()
    keep = np.zeros(len(posts), dtype=bool)
    rejected = []
    body_codes = pd.factorize(posts["body"])[0]  # the same code for the same text
    columns = (posts["line"].tolist(), posts["seq"].tolist(), body_codes.tolist(), gateways.tolist())
    for i, (number, seq, body, gateway) in enumerate(zip(*columns)):
        if gateway is None:
            rejected.append((number, seq, NO_GATEWAY_ELEMENT,
                             "element 0 must be the gateway ({'type': 'Gateway', 'mac': ...})"))
        elif gateway not in known:
            rejected.append((number, seq, UNKNOWN_GATEWAY, f"gateway {gateway} is not listed in site.json"))
        elif seq in seen_seqs:
            rejected.append((number, seq, DUPLICATE_SEQ, f"seq {seq} was already used by an earlier line"))
        elif (gateway, body) in seen_bodies:
            rejected.append((number, seq, DUPLICATE_POST,
                             f"the same body from gateway {gateway} was already received"))
        else:
            seen_seqs.add(seq)
            seen_bodies.add((gateway, body))
            keep[i] = True
    return keep, rejected


def _reading_reasons(elements: pa.Table, settings: ParseSettings, site: Site,
                     span: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray, pd.Series]:
    """Per reading: the index of its reason in READING_REASONS plus one (0 = accepted), a detail,
    the parsed t and the normalised beacon MAC. The first reason that applies wins."""
    column = {name: elements[name].combine_chunks() for name in elements.column_names}
    n = elements.num_rows
    reason = np.zeros(n, dtype=np.int8)
    detail = np.full(n, None, dtype=object)

    def flag(mask, why, what):
        if not mask.any():
            return
        new = mask & (reason == 0)
        reason[new] = READING_REASONS.index(why) + 1
        detail[new] = what if isinstance(what, str) else what[new]

    flag(~column["object"].to_numpy(zero_copy_only=False), READING_NOT_OBJECT, "the element is not a JSON object")
    mistyped = {name: column[f"mistyped_{name}"].to_numpy(zero_copy_only=False) for name in READING_FIELDS}
    for name in READING_FIELDS:
        missing = column[name].is_null().to_numpy(zero_copy_only=False) & ~mistyped[name]
        flag(missing, MISSING_FIELD, f"no '{name}'")
    for name in READING_FIELDS:
        what = "an integer (dBm)" if name == "rssi" else "a string"
        flag(mistyped[name], MISTYPED_FIELD, f"'{name}' must be {what}")

    beacon = valid_macs(column["mac"])
    flag(beacon.isna().to_numpy(), BAD_MAC, "'mac' must be 12 hex digits")

    rssi = column["rssi"]
    out_of_range = pc.or_(pc.less(rssi, settings.rssi_min_dbm), pc.greater(rssi, settings.rssi_max_dbm))
    out_of_range = out_of_range.fill_null(False).to_numpy(zero_copy_only=False)
    if out_of_range.any():
        what = _framed("rssi ", rssi.cast(pa.large_string()),
                       f" dBm outside [{settings.rssi_min_dbm}, {settings.rssi_max_dbm}]")
        flag(out_of_range, RSSI_OUT_OF_RANGE, what.to_numpy(zero_copy_only=False))

    t = to_utc_ns(column["timestamp"])
    flag(t == NAT, BAD_TIMESTAMP, "'timestamp' is not an ISO-8601 time")
    start, end = span
    flag((t < start) | (t > end), OUTSIDE_SESSION, "timestamp outside the session's span")

    known = {b.mac for b in site.beacons}
    flag(~beacon.isin(known).to_numpy(dtype=bool, na_value=False), UNKNOWN_BEACON,
         "beacon MAC not listed in site.json")
    return reason, detail, t, beacon


def _raw_elements(bodies: pd.Series, posts: np.ndarray, elements: np.ndarray) -> list[str]:
    """Quarantined elements, re-serialised compactly. Arrow kept only the four used fields, so each
    body with a quarantined element is decoded again here, once."""
    decoded: dict[int, list] = {}
    raw = []
    for post, element in zip(posts.tolist(), elements.tolist()):
        if post not in decoded:
            decoded[post] = json.loads(bodies.iat[post])
        raw.append(_compact_json(decoded[post][element]))
    return raw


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
    """Decoding creates many small objects and no cycles; collecting them mid-way only costs."""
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
    line_reasons: dict[str, int] = dict.fromkeys(LINE_REASONS, 0)

    def reject(number, seq, reason, detail):
        line_reasons[reason] += 1
        quarantine.add_line(number, seq, reason, detail, lines[number - 1])

    posts, elements, undecodable = _decode(lines)
    gateways = _gateways(posts, elements)
    keep, rejected_posts = _check_posts(posts, gateways, site)
    for entry in sorted(undecodable + rejected_posts):  # one per line, so this is line order
        reject(*entry)
    received_at = np.full(len(posts), NAT)
    received_at[keep] = to_utc_ns(pa.array(posts["received_at"].to_numpy()[keep], pa.string()))
    for i in np.flatnonzero(keep & (received_at == NAT)).tolist():
        reject(int(posts["line"].iat[i]), int(posts["seq"].iat[i]), LINE_BAD_FIELDS,
               "'received_at' is not an ISO-8601 time")
    keep &= received_at != NAT

    counts = posts["elements"].to_numpy()
    starts = (np.cumsum(counts) - counts)[keep]
    counts = counts[keep] - 1  # the readings follow the gateway element
    posts, gateways, received_at = posts[keep].reset_index(drop=True), gateways[keep], received_at[keep]
    readings_index = _ranges(starts + 1, counts)
    post_index = np.repeat(np.arange(len(posts)), counts)
    element_index = readings_index - starts[post_index]
    readings_elements = elements.take(readings_index)

    start, end = session_span
    if end is None:  # still recording, or the collector died: the last arrival bounds the session
        end = int(received_at.max()) if len(posts) else start
    slack = int(settings.session_slack_s * 1e9)
    reason, detail, t, beacon = _reading_reasons(readings_elements, settings, site, (start - slack, end + slack))

    line, seq, image = posts["line"].to_numpy(), posts["seq"].to_numpy(), posts["image"].to_numpy()
    accepted = reason == 0
    rejected = ~accepted
    if rejected.any():
        idx = post_index[rejected]
        quarantine.add_readings(pd.DataFrame({
            "line": line[idx], "seq": seq[idx], "element": element_index[rejected],
            "reason": np.asarray(READING_REASONS, dtype=object)[reason[rejected] - 1],
            "detail": detail[rejected],
            "raw": _raw_elements(posts["body"], idx, element_index[rejected]),
        }))
    idx = post_index[accepted]
    readings = pd.DataFrame({
        "session": _strings([session], np.zeros(len(idx), dtype=np.int64)),
        "seq": seq[idx],
        "gateway": _strings(gateways, idx),
        "beacon": beacon[accepted].array,
        "t": t[accepted],
        "rssi": readings_elements["rssi"].filter(accepted).to_numpy(),
        "image": _strings(image, idx),
        "received_at": received_at[idx],
    }).astype(READINGS_SCHEMA)

    codes, names = pd.factorize(image)  # posts without an image get code -1
    named = codes >= 0
    first_seen = np.full(len(names), np.iinfo(np.int64).max)
    np.minimum.at(first_seen, codes[named], received_at[named])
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
        "readings": {"total": len(reason), "accepted": int(accepted.sum()),
                     "quarantined": int(rejected.sum()),
                     "by_reason": {k: int(v) for k, v in reading_reasons.items()}},
        "images": {"named": len(images), "missing": images.loc[~images["exists"], "image"].tolist(),
                   "unreadable": images.loc[images["exists"] & ~images["readable"], "image"].tolist(),
                   "posts_without_image": int(pd.isna(image).sum())},
        "reconciles": (len(posts) + quarantined_lines == len(lines)
                       and int(accepted.sum()) + int(rejected.sum()) == len(reason)),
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
