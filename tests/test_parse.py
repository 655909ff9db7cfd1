"""Payload parsing: real-looking Minew JSON-LONG bodies, and one case per quarantine reason."""

import json
import shutil

import numpy as np
import pandas as pd
import pytest

from visrssi import parse
from visrssi.contract.site import SiteError, load_site
from visrssi.parse import parse_lines, parse_session
from visrssi.parse.settings import ParseSettings
from visrssi.testing.minew import FIXTURE, GW1, GW2, SPAN, STATIC, TARGET
from visrssi.testing.project import defaults


def gateway(mac=GW1, ts="2026-12-01T10:00:05Z"):
    return {"timestamp": ts, "type": "Gateway", "mac": mac, "gatewayFree": 98, "gatewayLoad": 0.05}


def ibeacon(mac=TARGET, rssi=-60, ts="2026-12-01T10:00:05.100Z", **extra):
    return {"timestamp": ts, "type": "iBeacon", "mac": mac, "bleName": "", "rssi": rssi,
            "ibeaconUuid": "E2C56DB5DFFB48D2B060D0F5A71096E0", "ibeaconMajor": 1, "ibeaconMinor": 3,
            "ibeaconTxPower": -59, "battery": 100, **extra}


def line(seq, body, received_at="2026-12-01T10:00:05.300Z", image="images/000005.jpg"):
    text = body if isinstance(body, str) else json.dumps(body, separators=(",", ":"))
    return json.dumps({"seq": seq, "received_at": received_at, "gateway_hint": "10.0.0.21",
                       "image": image, "body": text})


def run(lines, site, **settings):
    return parse_lines(lines, "fixture", site, SPAN, defaults(ParseSettings, **settings))


def test_real_minew_bodies_parse_with_vendor_fields_and_mac_spellings(tmp_path):
    session_dir = tmp_path / "fixture"
    shutil.copytree(FIXTURE, session_dir)
    (session_dir / "images").mkdir()
    (session_dir / "images" / "000001.jpg").write_bytes(b"\xff\xd8" + b"\0" * 10 + b"\xff\xd9")
    result = parse_session(session_dir / "payloads.jsonl", session_dir / "session.json",
                           session_dir / "site.json", defaults(ParseSettings))
    r = result.readings
    assert list(r.columns) == list(parse.READINGS_SCHEMA)
    assert len(r) == 4 and result.quarantine.empty
    assert set(r["gateway"]) == {GW1, GW2}  # "ac:23:3f:c0:01:eb" normalised
    assert set(r["beacon"]) == {TARGET, STATIC}
    assert r["rssi"].tolist() == [-67, -79, -81, -70]
    # timestamps with and without milliseconds
    assert r["t"].iloc[0] == pd.Timestamp("2026-12-01T10:00:01Z").value
    assert r["t"].iloc[1] == pd.Timestamp("2026-12-01T10:00:01.260Z").value
    assert r["received_at"].iloc[0] == pd.Timestamp("2026-12-01T10:00:01.234Z").value
    images = result.images.set_index("image")
    assert images.loc["images/000001.jpg", "posts"] == 2
    assert images.loc["images/000001.jpg", "readable"]
    assert not images.loc["images/000002.jpg", "exists"]
    # a missing image drops nothing, and is reported
    assert (r["image"] == "images/000002.jpg").sum() == 1
    assert result.report["images"]["missing"] == ["images/000002.jpg"]
    assert result.report["reconciles"]


LINE_CASES = {
    parse.LINE_NOT_JSON: ['{"seq": 1, "received_at": "2026-12-01T10:00:05Z", "body": "[' ],
    parse.LINE_BAD_FIELDS: [json.dumps({"seq": "1", "received_at": "x", "body": "[]"}),
                            line(1, [gateway(), ibeacon()], received_at="yesterday")],
    parse.BODY_NOT_JSON: [line(1, '[{"type": "Gateway", ')],
    parse.BODY_NOT_ARRAY: [line(1, {"type": "Gateway", "mac": GW1})],
    parse.NO_GATEWAY_ELEMENT: [line(1, [ibeacon()]), line(2, [])],
    parse.UNKNOWN_GATEWAY: [line(1, [gateway(mac="AC233FC0FFFF"), ibeacon()])],
    parse.DUPLICATE_POST: [line(1, [gateway(), ibeacon()]), line(2, [gateway(), ibeacon()])],
    parse.DUPLICATE_SEQ: [line(1, [gateway(), ibeacon()]), line(1, [gateway(), ibeacon(rssi=-61)])],
}


@pytest.mark.parametrize("reason", sorted(LINE_CASES))
def test_every_line_reason_is_quarantined_verbatim(site, reason):
    lines = LINE_CASES[reason]
    result = run(lines, site)
    q = result.quarantine[result.quarantine["reason"] == reason]
    assert len(q) >= 1
    assert (q["element"] == -1).all()
    assert set(q["raw"]).issubset(set(lines))  # verbatim, nothing rewritten
    assert result.report["lines"]["by_reason"][reason] == len(q)
    assert result.report["reconciles"]


READING_CASES = {
    parse.READING_NOT_OBJECT: [42],
    parse.MISSING_FIELD: [{k: v for k, v in ibeacon().items() if k != "rssi"}],
    parse.MISTYPED_FIELD: [ibeacon(rssi="-60"), ibeacon(rssi=-60.5), ibeacon(rssi=True), ibeacon(mac=17)],
    parse.BAD_MAC: [ibeacon(mac="AC233FA0320")],
    parse.RSSI_OUT_OF_RANGE: [ibeacon(rssi=-140), ibeacon(rssi=12), ibeacon(rssi=10**30)],
    parse.BAD_TIMESTAMP: [ibeacon(ts="2026-13-45T99:00:00Z")],
    parse.OUTSIDE_SESSION: [ibeacon(ts="2026-12-01T11:00:00Z")],
    parse.UNKNOWN_BEACON: [ibeacon(mac="112233445566")],
}


@pytest.mark.parametrize("reason", sorted(READING_CASES))
def test_every_reading_reason_is_quarantined_and_good_neighbours_kept(site, reason):
    bad = READING_CASES[reason]
    body = [gateway(), ibeacon(rssi=-55), *bad, ibeacon(mac=STATIC, rssi=-75)]
    result = run([line(7, body)], site)
    q = result.quarantine
    assert q["reason"].tolist() == [reason] * len(bad)
    assert q["element"].tolist() == list(range(2, 2 + len(bad)))
    assert (q["seq"] == 7).all() and (q["line"] == 1).all()
    assert result.readings["rssi"].tolist() == [-55, -75]
    assert result.report["readings"]["by_reason"][reason] == len(bad)
    assert result.report["reconciles"]


# Text Arrow's JSON reader would take although json.loads does not, or that could shift its rows:
# each must land in quarantine exactly as the Python path words it.
GOOD_BODY = json.dumps([gateway(), ibeacon()], separators=(",", ":"))
ARROW_TRAPS = {
    "Inf in a vendor field": ([line(1, GOOD_BODY.replace('"battery":100', '"battery":Inf'))], parse.BODY_NOT_JSON),
    "-NaN in a vendor field": ([line(1, GOOD_BODY.replace('"battery":100', '"battery":-NaN'))], parse.BODY_NOT_JSON),
    "body goes on after its array": ([line(1, GOOD_BODY + ',"k":[1]')], parse.BODY_NOT_JSON),
    "body goes on after a line break": ([line(1, GOOD_BODY + '\n,"k":1')], parse.BODY_NOT_JSON),
    "body is JSON null": ([line(1, "null")], parse.BODY_NOT_ARRAY),
    "line goes on after its object": ([line(1, GOOD_BODY)[:-1] + '}\r, "k": 1'], parse.LINE_NOT_JSON),
    "two lines glued": ([line(1, GOOD_BODY) + line(2, GOOD_BODY)], parse.LINE_NOT_JSON),
    "a line torn in two": ([line(1, GOOD_BODY)[:30], line(1, GOOD_BODY)[30:]], parse.LINE_NOT_JSON),
    "a blank line": (["  "], parse.LINE_NOT_JSON),
    "line is JSON null": (["null"], parse.LINE_BAD_FIELDS),
    "seq twice, the last a string": ([line(1, GOOD_BODY)[:-1] + ', "seq": "5"}'], parse.LINE_BAD_FIELDS),
}


@pytest.mark.parametrize("case", sorted(ARROW_TRAPS))
def test_text_only_arrow_would_read_is_quarantined_as_json_sees_it(site, case):
    bad, reason = ARROW_TRAPS[case]
    good = [line(100 + i, [gateway(ts=f"2026-12-01T10:00:{i:02d}Z"), ibeacon(rssi=-50 - i)]) for i in range(3)]
    lines = good[:1] + bad + good[1:]
    result = run(lines, site)
    assert result.quarantine["reason"].tolist() == [reason] * len(bad)
    assert result.quarantine["line"].tolist() == list(range(2, 2 + len(bad)))
    assert result.readings["rssi"].tolist() == [-50, -51, -52]
    assert result.report["reconciles"]


def test_nan_and_infinity_which_json_reads_are_kept(site):
    body = GOOD_BODY.replace('"battery":100', '"battery":NaN,"txPower":-Infinity')
    result = run([line(1, body)], site)
    assert result.quarantine.empty and len(result.readings) == 1


def test_large_seq_is_kept_exactly_beside_a_line_without_seq(site):
    big = 2**53 + 1  # not a float64: a column with a null must not pass through floats
    lines = [line(big, [gateway(), ibeacon()]), json.dumps({"received_at": "x", "body": "[]"})]
    assert run(lines, site).readings["seq"].tolist() == [big]


def test_arrow_and_python_paths_give_identical_tables(site, monkeypatch):
    rng = np.random.default_rng(5)
    odd = [42, None, {}, ibeacon(rssi="-60"), ibeacon(rssi=-60.0), ibeacon(rssi=-140),
           ibeacon(mac="ac:23:3f:a0:32:08"), ibeacon(mac="112233445566"), ibeacon(ts="2026-12-01T10:00:05.100"), ibeacon(bleName="caf\u00e9")]
    lines = []
    for seq in range(1, 120):
        body = [gateway(ts=f"2026-12-01T10:00:{seq % 60:02d}Z")]
        body += [ibeacon(rssi=int(rng.integers(-100, -40))) for _ in range(rng.integers(0, 4))]
        if rng.random() < 0.3:
            body.insert(1, odd[rng.integers(len(odd))])
        lines.append(line(seq, body, image=None if seq % 7 == 0 else f"images/{seq // 3:06d}.jpg"))
    lines[10:10] = [case_lines[0] for case_lines, _ in ARROW_TRAPS.values()] + [lines[3]]
    lines[20:20] = LINE_CASES[parse.LINE_BAD_FIELDS] + LINE_CASES[parse.UNKNOWN_GATEWAY]
    fast_lines = set(parse.decode._decode_with_arrow(lines)[0]["line"])
    assert 0.5 * len(lines) < len(fast_lines) < len(lines)  # both paths are exercised below
    both = run(lines, site)
    arrow = parse.decode._decode_with_arrow
    monkeypatch.setattr(parse.decode, "_decode_with_arrow", lambda lines: arrow([]))  # Arrow takes no line
    python_only = run(lines, site)
    for part in ("readings", "quarantine", "images"):
        pd.testing.assert_frame_equal(getattr(both, part), getattr(python_only, part))
    assert both.report == python_only.report
    assert set(both.quarantine["line"]) & fast_lines  # Arrow-decoded lines do get quarantined too


def test_rssi_range_follows_settings(site):
    body = [gateway(), ibeacon(rssi=-105)]
    assert len(run([line(1, body)], site).readings) == 1
    assert run([line(1, body)], site, rssi_min_dbm=-100).quarantine["reason"].tolist() == [
        parse.RSSI_OUT_OF_RANGE]


def test_counts_reconcile_on_a_messy_mix(site):
    rng = np.random.default_rng(3)
    lines = []
    for seq in range(1, 200):
        body = [gateway(ts=f"2026-12-01T10:00:{seq % 60:02d}Z")]
        for _ in range(rng.integers(0, 6)):
            body.append(ibeacon(rssi=int(rng.integers(-130, 5)),
                                ts=f"2026-12-01T10:00:{seq % 60:02d}.{rng.integers(0, 999):03d}Z"))
        lines.append(line(seq, body) if rng.random() > 0.1 else line(seq, "not json"))
    lines.append(lines[5])  # a re-delivered line
    result = run(lines, site)
    rep = result.report
    assert rep["lines"]["accepted"] + rep["lines"]["quarantined"] == len(lines)
    line_level = result.quarantine["element"] == -1
    assert line_level.sum() == rep["lines"]["quarantined"]
    assert (~line_level).sum() == rep["readings"]["quarantined"]
    assert len(result.readings) == rep["readings"]["accepted"]
    assert rep["readings"]["accepted"] + rep["readings"]["quarantined"] == rep["readings"]["total"]
    assert sum(rep["readings"]["by_reason"].values()) == rep["readings"]["quarantined"]
    assert sum(rep["lines"]["by_reason"].values()) == rep["lines"]["quarantined"]
    assert rep["reconciles"]


def test_end_time_missing_uses_last_arrival(tmp_path, site):
    session = {"session": "x", "start_time": "2026-12-01T10:00:00Z"}
    (tmp_path / "session.json").write_text(json.dumps(session))
    start, end = parse.load_session_span(tmp_path / "session.json")
    assert end is None
    late = [line(1, [gateway(), ibeacon(ts="2026-12-01T10:30:00Z")], received_at="2026-12-01T10:30:00.5Z")]
    assert len(parse_lines(late, "x", site, (start, end), defaults(ParseSettings)).readings) == 1


@pytest.mark.parametrize("content, message", [
    (None, "site.json not found"),
    ("{not json", "not valid JSON"),
    ('{"gateways": []}', "'gateways' must be a non-empty list"),
    ('{"gateways": [{"mac": "XYZ", "name": "gw1"}]}', "not a 12-hex-digit MAC"),
])
def test_broken_site_json_names_the_file(tmp_path, content, message):
    path = tmp_path / "site.json"
    if content is not None:
        path.write_text(content)
    with pytest.raises(SiteError, match=message) as err:
        load_site(path)
    assert str(path) in str(err.value)


def test_broken_session_json_names_the_file(tmp_path):
    path = tmp_path / "session.json"
    path.write_text('{"start_time": "soon"}')
    with pytest.raises(parse.SessionError, match="not an ISO-8601 time") as err:
        parse.load_session_span(path)
    assert str(path) in str(err.value)
