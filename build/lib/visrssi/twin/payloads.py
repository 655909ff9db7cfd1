"""Turn simulated receptions and uploads into payloads.jsonl lines: Minew JSON-LONG bodies, verbatim.

Each body is built as text, the way a gateway's firmware prints it: the gateway element first, then
one element per reading in the order heard. iBeacon readings carry the iBeacon fields; the others
are "Unknown" with the raw advertisement. Half the gateways print milliseconds, half do not.
"""

from __future__ import annotations

import json

import numpy as np

from visrssi.twin.radio import Receptions, SiteRadio, Uploads
from visrssi.twin.world import World

IBEACON_UUID = "E2C56DB5DFFB48D2B060D0F5A71096E0"
IBEACON_MAJOR = 1
IBEACON_TX_POWER = -59


def iso_times(start_ns: int, seconds: np.ndarray, millis: bool | np.ndarray) -> list[str]:
    """ISO-8601 UTC strings ("...Z") for offsets in seconds from `start_ns`, with or without ms."""
    ns = start_ns + np.round(np.asarray(seconds, float) * 1e9).astype(np.int64)
    whole, ms = np.divmod(ns // 1_000_000, 1000)
    # Format each distinct second once; there are far fewer seconds than readings.
    uniq, which = np.unique(whole, return_inverse=True)
    base = np.datetime_as_string(uniq.astype("datetime64[s]"), unit="s").tolist()
    flags = np.broadcast_to(np.asarray(millis, bool), ns.shape).tolist()
    return [f"{base[i]}.{m:03d}Z" if f else f"{base[i]}Z"
            for i, m, f in zip(which.tolist(), ms.tolist(), flags)]


def _reading_templates(site: SiteRadio) -> tuple[list[str], list[str]]:
    """Per emitter, the text of its element before and after the rssi value."""
    before, after = [], []
    for e, em in enumerate(site.emitters):
        if em.kind == "iBeacon":
            before.append(f'","type":"iBeacon","mac":"{em.mac}","bleName":"","ibeaconUuid":"{IBEACON_UUID}",'
                          f'"ibeaconMajor":{IBEACON_MAJOR},"ibeaconMinor":{em.minor},"rssi":')
            after.append(f',"ibeaconTxPower":{IBEACON_TX_POWER},"battery":{site.battery[e]}}}')
        else:
            # An Eddystone-UID advertisement whose instance id is the device's MAC.
            raw = f"0201060303AAFE1716AAFE00E8{em.mac[:10]}{em.mac}{em.mac[2:]}0000"
            before.append(f'","type":"Unknown","mac":"{em.mac}","bleName":"","rssi":')
            after.append(f',"rawData":"{raw}"}}')
    return before, after


def payload_lines(world: World, site: SiteRadio, receptions: Receptions, uploads: Uploads,
                  start_ns: int, image_names: list[str], frame_times_s: np.ndarray) -> list[str]:
    """One JSON text line per upload, in arrival order (seq 1, 2, ...)."""
    before, after = _reading_templates(site)
    stamps = iso_times(start_ns, receptions.t_gateway, site.reading_ms[receptions.gateway])
    rssi = receptions.rssi.astype(str)
    elements = [f'{{"timestamp":"{ts}{before[e]}{r}{after[e]}'
                for ts, e, r in zip(stamps, receptions.emitter.tolist(), rssi.tolist())]
    bounds = np.searchsorted(receptions.upload, np.arange(len(uploads.gateway) + 1))
    gw_stamps = iso_times(start_ns, uploads.t_gateway, False)
    received = iso_times(start_ns, uploads.received_at, True)
    frame = np.clip(np.searchsorted(frame_times_s, uploads.received_at, side="right") - 1,
                    0, len(image_names) - 1)
    lines = []
    for i, g in enumerate(uploads.gateway.tolist()):
        gw = world.gateways[g]
        head = (f'{{"timestamp":"{gw_stamps[i]}","type":"Gateway","mac":"{gw.mac}",'
                f'"gatewayFree":{uploads.free[i]},"gatewayLoad":{uploads.load[i]}}}')
        body = "[" + ",".join([head] + elements[bounds[i]:bounds[i + 1]]) + "]"
        lines.append(json.dumps({"seq": i + 1, "received_at": received[i], "gateway_hint": f"10.0.0.{21 + g}",
                                 "image": image_names[frame[i]], "body": body}))
    return lines
