"""The checks of a session's decoded POSTs: which posts and readings are kept, and the reason for
each one quarantined (visrssi.parse.reasons); the image checks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc

from visrssi.contract.site import MAC, Site, normalise_mac
from visrssi.parse.decode import NAT, READING_FIELDS, framed, to_utc_ns
from visrssi.parse.reasons import (BAD_MAC, BAD_TIMESTAMP, DUPLICATE_POST, DUPLICATE_SEQ, GATEWAY_MISMATCH,
                                   MISSING_FIELD, MISTYPED_FIELD, NO_GATEWAY_ELEMENT, OUTSIDE_SESSION,
                                   READING_NOT_OBJECT, READING_REASONS, RSSI_OUT_OF_RANGE, UNKNOWN_BEACON,
                                   UNKNOWN_GATEWAY)
from visrssi.parse.writer import strings
from visrssi.parse.settings import ParseSettings


# One encoder for every quarantined element (json.dumps with options builds a new one per call).
_compact_json = json.JSONEncoder(separators=(",", ":")).encode


def valid_macs(macs: pa.Array) -> pd.Series:
    """Normalised MACs, NA where invalid. Works on the few distinct values, not every reading."""
    encoded = macs.dictionary_encode()
    normalised = (normalise_mac(m) for m in encoded.dictionary.to_pylist())
    return pd.Series(strings([m if MAC.fullmatch(m) else None for m in normalised], encoded.indices))


def gateway_of_posts(posts: pd.DataFrame, elements: pa.Table) -> tuple[np.ndarray, np.ndarray]:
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


def check_posts(posts: pd.DataFrame, in_body: np.ndarray, site: Site) -> tuple[np.ndarray, np.ndarray, list[tuple]]:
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


def reading_reasons(elements: pa.Table, settings: ParseSettings, site: Site,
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


def raw_elements(bodies: pd.Series, posts: np.ndarray, elements: np.ndarray) -> list[str]:
    """Quarantined elements, re-serialised compactly. Arrow kept only the four used fields, so each
    body with a quarantined element is decoded again here, once."""
    decoded: dict[int, list] = {}
    raw = []
    for post, element in zip(posts.tolist(), elements.tolist()):
        if post not in decoded:
            decoded[post] = json.loads(bodies.iat[post])
        raw.append(_compact_json(decoded[post][element]))
    return raw


def image_checks(images: pd.DataFrame, session_dir: Path) -> pd.DataFrame:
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
