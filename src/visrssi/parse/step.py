"""The parse step: a session's payloads.jsonl, decoded and checked, into the readings, images and
quarantine tables and a report whose counts reconcile (every raw line and reading ends in exactly
one place)."""

from __future__ import annotations

import contextlib
import gc
import logging
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from visrssi.contract.site import Site, load_site, read_metadata
from visrssi.parse.checks import (ParseSettings, check_posts, gateway_of_posts, image_checks, raw_elements,
                                  reading_reasons)
from visrssi.parse.decode import NAT, decode, read_lines, to_utc_ns, without_zone
from visrssi.parse.reasons import LINE_BAD_FIELDS, LINE_REASONS, READING_REASONS
from visrssi.parse.writer import IMAGES_SCHEMA, READINGS_SCHEMA, ParseResult, Quarantine, strings, write_result

log = logging.getLogger(__name__)


class SessionError(ValueError):
    """A session's metadata is missing or broken."""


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
    quarantine = Quarantine(session)
    line_reasons: dict[str, int] = dict.fromkeys(LINE_REASONS, 0)

    def reject(number, seq, reason, detail):
        line_reasons[reason] += 1
        quarantine.add_line(number, seq, reason, detail, lines[number - 1])

    posts, elements, undecodable = decode(lines)
    in_body, gateway_index = gateway_of_posts(posts, elements)
    keep, gateways, rejected_posts = check_posts(posts, in_body, site)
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
    reason, detail, t, beacon = reading_reasons(readings_elements, settings, site, (start - slack, end + slack))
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
            "raw": raw_elements(posts["body"], idx, element_index[rejected]),
        }))
    idx = post_index[accepted]
    readings = pd.DataFrame({
        "session": strings([session], np.zeros(len(idx), dtype=np.int64)),
        "seq": seq[idx],
        "gateway": strings(gateways, idx),
        "beacon": beacon[accepted].array,
        "t": t[accepted],
        "rssi": readings_elements["rssi"].filter(accepted).to_numpy(),
        "image": strings(image, idx),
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
        images = image_checks(images, session_dir)
    else:
        images = images.assign(exists=True, readable=True)
    images = images.astype(IMAGES_SCHEMA)

    readings_by_reason = dict(zip(READING_REASONS, np.bincount(reason, minlength=len(READING_REASONS) + 1)[1:]))
    quarantined_lines = sum(line_reasons.values())
    report = {
        "session": session,
        "lines": {"total": len(lines), "accepted": len(posts), "quarantined": quarantined_lines,
                  "by_reason": line_reasons},
        "readings": {"total": len(reason), "accepted": int(accepted.sum()),
                     "quarantined": int(rejected.sum()),
                     "by_reason": {k: int(v) for k, v in readings_by_reason.items()},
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


def main(payloads: Path | str, session_json: Path | str, site_json: Path | str, settings: ParseSettings,
         session: str, readings: Path | str, quarantine: Path | str, images: Path | str, report: Path | str) -> None:
    """The rule's job: parse the session and write its four outputs."""
    result = parse_session(payloads, session_json, site_json, settings, session)
    write_result(result, readings=readings, quarantine=quarantine, images=images, report=report)
