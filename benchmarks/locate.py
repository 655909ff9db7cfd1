"""Live positions: latency from POST to position (p50/p99) and CPU time per position, per model.

A twin session of the default site (5 gateways posting at 1 Hz, 3 target beacons; rendering off,
missed uploads and drop-outs off) is replayed at its own pace (speed 1) through the real collector,
a child process pinned to one core (taskset -c 0, torch on one thread), with `positions.model` set
to each trained model folder in turn.

- latency: from the arrival of the POST that closes a window to that window's positions going out
  on the SSE stream, stamped by the collector (`latency_ms` of each event);
- CPU of the closing POST (`cpu_ms` of each event): the locator's thread CPU time for that POST,
  which is what the latency would be on a core of its own (the machine here may be shared);
- CPU per position: the locator's thread CPU time (parsing every POST, the windowing chain, the
  model) over the positions it gave, from GET /positions.
Baseline in the same run: the same replay to the collector without a model, whose POST -> answer
latency the ratios divide by. The goal is p99 <= 100 ms for the per-gateway LSTMs.

    .venv/bin/python benchmarks/locate.py [--models-dir results/models] [--models knn,per_gateway_lstm]
        [--duration-s 40] [--config config.yaml]
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import secrets
import shutil
import sys
from pathlib import Path

import aiohttp
import numpy as np
import yaml

from visrssi.collector import settings as collector_settings
from visrssi.collector.replay import load_posts, replay
from visrssi.core import config as pipeline_config
from visrssi.locate.client import stream_events
from visrssi.models.folder import FILE as SETTINGS_FILE
from visrssi.testing.service import ServiceProcess
from visrssi.twin import writer
from visrssi.twin.settings import TwinSessionSettings

REPO_ROOT = Path(__file__).resolve().parents[1]

OUT = Path(__file__).resolve().parent / "out" / "locate"
READER_TOKEN = secrets.token_urlsafe(24)


def make_twin(config_path: Path, duration_s: float) -> tuple[Path, Path]:
    """The replayed session (no images) and a short rendered one for the twin camera."""
    steady = {"missed_upload_prob": 0.0, "dropout_rate_per_h": 0.0}
    session = pipeline_config.load(config_path, {"twin": {"duration_s": duration_s, "render": False, "radio": steady}})
    writer.write_session(TwinSessionSettings.from_config(session), "s90", OUT / "twin")
    frames = pipeline_config.load(config_path, {"twin": {"duration_s": 4, "render": True}})
    writer.write_session(TwinSessionSettings.from_config(frames), "s01", OUT / "camera")
    return OUT / "twin/sessions/s90/payloads.jsonl", OUT / "camera"


def collector_file(name: str, site: dict, camera: Path, model_dir: Path | None) -> Path:
    folder = OUT / name
    shutil.rmtree(folder, ignore_errors=True)
    (folder / "raw").mkdir(parents=True)
    (folder / "raw/site.json").write_text(json.dumps(site))
    settings = collector_settings.validate({
        "raw_dir": str(folder / "raw"), "session": "bench", "listen": {"host": "127.0.0.1", "port": 0},
        "gateways": [{**g, "token": f"gateway-{g['name']}-{'0' * 16}"} for g in site["gateways"]],
        "limits": {"rate_per_s": 4, "burst": 8},
        "camera": {"backend": "twin", "twin": {"raw_dir": str(camera), "session": "s01"}},
        "positions": {"model": str(model_dir) if model_dir else None, "token": READER_TOKEN, "threads": 1},
    })
    path = folder / "collector.yaml"
    path.write_text(yaml.safe_dump(settings))
    return path


async def measure(url: str, posts, tokens: dict, with_positions: bool) -> tuple[dict, list[dict], dict | None]:
    events: list[dict] = []

    async def listen(session):
        async for kind, data, _ in stream_events(url, READER_TOKEN, session):
            if kind == "position":
                events.append(data)

    async with aiohttp.ClientSession() as session:
        listener = asyncio.create_task(listen(session)) if with_positions else None
        await asyncio.sleep(0.5)
        result = await replay(posts, url, tokens, speed=1.0)
        stats = None
        if listener is not None:
            await asyncio.sleep(1.0)
            listener.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await listener
            async with session.get(f"{url}/positions", params={"token": READER_TOKEN}) as response:
                stats = (await response.json())["stats"]
    return result.summary(), events, stats


def run_one(settings_file: Path, posts, tokens, with_positions: bool):
    argv = ["taskset", "-c", "0", sys.executable, "-m", "visrssi.cli", "collect", "--config", str(settings_file)]
    service = ServiceProcess(argv, settings_file.with_suffix(".log"), timeout_s=60)
    try:
        return asyncio.run(measure(service.url, posts, tokens, with_positions))
    finally:
        service.stop()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--models-dir", type=Path, default=Path("results/models"))
    parser.add_argument("--models", help="comma-separated model names (default: every folder with settings.json)")
    parser.add_argument("--duration-s", type=float, default=40.0, help="session length, replayed in real time")
    parser.add_argument("--config", type=Path, default=Path("config.yaml"), help="the twin config of the site")
    args = parser.parse_args()

    folders = sorted(p.parent for p in args.models_dir.glob(f"*/{SETTINGS_FILE}"))
    if args.models:
        folders = [args.models_dir / name for name in args.models.split(",")]
    if not folders:
        print(f"no trained model folders with {SETTINGS_FILE} under {args.models_dir}; run snakemake first", file=sys.stderr)
        return 1
    shutil.rmtree(OUT, ignore_errors=True)
    payloads, camera = make_twin(args.config, args.duration_s)
    site = json.loads((folders[0] / SETTINGS_FILE).read_text())["site"]
    baseline_file = collector_file("baseline", site, camera, None)
    gateways = collector_settings.load(baseline_file).gateways
    tokens = {g["name"]: g["token"] for g in gateways}
    posts, _ = load_posts(payloads, gateways)
    print(f"{len(posts)} POSTs of {len(gateways)} gateways over {args.duration_s:.0f} s, 1 core; "
          "the machine may be shared: compare the ratios", file=sys.stderr)

    baseline, _, _ = run_one(baseline_file, posts, tokens, False)
    base_p99 = baseline["latency_ms"]["p99"]
    print(f"baseline (no model): POST -> answer p50 {baseline['latency_ms']['p50']:.1f} ms, p99 {base_p99:.1f} ms")
    print("| model | positions | POST -> position p50 (ms) | p99 (ms) | p99 / baseline p99 "
          "| CPU of the closing POST p50 / p99 (ms) | CPU per position (ms) | POST -> answer p99 (ms) |")
    print("|---|---|---|---|---|---|---|---|")
    for folder in folders:
        summary, events, stats = run_one(collector_file(folder.name, site, camera, folder), posts, tokens, True)
        latency = np.array([e["latency_ms"] for e in events])
        if not len(latency):
            print(f"| {folder.name} | 0 | - | - | - | - | - | {summary['latency_ms']['p99']:.1f} |")
            continue
        p50, p99 = np.percentile(latency, [50, 99])
        cpu50, cpu99 = np.percentile([e["cpu_ms"] for e in events], [50, 99])
        print(f"| {folder.name} | {len(events)} | {p50:.1f} | {p99:.1f} | {p99 / base_p99:.1f} | {cpu50:.1f} / {cpu99:.1f} | "
              f"{stats['cpu_ms_per_position']:.1f} | {summary['latency_ms']['p99']:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
