"""Parse throughput at paper scale, as a ratio to bare JSON decoding of the same lines.

7 sessions x 30 min, 5 gateways posting at 1 Hz, about 20 readings per body (~63,000 POSTs).
The decode limit is json.loads of every line and of its body: the least a Python parser must do. It
is measured twice: plain, as any loop over the lines runs, and with the garbage collector paused (as
parse pauses it), which is the stricter baseline. Parse decodes with Arrow's C++ reader on one
thread (the parse rule declares one), so both sides use one core.

    .venv/bin/python benchmarks/parse.py [--sessions 7] [--minutes 30] [--repeats 3]
"""

from __future__ import annotations

import argparse
import gc
import json

import numpy as np
import pandas as pd

from visrssi.contract.site import Beacon, Gateway, Site
from visrssi.core import config
from visrssi.parse import parse_lines
from visrssi.parse.settings import ParseSettings
from visrssi.testing.timing import fastest

START = pd.Timestamp("2026-12-01T10:00:00Z")


def make_site() -> Site:
    gateways = tuple(Gateway(mac=f"AC233FC001{i:02X}", name=f"gw{i + 1}") for i in range(5))
    beacons = tuple(Beacon(mac=f"AC233FA032{i:02X}", role="target" if i < 3 else "static")
                    for i in range(10))
    return Site(name="bench", gateways=gateways, beacons=beacons)


def make_lines(site: Site, seconds: int, rng: np.random.Generator) -> list[str]:
    """Minew JSON-LONG POSTs: each gateway once a second, ~20 readings of the 10 beacons."""
    lines = []
    seq = 0
    for second in range(seconds):
        for gw in site.gateways:
            seq += 1
            stamp = START + pd.Timedelta(seconds=second)
            body = [{"timestamp": stamp.strftime("%Y-%m-%dT%H:%M:%SZ"), "type": "Gateway",
                     "mac": gw.mac, "gatewayFree": 98, "gatewayLoad": 0.05}]
            for _ in range(rng.poisson(20)):
                beacon = site.beacons[rng.integers(len(site.beacons))]
                ms = int(rng.integers(0, 1000))
                body.append({"timestamp": (stamp + pd.Timedelta(milliseconds=ms)).strftime(
                                 "%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z",
                             "type": "iBeacon", "mac": beacon.mac, "bleName": "",
                             "ibeaconUuid": "E2C56DB5DFFB48D2B060D0F5A71096E0", "ibeaconMajor": 1,
                             "ibeaconMinor": 3, "rssi": int(rng.integers(-100, -40)),
                             "ibeaconTxPower": -59, "battery": 100})
            received = stamp + pd.Timedelta(milliseconds=int(rng.integers(100, 900)))
            lines.append(json.dumps({
                "seq": seq, "received_at": received.strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z",
                "gateway_hint": "10.0.0.21", "image": f"images/{second:06d}.jpg",
                "body": json.dumps(body, separators=(",", ":"))}))
    return lines


def decode_only(lines: list[str]) -> int:
    return sum(len(json.loads(json.loads(line)["body"])) - 1 for line in lines)


def decode_gc_paused(lines: list[str]) -> int:
    gc.disable()
    try:
        return decode_only(lines)
    finally:
        gc.enable()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=7)
    parser.add_argument("--minutes", type=float, default=30)
    parser.add_argument("--repeats", type=int, default=3, help="best of N runs for each timing")
    args = parser.parse_args()
    site = make_site()
    rng = np.random.default_rng(0)
    seconds = int(args.minutes * 60)
    sessions = [make_lines(site, seconds, rng) for _ in range(args.sessions)]
    span = (START.value, (START + pd.Timedelta(seconds=seconds)).value)
    posts = sum(map(len, sessions))
    settings = ParseSettings.from_config(config.load())

    timings = fastest(
        args.repeats,
        decode=lambda: sum(decode_only(lines) for lines in sessions),
        paused=lambda: sum(decode_gc_paused(lines) for lines in sessions),
        parse=lambda: sum(len(parse_lines(lines, f"s{i:02d}", site, span, settings).readings)
                          for i, lines in enumerate(sessions)))
    (readings, decode_s), (_, paused_s), (parsed, parse_s) = (timings[k] for k in ("decode", "paused", "parse"))
    assert parsed == readings, (parsed, readings)

    print(f"POSTs                 {posts:>12,d}")
    print(f"readings              {readings:>12,d}")
    print(f"decode limit          {readings / decode_s:>12,.0f} readings/s  ({decode_s:.2f} s)")
    print(f"  gc paused           {readings / paused_s:>12,.0f} readings/s  ({paused_s:.2f} s)")
    print(f"parse                 {readings / parse_s:>12,.0f} readings/s  ({parse_s:.2f} s)")
    print(f"parse / decode limit  {decode_s / parse_s:>12.2f} x  (goal >= 0.5)")
    print(f"  / gc-paused limit   {paused_s / parse_s:>12.2f} x")


if __name__ == "__main__":
    main()
