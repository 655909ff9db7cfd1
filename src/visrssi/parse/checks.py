"""Checks and report of a session's decoded POSTs: what is kept, what is quarantined and why.

Every raw line and every reading in it ends in exactly one place: the readings table, or the
quarantine table with a reason (visrssi.parse.reasons). `ParseResult.report` reconciles the counts.
"""

from __future__ import annotations

import contextlib
import gc
import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc

from visrssi.parse.decode import NAT, READING_FIELDS, decode, framed, read_lines, to_utc_ns, without_zone
from visrssi.parse.reasons import (BAD_MAC, BAD_TIMESTAMP, DUPLICATE_POST, DUPLICATE_SEQ, GATEWAY_MISMATCH,
                                   LINE_BAD_FIELDS, LINE_REASONS, MISSING_FIELD, MISTYPED_FIELD,
                                   NO_GATEWAY_ELEMENT, OUTSIDE_SESSION, READING_NOT_OBJECT, READING_REASONS,
                                   RSSI_OUT_OF_RANGE, UNKNOWN_BEACON, UNKNOWN_GATEWAY)
from visrssi.contract.site import MAC, Site, load_site, normalise_mac, read_metadata
from visrssi.core.settings import StepSettings

log = logging.getLogger(__name__)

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
class ParseSettings(StepSettings):
    section: ClassVar[str] = "parse"
    rssi_min_dbm: int
    rssi_max_dbm: int
    session_slack_s: float


@dataclass
class ParseResult:
    readings: pd.DataFrame
    quarantine: pd.DataFrame
    images: pd.DataFrame
    report: dict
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


def _gateways(posts: pd.DataFrame, elements: pa.Table) -> tuple[np.ndarray, np.ndarray]:
    """Per post: the normalised MAC of its first Gateway element, wherever it stands in the body
    (None when it has none), and that element's index in the body (-1 when none)."""
    counts = posts["elements"].to_numpy()
    starts = np.cumsum(counts) - counts
    post_of = np.repeat(np.arange(len(posts)), counts)
    is_gateway = (elements["object"].to_numpy(zero_copy_only=False)
                  & pc.equal(elements["type"], "Gateway").fill_null(False).to_numpy(zero_copy_only=False)
                  & elements["mac"].is_valid().to_numpy(zero_copy_only=False))
    candidates = np.flatnonzero(is_gateway)
    posts_with, first = np.unique(post_of[candidates], return_index=True)
    heads = candidates[first]
    macs = np.full(len(posts), None, dtype=object)
    macs[posts_with] = [normalise_mac(m) for m in elements["mac"].take(heads).to_pylist()]
    index = np.full(len(posts), -1, dtype=np.int64)
    index[posts_with] = heads - starts[posts_with]
    return macs, index


def _check_posts(posts: pd.DataFrame, in_body: np.ndarray, site: Site) -> tuple[np.ndarray, np.ndarray, list[tuple]]:
    """Which decoded posts are kept, with the gateway each is attributed to (its Gateway element,
    else the collector's authenticated gateway), and the others as (line, seq, reason, detail).
    A duplicate is judged against the posts kept before it, in arrival order."""
    known = {g.mac for g in site.gateways}
    seen_seqs: set[int] = set()
    seen_bodies: set[tuple[str, int]] = set()
    keep = np.zeros(len(posts), dtype=bool)
    gateways = np.full(len(posts), None, dtype=object)
    rejected = []
    body_codes = pd.factorize(posts["body"])[0]  # the same code for the same text
    authenticated = [None if m is None else normalise_mac(m) for m in posts["authenticated"].tolist()]
    columns = (posts["line"].tolist(), posts["seq"].tolist(), body_codes.tolist(), in_body.tolist(), authenticated)
    for i, (number, seq, body, named, sender) in enumerate(zip(*columns)):
        gateway = named or sender
        if gateway is None:
            rejected.append((number, seq, NO_GATEWAY_ELEMENT,
                             "the body has no gateway element ({'type': 'Gateway', 'mac': ...}) and the line "
                             "names no authenticated gateway"))
        elif named and sender and named != sender:
            rejected.append((number, seq, GATEWAY_MISMATCH,
                             f"the body names gateway {named}, but gateway {sender} sent it (spoofed or misconfigured)"))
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
            gateways[i] = gateway
    return keep, gateways, rejected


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
        what = framed("rssi ", rssi.cast(pa.large_string()),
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
                settings: ParseSettings, session_dir: Path | None = None) -> ParseResult:
    """Parse the text lines of one payloads.jsonl. `session_dir` enables the image checks."""
    with _gc_paused():
        return _parse_lines(lines, session, site, session_span, settings, session_dir)


def _parse_lines(lines, session, site, session_span, settings, session_dir) -> ParseResult:
    quarantine = _Quarantine(session)
    line_reasons: dict[str, int] = dict.fromkeys(LINE_REASONS, 0)

    def reject(number, seq, reason, detail):
        line_reasons[reason] += 1
        quarantine.add_line(number, seq, reason, detail, lines[number - 1])

    posts, elements, undecodable = decode(lines)
    in_body, gateway_index = _gateways(posts, elements)
    keep, gateways, rejected_posts = _check_posts(posts, in_body, site)
    for entry in sorted(undecodable + rejected_posts):  # one per line, so this is line order
        reject(*entry)
    received_at = np.full(len(posts), NAT)
    received_at[keep] = to_utc_ns(pa.array(posts["received_at"].to_numpy()[keep], pa.string()))
    for i in np.flatnonzero(keep & (received_at == NAT)).tolist():
        reject(int(posts["line"].iat[i]), int(posts["seq"].iat[i]), LINE_BAD_FIELDS,
               "'received_at' is not an ISO-8601 time")
    keep &= received_at != NAT

    # Every element of a kept post is a reading, except its Gateway element.
    counts = posts["elements"].to_numpy()
    post_of = np.repeat(np.arange(len(posts)), counts)
    element_of = np.arange(len(post_of)) - (np.cumsum(counts) - counts)[post_of]
    is_reading = keep[post_of] & (element_of != gateway_index[post_of])
    readings_index = np.flatnonzero(is_reading)
    post_index = (np.cumsum(keep) - 1)[post_of[readings_index]]
    element_index = element_of[readings_index]
    posts, gateways, received_at = posts[keep].reset_index(drop=True), gateways[keep], received_at[keep]
    readings_elements = elements.take(readings_index)

    start, end = session_span
    if end is None:  # still recording, or the collector died: the last arrival bounds the session
        end = int(received_at.max()) if len(posts) else start
    slack = int(settings.session_slack_s * 1e9)
    reason, detail, t, beacon = _reading_reasons(readings_elements, settings, site, (start - slack, end + slack))
    # Real gateways send local times without a zone; to_utc_ns reads them as UTC, and the report counts them.
    naive = int((without_zone(readings_elements["timestamp"].combine_chunks()) & (t != NAT)).sum())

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
                     "by_reason": {k: int(v) for k, v in reading_reasons.items()},
                     "timestamps_without_zone_read_as_utc": naive},
        "images": {"named": len(images), "missing": images.loc[~images["exists"], "image"].tolist(),
                   "unreadable": images.loc[images["exists"] & ~images["readable"], "image"].tolist(),
                   "posts_without_image": int(pd.isna(image).sum())},
        "reconciles": (len(posts) + quarantined_lines == len(lines)
                       and int(accepted.sum()) + int(rejected.sum()) == len(reason)),
    }
    return ParseResult(readings=readings, quarantine=quarantine.frame(), images=images, report=report)


def parse_session(payloads: Path | str, session_json: Path | str, site_json: Path | str,
                  settings: ParseSettings, session: str | None = None) -> ParseResult:
    payloads = Path(payloads)
    site = load_site(site_json)
    span = load_session_span(session_json)
    session = session or payloads.parent.name
    result = parse_lines(read_lines(payloads), session, site, span, settings, session_dir=payloads.parent)
    report = result.report
    log.info("%s: %d lines (%d quarantined), %d readings (%d quarantined)", payloads,
             report["lines"]["total"], report["lines"]["quarantined"],
             report["readings"]["total"], report["readings"]["quarantined"])
    if report["readings"]["timestamps_without_zone_read_as_utc"]:
        log.warning("%s: %d reading timestamps name no zone and were read as UTC; if the gateways send local "
                    "time, set them to UTC", payloads, report["readings"]["timestamps_without_zone_read_as_utc"])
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