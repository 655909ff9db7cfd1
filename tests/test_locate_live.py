"""Live positions: a trained model on the collector's stream, its token, and the page in Chromium.

The browser test drives Debian's headless Chromium through selenium and the Debian chromedriver
(installed from Debian's packages on first use when missing). It replays a twin session the model
never saw through the real collector and checks that the page's dots sit where the model's
positions say, and move.
"""

from __future__ import annotations

import asyncio
import json
import subprocess
import threading
import time
from pathlib import Path

import aiohttp
import numpy as np
import pytest

from visrssi.collector import settings as collector_settings
from visrssi.collector.replay import load_posts, replay
from visrssi.core import config as pipeline_config
from visrssi.locate.live import LiveLocator
from visrssi.locate.model import LocatingModel
from visrssi.locate.offline import locate
from visrssi.testing.collector import write_camera_session, write_settings
from visrssi.testing.service import ServiceProcess
from visrssi.twin import writer
from visrssi.twin.settings import TwinSessionSettings
from visrssi.testing.waiting import wait_until

pytestmark = pytest.mark.e2e  # every test here shares the collector serving a tiny-twin model

READER_TOKEN = "reader-token-0123456789abcdef"
# Live windows run on the collector's clock, so a replay must keep the gateways' pace (speed 1).
SPEED = 1
SESSION_S = 30
CHROMIUM, CHROMEDRIVER = Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver")
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run", "--window-size=1000,900"]


def live_settings(root: Path, site: dict, model_dir: Path) -> dict:
    """A collector on a free port with live positions from `model_dir`."""
    collected = root / "collected"
    collected.mkdir()
    (collected / "site.json").write_text(json.dumps(site))
    write_camera_session(root / "camera-source")
    return collector_settings.validate({
        "raw_dir": str(collected), "session": "live", "listen": {"host": "127.0.0.1", "port": 0},
        "gateways": [{**g, "token": f"token-of-{g['name']}-0123456789"} for g in site["gateways"]],
        "limits": {"rate_per_s": 4 * SPEED, "burst": 4 * SPEED},
        "camera": {"backend": "twin", "twin": {"raw_dir": str(root / "camera-source"), "session": "cam"}},
        "positions": {"model": str(model_dir), "token": READER_TOKEN, "track_s": 600},
    })


@pytest.fixture(scope="module")
def live(tiny_run, tmp_path_factory):
    """The collector serving KNN positions, and a twin session it never saw (s03). KNN, because the
    tiny twin's two-epoch networks barely leave the room's centre, and the dots must visibly move."""
    root = tmp_path_factory.mktemp("live")
    config = pipeline_config.load(tiny_run.path("config.yaml"), {"twin": {"render": False, "duration_s": SESSION_S}})
    writer.write_session(TwinSessionSettings.from_config(config), "s03", root / "twin")
    site = json.loads(tiny_run.path("data/raw/site.json").read_text())
    settings = live_settings(root, site, tiny_run.path("results/models/knn"))
    service = ServiceProcess.collector(write_settings(root / "collector.yaml", settings))
    yield service, settings, root / "twin/sessions/s03/payloads.jsonl"
    assert service.stop() == 0


async def _get(url: str, **kwargs) -> tuple[int, str]:
    async with aiohttp.ClientSession() as client:
        async with client.get(url, **kwargs) as response:
            return response.status, await response.text()


def test_reading_positions_needs_the_reader_token_and_no_gateway_token(live):
    service, settings, _ = live
    gateway_token = settings["gateways"][0]["token"]
    for path in ("/positions", "/positions/site", "/positions/stream"):
        assert asyncio.run(_get(service.url + path))[0] == 401
        assert asyncio.run(_get(service.url + path, params={"token": gateway_token}))[0] == 401
    status, text = asyncio.run(_get(service.url + "/positions", headers={"Authorization": f"Bearer {READER_TOKEN}"}))
    assert status == 200 and json.loads(text)["model"] == "knn"

    async def post_as_reader():
        async with aiohttp.ClientSession() as client:
            async with client.post(f"{service.url}/ingest/{READER_TOKEN}", data=b"[]") as response:
                return response.status
    assert asyncio.run(post_as_reader()) == 401


def test_the_reader_token_must_differ_from_every_gateway_token(live):
    _, settings, _ = live
    clash = {**settings, "positions": {**settings["positions"], "token": settings["gateways"][1]["token"]}}
    with pytest.raises(collector_settings.SettingsError, match="must not be a gateway's token"):
        collector_settings.validate(clash)


def _browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    if not (CHROMIUM.exists() and CHROMEDRIVER.exists()):
        # A fresh machine (CI's, or a new developer's, as root) gets them from Debian's packages.
        installed = subprocess.run("apt-get update -q && apt-get install -y -q chromium chromium-driver",
                                   shell=True, capture_output=True, text=True)
        if installed.returncode != 0:
            pytest.fail("the browser test needs Debian's chromium and chromium-driver, and installing them "
                        f"failed (run as root: apt-get install -y chromium chromium-driver):\n{installed.stderr[-2000:]}")
    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)


DOTS_JS = """return Array.from(document.querySelectorAll('circle.beacon')).filter(c => c.getAttribute('data-t'))
  .map(c => [c.id.slice(7), +c.getAttribute('data-x'), +c.getAttribute('data-y'), c.getAttribute('data-t'),
             document.getElementById('track-' + c.id.slice(7)).getAttribute('points').split(' ').length]);"""


def test_the_page_draws_the_models_positions_as_a_twin_session_is_replayed(live, tmp_path):
    service, settings, payloads = live
    posts, skipped = load_posts(payloads, settings["gateways"])
    browser = _browser()
    try:
        browser.get(f"{service.url}/live?token={READER_TOKEN}")
        wait_until(lambda: len(browser.find_elements("css selector", "circle.beacon")), lambda n: n == 3,
                   "the page to draw the site's 3 beacons")
        assert browser.find_elements("css selector", "polyline.wall") and len(
            browser.find_elements("css selector", "rect.gateway")) == len(settings["gateways"])

        tokens = {g["name"]: g["token"] for g in settings["gateways"]}
        result: dict = {}
        sender = threading.Thread(target=lambda: result.update(
            replayed=asyncio.run(replay(posts, service.url, tokens, speed=SPEED))))
        sender.start()
        seen = []  # what the page showed, sampled while the session plays
        while sender.is_alive():
            seen += browser.execute_script(DOTS_JS)
            time.sleep(0.2)
        sender.join()
        assert len(result["replayed"].acknowledged) == len(posts) and not skipped

        # The positions are the model's, run causally: the same stored lines through a fresh locator.
        stored = [json.loads(line) for line in
                  (Path(settings["raw_dir"]) / "sessions/live/payloads.jsonl").read_text().splitlines()]
        locator = LiveLocator(LocatingModel(settings["positions"]["model"]), "live",
                              settings["positions"]["settle_s"], settings["positions"]["track_s"])
        again = [p for record in stored for p in locator.add(record)]

        # The service locates after it acknowledges, and the page hears of each window over its event
        # stream after /positions does: wait until /positions holds every window of the stored lines
        # and the page shows its last window of every beacon (both re-read each time), then compare.
        def page_and_snapshot():
            snapshot = json.loads(asyncio.run(_get(service.url + "/positions", params={"token": READER_TOKEN}))[1])
            return browser.execute_script(DOTS_JS), snapshot

        def caught_up(shown):
            dots, snapshot = shown
            served = {(b, p[2]) for b, entry in snapshot["beacons"].items() for p in entry["track"]}
            return (served == {(p.beacon, p.t) for p in again}
                    and {d[0]: d[3] for d in dots} == {b: p["t"] for b, p in snapshot["beacons"].items()})

        final, snapshot = wait_until(page_and_snapshot, caught_up,
                                     "/positions to hold every stored window and the page's dots its last ones")
        latest = {b: p["t"] for b, p in snapshot["beacons"].items()}
        browser.save_screenshot(str(tmp_path / "live.png"))
    finally:
        browser.quit()

    # Every dot the page drew is a position the model gave for that beacon and window.
    by_time = {(b, p[2]): p[:2] for b, entry in snapshot["beacons"].items() for p in entry["track"]}
    iso_to_ns = {(b, entry["t"]): entry["t_ns"] for b, entry in snapshot["beacons"].items()}
    assert {d[0]: (d[1], d[2]) for d in final} == {b: (p["x"], p["y"]) for b, p in snapshot["beacons"].items()}
    for beacon, x, y, t, _ in final:
        assert by_time[(beacon, iso_to_ns[(beacon, t)])] == pytest.approx([x, y], abs=1e-3)
    moved = {b: {(x, y) for bb, x, y, _, _ in seen if bb == b} for b in latest}
    # the dots moved as the walk went on
    assert all(len(points) >= 3 and max(np.ptp(np.array(list(points)), axis=0)) > 1.0 for points in moved.values())
    assert min(d[4] for d in final) >= 3  # and each left a track

    # ... and agree with the fresh locator's.
    served = {(b, p[2]): (p[0], p[1]) for b, entry in snapshot["beacons"].items() for p in entry["track"]}
    # Causally, nearly every window the whole recording gives a position gets one (the rest wait too long).
    assert len(again) >= 0.7 * len(locate(settings["positions"]["model"], payloads).positions)
    for p in again:
        assert served[(p.beacon, p.t)] == pytest.approx((p.x, p.y), abs=1e-4)
