"""The parse step: a session's payloads.jsonl, decoded and checked, into the readings, images and
quarantine tables and a report whose counts reconcile (every raw line and reading ends in exactly
one place)."""

from __future__ import annotations

import contextlib
import gc
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from visrssi.contract.site import Site, load_site, read_metadata
from visrssi.parse.checks import check_posts, gateway_of_posts, image_checks, raw_elements, reading_reasons
from visrssi.parse.settings import ParseSettings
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


@dataclass
class _Posts:
    """The accepted posts (one row each), and where each reading element came from."""
    posts: pd.DataFrame
    gateways: np.ndarray
    received_at: np.ndarray
    elements: pa.Table      # the reading elements, one row each
    post_index: np.ndarray  # per reading: its row in `posts`
    element_index: np.ndarray  # per reading: its place in the post's JSON array


def _parse_lines(lines, session, site, session_span, settings, session_dir) -> ParseResult:
    quarantine = Quarantine(session)
    line_reasons: dict[str, int] = dict.fromkeys(LINE_REASONS, 0)

    def reject(number, seq, reason, detail):
        line_reasons[reason] += 1
        quarantine.add_line(number, seq, reason, detail, lines[number - 1])

    kept = _accepted_posts(lines, site, reject)
    start, end = session_span
    if end is None:  # still recording, or the collector died: the last arrival bounds the session
        end = int(kept.received_at.max()) if len(kept.posts) else start
    slack = int(settings.session_slack_s * 1e9)
    reason, detail, t, beacon = reading_reasons(kept.elements, settings, site, (start - slack, end + slack))
    accepted = reason == 0
    if not accepted.all():
        _quarantine_readings(quarantine, kept, ~accepted, reason, detail)
    readings = _readings_table(session, kept, accepted, t, beacon)
    images = _images_table(kept, session_dir)
    # Real gateways send local times without a zone; to_utc_ns reads them as UTC, and the report counts them.
    naive = int((without_zone(kept.elements["timestamp"].combine_chunks()) & (t != NAT)).sum())
    report = _report(session, len(lines), line_reasons, len(kept.posts), reason, naive, images,
                     kept.posts["image"].to_numpy())
    return ParseResult(readings=readings, quarantine=quarantine.frame(), images=images, report=report)


def _accepted_posts(lines: list[str], site: Site, reject) -> _Posts:
    """Decode the lines and keep the posts that pass the line checks; `reject` gets every other
    line, in line order."""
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
    readings_index = np.flatnonzero(keep[post_of] & (element_of != gateway_index[post_of]))
    return _Posts(posts=posts[keep].reset_index(drop=True), gateways=gateways[keep],
                  received_at=received_at[keep], elements=elements.take(readings_index),
                  post_index=(np.cumsum(keep) - 1)[post_of[readings_index]],
                  element_index=element_of[readings_index])


def _quarantine_readings(quarantine: Quarantine, kept: _Posts, rejected: np.ndarray, reason: np.ndarray,
                         detail: np.ndarray) -> None:
    idx = kept.post_index[rejected]
    quarantine.add_readings(pd.DataFrame({
        "line": kept.posts["line"].to_numpy()[idx], "seq": kept.posts["seq"].to_numpy()[idx],
        "element": kept.element_index[rejected],
        "reason": np.asarray(READING_REASONS, dtype=object)[reason[rejected] - 1],
        "detail": detail[rejected],
        "raw": raw_elements(kept.posts["body"], idx, kept.element_index[rejected]),
    }))


def _readings_table(session: str, kept: _Posts, accepted: np.ndarray, t: np.ndarray, beacon) -> pd.DataFrame:
    idx = kept.post_index[accepted]
    return pd.DataFrame({
        "session": strings([session], np.zeros(len(idx), dtype=np.int64)),
        "seq": kept.posts["seq"].to_numpy()[idx],
        "gateway": strings(kept.gateways, idx),
        "beacon": beacon[accepted].array,
        "t": t[accepted],
        "rssi": kept.elements["rssi"].filter(accepted).to_numpy(),
        "image": strings(kept.posts["image"].to_numpy(), idx),
        "received_at": kept.received_at[idx],
    }).astype(READINGS_SCHEMA)


def _images_table(kept: _Posts, session_dir: Path | None) -> pd.DataFrame:
    """Each image the posts name, first seen at its earliest post; checked on disk when
    `session_dir` is given."""
    codes, names = pd.factorize(kept.posts["image"].to_numpy())  # posts without an image get code -1
    named = codes >= 0
    first_seen = np.full(len(names), np.iinfo(np.int64).max)
    np.minimum.at(first_seen, codes[named], kept.received_at[named])
    images = (pd.DataFrame({"image": np.asarray(names, dtype=object), "t": first_seen,
                            "posts": np.bincount(codes[named], minlength=len(names))})
              .sort_values(["t", "image"]).reset_index(drop=True))
    if session_dir is not None:
        images = image_checks(images, session_dir)
    else:
        images = images.assign(exists=True, readable=True)
    return images.astype(IMAGES_SCHEMA)


def _report(session: str, total_lines: int, line_reasons: dict[str, int], accepted_lines: int,
            reason: np.ndarray, naive: int, images: pd.DataFrame, post_images: np.ndarray) -> dict:
    """The step's counts; `reconciles` says every line and every reading ended in one place."""
    accepted, rejected = int((reason == 0).sum()), int((reason != 0).sum())
    by_reason = np.bincount(reason, minlength=len(READING_REASONS) + 1)[1:]
    quarantined_lines = sum(line_reasons.values())
    return {
        "session": session,
        "lines": {"total": total_lines, "accepted": accepted_lines, "quarantined": quarantined_lines,
                  "by_reason": line_reasons},
        "readings": {"total": len(reason), "accepted": accepted, "quarantined": rejected,
                     "by_reason": {k: int(v) for k, v in zip(READING_REASONS, by_reason)},
                     "timestamps_without_zone_read_as_utc": naive},
        "images": {"named": len(images), "missing": images.loc[~images["exists"], "image"].tolist(),
                   "unreadable": images.loc[images["exists"] & ~images["readable"], "image"].tolist(),
                   "posts_without_image": int(pd.isna(post_images).sum())},
        "reconciles": accepted_lines + quarantined_lines == total_lines and accepted + rejected == len(reason),
    }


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
