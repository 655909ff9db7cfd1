"""Decoding payloads.jsonl: lines and their bodies into typed columns, the same whichever path a line took.

Decoding is the cost. Arrow's C++ JSON reader decodes the lines and their bodies straight into
typed columns of the four reading fields (vendor fields are skipped unread). The few lines it cannot
read exactly as `json.loads` would (not JSON, mistyped fields, ...) are decoded in Python and brought
into the same columns, so every check after decoding (visrssi.parse.checks) is shared and works on
whole columns.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.json as pj

from visrssi.parse.reasons import BODY_NOT_ARRAY, BODY_NOT_JSON, LINE_BAD_FIELDS, LINE_NOT_JSON

# The fields a reading needs, with the JSON type each must have, in Python and in Arrow.
READING_FIELDS = {"timestamp": (str, pa.string()), "type": (str, pa.string()),
                  "mac": (str, pa.string()), "rssi": (int, pa.int64())}



NAT = np.iinfo(np.int64).min

# What Arrow reads of a line and of a body; fields not named here are skipped unread, and a value
# of another JSON type fails the read, so it never comes out coerced.
_GATEWAY_TYPE = pa.struct([("name", pa.string()), ("mac", pa.string())])
_LINE_TYPE = pa.struct([("seq", pa.int64()), ("received_at", pa.string()), ("image", pa.string()),
                        ("body", pa.large_string()), ("gateway", _GATEWAY_TYPE)])
_BODY_TYPE = pa.list_(pa.struct([(k, t) for k, (_, t) in READING_FIELDS.items()]))
# Each element of a body as columns: the fields (null where missing, null or mistyped), whether it is
# an object, and per field whether a value of the wrong JSON type was there.
_ELEMENTS_SCHEMA = pa.schema([("object", pa.bool_())] + [(k, t) for k, (_, t) in READING_FIELDS.items()]
                             + [(f"mistyped_{k}", pa.bool_()) for k in READING_FIELDS])
# Per decoded post; the body text stays in Arrow, where duplicates are found without hashing it in Python.
# `authenticated` is the MAC in the line's `gateway` key (the collector's authenticated gateway), or None.
_POST_DTYPES = {"line": "int64", "seq": "int64", "received_at": object, "image": object, "body": "string",
                "elements": "int64", "authenticated": object}


def to_utc_ns(text: pa.Array) -> np.ndarray:
    """ISO-8601 strings (with or without milliseconds) to UTC ns; nulls and anything else become NaT (min int)."""
    try:  # Arrow's C++ parser, when every time carries its zone ("Z" or "+00:00"), as gateways send
        stamps = text.cast(pa.timestamp("ns", tz="UTC"))
        return stamps.fill_null(pa.scalar(NAT, pa.timestamp("ns", tz="UTC"))).to_numpy().view("int64")
    except pa.ArrowInvalid:  # some time is naive or malformed: pandas reads naive as UTC, coerces the rest
        parsed = pd.to_datetime(text.to_numpy(zero_copy_only=False), format="ISO8601", utc=True, errors="coerce")
        return parsed.as_unit("ns").to_numpy(dtype="datetime64[ns]").view("int64")


# A time of day followed by its zone: Z, or an offset such as +01:00, +0100 or +01.
_WITH_ZONE = r"[T ]\d\d(:\d\d){0,2}([.,]\d+)?([Zz]|[+-]\d\d(:?\d\d)?)$"


def without_zone(text: pa.Array) -> np.ndarray:
    """Per time string: True where it names no zone (to_utc_ns reads those as UTC); False for nulls."""
    return pc.invert(pc.match_substring_regex(text, _WITH_ZONE)).fill_null(False).to_numpy(zero_copy_only=False)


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


def framed(prefix: str, texts: pa.Array | pa.ChunkedArray, suffix: str) -> pa.LargeStringArray:
    """prefix + text + suffix for every text, as one array; a null text is framed as JSON null."""
    prefix, suffix, nothing = (pa.scalar(s, pa.large_string()) for s in (prefix, suffix, ""))
    joined = pc.binary_join_element_wise(prefix, texts, suffix, nothing,
                                         null_handling="replace", null_replacement="null")
    return joined.combine_chunks() if isinstance(joined, pa.ChunkedArray) else joined


def _arrow_read(texts: pa.Array | pa.ChunkedArray, kind: pa.DataType) -> tuple[pa.Array, np.ndarray]:
    """What Arrow reads from each JSON text as `kind`, for the texts it can read, and a mask of those.
    Each text is framed as {"v": <text>} on an NDJSON row of its own: a text that is not one whole
    JSON value then fails its row, or makes a second record that the count catches, instead of
    merging with its neighbours."""
    table, ok = _read_rows(framed('{"v":', texts, "}\n"), pa.schema([("v", kind)]))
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
            & fields["received_at"].is_valid().to_numpy(zero_copy_only=False)
            # a `gateway` object without a MAC, too
            & ~pc.and_(fields["gateway"].is_valid(), pc.struct_field(fields["gateway"], "mac").is_null()).to_numpy(
                zero_copy_only=False))
    lists = lists.filter(fast[body_read])
    columns = [fields[k].filter(fast).to_numpy(zero_copy_only=False) for k in ("seq", "received_at", "image")]
    authenticated = pc.struct_field(fields["gateway"], "mac").filter(fast).to_numpy(zero_copy_only=False)
    posts = _posts([number[fast], *columns, fields["body"].filter(fast), pc.list_value_length(lists).to_numpy(),
                    authenticated])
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
    gateway = record.get("gateway")
    if gateway is not None and not (isinstance(gateway, dict) and isinstance(gateway.get("mac"), str)
                                    and isinstance(gateway.get("name", ""), (str, type(None)))):
        return "'gateway' must be null or {\"name\": <string>, \"mac\": <string>}"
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
        authenticated = (record.get("gateway") or {}).get("mac")
        for column, value in zip(columns, (number, seq, record["received_at"], record.get("image"),
                                           record["body"], len(body), authenticated)):
            column.append(value)
        elements.extend(body)
    return _posts(columns), _element_columns(elements), rejected


def decode(lines: list[str]) -> tuple[pd.DataFrame, pa.Table, list[tuple]]:
    """All decodable posts in line order with their body elements (see _POST_DTYPES and
    _ELEMENTS_SCHEMA), and the lines that fail to decode, as (line, seq, reason, detail). Arrow
    takes what it can; Python the rest."""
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




def read_lines(path) -> list[str]:
    """The lines of payloads.jsonl; undecodable bytes are kept (escaped) so they can be quarantined."""
    with open(path, encoding="utf-8", errors="backslashreplace", newline="\n") as f:
        return [line.rstrip("\r\n") for line in f if line.strip()]
