"""Gateway quirks seen in real Minew bodies: where the Gateway element stands, bodies without one,
spoofed gateways, times without a zone, readings stamped after their gateway element."""

import json

import pandas as pd
import pytest

from visrssi import parse
from visrssi.parse import parse_lines
from visrssi.parse.settings import ParseSettings
from visrssi.testing.minew import GW1, GW2, SPAN, STATIC, TARGET
from visrssi.testing.project import defaults


def gateway_2017(mac=GW1, ts="2026-12-01T10:00:20Z"):
    """The Gateway element as 2017 firmware writes it: keys in another order, load and free memory."""
    return {"gatewayLoad": 0.35, "gatewayFree": 94, "type": "Gateway", "mac": mac, "timestamp": ts}


def s1_sensor(mac=STATIC, rssi=-55, ts="2026-12-01T10:00:21Z"):
    """A Minew S1 temperature and humidity frame, stamped a second after its Gateway element."""
    return {"rssi": rssi, "bleName": "S1", "temperature": 27.1, "humidity": 57.91, "type": "S1",
            "battery": 100, "mac": mac, "timestamp": ts}


def unknown_frame(mac=TARGET, rssi=-63, ts="2026-12-01T10:00:21Z"):
    return {"rssi": rssi, "bleName": "", "rawData": "0201060303E1FF0D16E1FFA1026401FA31A03F23AC",
            "type": "Unknown", "mac": mac, "timestamp": ts}


def line(seq, body, authenticated=None, received_at="2026-12-01T10:00:21.400Z"):
    record = {"seq": seq, "received_at": received_at, "gateway_hint": "10.0.0.21", "image": None,
              "body": json.dumps(body, separators=(",", ":"))}
    if authenticated is not None:
        record["gateway"] = {"name": {GW1: "gw1", GW2: "gw2"}.get(authenticated, "gw9"), "mac": authenticated}
    return json.dumps(record)


def run(lines, site):
    return parse_lines(lines, "quirks", site, SPAN, defaults(ParseSettings))


def test_a_gateway_element_last_or_in_the_middle_is_the_gateway_and_its_readings_are_kept(site):
    last = [unknown_frame(), s1_sensor(), gateway_2017()]
    middle = [unknown_frame(rssi=-70), gateway_2017(mac="ac:23:3f:c0:01:eb"), s1_sensor(rssi=-71)]
    result = run([line(1, last), line(2, middle)], site)
    assert result.quarantine.empty and result.report["reconciles"]
    r = result.readings
    assert r[["seq", "gateway", "beacon", "rssi"]].values.tolist() == [
        [1, GW1, TARGET, -63], [1, GW1, STATIC, -55], [2, GW2, TARGET, -70], [2, GW2, STATIC, -71]]
    assert result.report["readings"]["total"] == 4  # the gateway elements are not readings


def test_a_body_without_gateway_element_belongs_to_the_authenticated_gateway(site):
    body = [unknown_frame(), s1_sensor()]
    result = run([line(1, body, authenticated=GW2), line(2, body)], site)
    assert result.readings["gateway"].tolist() == [GW2, GW2]
    assert result.readings["seq"].tolist() == [1, 1]
    # Without the collector's key nobody knows who sent it: quarantined whole, as before.
    assert result.quarantine[["line", "reason"]].values.tolist() == [[2, parse.NO_GATEWAY_ELEMENT]]
    assert result.report["reconciles"]


def test_a_body_naming_another_gateway_than_the_authenticated_one_is_quarantined(site):
    spoofed = line(1, [gateway_2017(mac=GW2), unknown_frame()], authenticated=GW1)
    agreeing = line(2, [gateway_2017(mac="AC:23:3F:C0:01:EA"), unknown_frame(rssi=-64)], authenticated=GW1)
    result = run([spoofed, agreeing], site)
    q = result.quarantine
    assert q[["line", "reason", "raw"]].values.tolist() == [[1, parse.GATEWAY_MISMATCH, spoofed]]
    assert GW1 in q["detail"].iloc[0] and GW2 in q["detail"].iloc[0]
    assert result.readings["rssi"].tolist() == [-64]
    assert result.report["lines"]["by_reason"][parse.GATEWAY_MISMATCH] == 1
    assert result.report["reconciles"]


def test_an_authenticated_gateway_missing_from_the_site_is_unknown(site):
    result = run([line(1, [unknown_frame()], authenticated="AC233FC0FFFF")], site)
    assert result.quarantine["reason"].tolist() == [parse.UNKNOWN_GATEWAY]


def test_times_without_a_zone_are_read_as_utc_and_counted(site):
    body = [gateway_2017(ts="2026-12-01T10:00:20"), unknown_frame(ts="2026-12-01T10:00:21.250"),
            s1_sensor(ts="2026-12-01 10:00:21"), unknown_frame(mac=STATIC, ts="2026-12-01T10:00:22+00:00")]
    result = run([line(1, body)], site)
    assert result.readings["t"].tolist() == [pd.Timestamp(t, tz="UTC").value for t in (
        "2026-12-01T10:00:21.250", "2026-12-01T10:00:21", "2026-12-01T10:00:22")]
    assert result.report["readings"]["timestamps_without_zone_read_as_utc"] == 2
    zoned = run([line(1, [gateway_2017(), unknown_frame()])], site)
    assert zoned.report["readings"]["timestamps_without_zone_read_as_utc"] == 0


def test_readings_stamped_after_their_gateway_element_are_kept(site):
    # The gateway stamps its element when the upload starts; frames heard meanwhile come later.
    body = [gateway_2017(ts="2026-12-01T10:00:20Z"), unknown_frame(ts="2026-12-01T10:00:21.900Z"),
            s1_sensor(ts="2026-12-01T10:00:23Z")]
    result = run([line(1, body, received_at="2026-12-01T10:00:23.100Z")], site)
    assert len(result.readings) == 2 and result.quarantine.empty


@pytest.mark.parametrize("key, reason", [
    ({"name": "gw1"}, parse.LINE_BAD_FIELDS),           # no MAC
    ("gw1", parse.LINE_BAD_FIELDS),                     # not an object
    ({"name": "gw1", "mac": 17}, parse.LINE_BAD_FIELDS),
])
def test_a_malformed_gateway_key_is_a_bad_line_on_either_decoding_path(site, key, reason, monkeypatch):
    record = json.loads(line(1, [gateway_2017(), unknown_frame()]))
    bad = json.dumps({**record, "gateway": key})
    good = line(2, [gateway_2017(), unknown_frame(rssi=-50)], authenticated=GW1)
    both = run([bad, good], site)
    assert both.quarantine[["line", "reason"]].values.tolist() == [[1, reason]]
    assert both.readings["rssi"].tolist() == [-50]
    arrow = parse.decode._decode_with_arrow
    monkeypatch.setattr(parse.decode, "_decode_with_arrow", lambda lines: arrow([]))
    python_only = run([bad, good], site)
    pd.testing.assert_frame_equal(both.quarantine, python_only.quarantine)
    pd.testing.assert_frame_equal(both.readings, python_only.readings)


def test_both_decoding_paths_agree_on_every_quirk(site, monkeypatch):
    lines = [line(1, [unknown_frame(), s1_sensor(), gateway_2017()]),
             line(2, [unknown_frame(rssi=-66)], authenticated=GW2),
             line(3, [gateway_2017(mac=GW2), unknown_frame(rssi=-67)], authenticated=GW1),
             line(4, [unknown_frame(rssi=-68)]),
             line(5, [gateway_2017(ts="2026-12-01T10:00:20"), unknown_frame(rssi=-69, ts="2026-12-01T10:00:21")],
                  authenticated=GW1)]
    both = run(lines, site)
    arrow = parse.decode._decode_with_arrow
    assert len(arrow(lines)[0]) == len(lines)  # Arrow reads them all
    monkeypatch.setattr(parse.decode, "_decode_with_arrow", lambda lines: arrow([]))
    python_only = run(lines, site)
    for part in ("readings", "quarantine", "images"):
        pd.testing.assert_frame_equal(getattr(both, part), getattr(python_only, part))
    assert both.report == python_only.report
    assert both.quarantine["reason"].tolist() == [parse.GATEWAY_MISMATCH, parse.NO_GATEWAY_ELEMENT]
