"""Live positions: a trained model run causally on the collector's stream of POSTs.

Stored POSTs are parsed with the model's recorded parse rules into a rolling buffer of readings.
A window is closed once the collector's clock (the latest `received_at`) is `settle_s` past its
end, the time a gateway's upload may lag its readings. The buffer then goes through the model's own
chain (window, interpolate, z-score, sequence windows), and each closed window of a target beacon
that is complete gets its one position. Only what has arrived so far is used: clock offsets come
from the buffered POSTs, and a window a gateway did not hear waits, up to `interpolate.max_gap_s`,
until a later value bridges the gap, as training bridged it. Time is the collector's clock, so a
replay must keep the gateways' pace (`visrssi replay --speed 1`).
"""

from __future__ import annotations

import collections
import json
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone

import numpy as np
import pandas as pd
import pyarrow as pa
import torch

from visrssi.dataset.window import WindowError
from visrssi.locate.model import LocatingModel
from visrssi.models.sequences import KEYS, Windows, window_rows
from visrssi.models.tracking import Tracker
from visrssi.parse import parse_lines, to_utc_ns

# A live stream has no session end, and replayed bodies keep their original reading times.
UNBOUNDED_SPAN = (0, 2**62)


@dataclass(frozen=True)
class Position:
    beacon: str
    t: int  # window centre, collector clock, UTC ns
    x: float
    y: float
    trigger_seq: int  # the POST whose arrival closed the window

    def as_json(self) -> dict:
        iso = datetime.fromtimestamp(self.t / 1e9, timezone.utc).isoformat(timespec="milliseconds")
        return {"beacon": self.beacon, "t": iso.replace("+00:00", "Z"), "t_ns": self.t,
                "x": round(self.x, 4), "y": round(self.y, 4), "trigger_seq": self.trigger_seq}


@dataclass
class Stats:
    posts: int = 0
    positions: int = 0
    cpu_s: float = 0.0  # thread CPU time spent parsing, windowing and predicting
    last_cpu_s: float = 0.0  # of the latest POST alone: its latency on a core of its own

    def as_json(self) -> dict:
        return {"posts": self.posts, "positions": self.positions, "cpu_s": round(self.cpu_s, 6),
                "cpu_ms_per_position": round(1000 * self.cpu_s / self.positions, 3) if self.positions else None}


@dataclass
class LiveLocator:
    model: LocatingModel
    session: str
    settle_s: float = 1.5
    track_s: float = 60.0
    threads: int = 1
    stats: Stats = field(default_factory=Stats)

    def __post_init__(self):
        torch.set_num_threads(self.threads)
        width_s = self.model.window_settings.seconds
        # Enough past for a full sequence window of the newest closed window, plus a gap to bridge.
        self.history_ns = int((self.model.recorded.window_s + self.model.max_gap_s + self.settle_s + 3 * width_s) * 1e9)
        self.width_ns = self.model.window_settings.ns
        self.settle_ns = int(round(self.settle_s * 1e9))
        self._readings: collections.deque[pd.DataFrame] = collections.deque()  # parsed, oldest first
        self._unparsed: list[str] = []  # payload lines since the chain last ran
        # A closed window may still wait this long for a value that bridges its gap.
        self.pending_ns = int((self.model.max_gap_s + self.settle_s + 2 * width_s) * 1e9)
        self._emitted: dict[str, set[int]] = collections.defaultdict(set)  # window centres given a position
        self._closed_until = np.iinfo(np.int64).min  # end of the newest closed window the chain has seen
        self.latest: dict[str, Position] = {}
        points = max(1, int(self.track_s * 1e9 // self.width_ns))
        self.tracks: dict[str, collections.deque[Position]] = collections.defaultdict(
            lambda: collections.deque(maxlen=points))
        # One causal map-aware tracker per beacon when the model was trained with track.enabled.
        self.trackers: dict[str, Tracker] | None = {} if self.model.tracker(seed=0) is not None else None
        self._warm_up()

    def _warm_up(self) -> None:
        """One prediction at start, so the first real window does not pay for torch's first call."""
        steps = window_rows(self.model.recorded.window_s, self.model.recorded.step_s)
        keys = pd.DataFrame({k: [0] for k in KEYS})
        self.model.predict(Windows(np.zeros((1, steps, len(self.model.columns)), np.float32),
                                   np.zeros((1, 2), np.float32), keys))

    def add(self, record: dict) -> list[Position]:
        """One stored payload line (as the collector writes it) -> the positions it makes available."""
        started = time.thread_time()
        try:
            return self._add(record)
        finally:
            self.stats.posts += 1
            self.stats.last_cpu_s = time.thread_time() - started
            self.stats.cpu_s += self.stats.last_cpu_s

    def _add(self, record: dict) -> list[Position]:
        self._unparsed.append(json.dumps(record))
        now = int(to_utc_ns(pa.array([record["received_at"]], pa.string()))[0])
        # Windows start at whole multiples of their width, so the chain needs to run only when one
        # more closes; the POSTs since the last run are parsed then, together (parsing one costs
        # about as much as parsing five).
        closed_until = (now - self.settle_ns) // self.width_ns * self.width_ns
        if closed_until <= self._closed_until:
            return []
        self._closed_until = closed_until
        parsed = parse_lines(self._unparsed, self.session, self.model.site, UNBOUNDED_SPAN, self.model.parse_settings)
        self._unparsed = []
        self._readings.append(parsed.readings)
        while self._readings and (self._readings[0].empty
                                  or int(self._readings[0]["received_at"].iat[-1]) < now - self.history_ns):
            self._readings.popleft()
        if not self._readings:
            return []
        try:
            rows = self.model.input_rows(pd.concat(self._readings, ignore_index=True), self.session).table
        except WindowError:  # no target beacon heard in the buffer (yet): nothing to locate
            return []
        if rows.empty:
            return []
        windows = self.model.windows(rows)
        keys = windows.keys
        t = keys["t"].to_numpy()
        closed = (t + self.width_ns // 2 <= closed_until) & (t >= now - self.pending_ns)
        chosen = np.array([i for i in np.flatnonzero(closed) if t[i] not in self._emitted[keys["beacon"].iat[i]]], int)
        if not len(chosen):
            return []
        predicted = self.model.predict(windows.subset(chosen))
        predicted = self._tracked(keys["beacon"].iloc[chosen].tolist(), t[chosen], predicted)
        seq = int(record["seq"])
        positions = [Position(str(b), int(tt), float(x), float(y), seq)
                     for b, tt, (x, y) in zip(keys["beacon"].iloc[chosen], keys["t"].iloc[chosen], predicted)]
        positions.sort(key=lambda p: (p.t, p.beacon))
        for p in positions:
            self._emitted[p.beacon].add(p.t)
            if p.beacon not in self.latest or p.t > self.latest[p.beacon].t:
                self.latest[p.beacon] = p
            self.tracks[p.beacon].append(p)
        for emitted in self._emitted.values():  # forget what can no longer come back
            emitted.difference_update({c for c in emitted if c < now - self.pending_ns})
        self.stats.positions += len(positions)
        return positions

    def _tracked(self, beacons: list[str], t: np.ndarray, predicted: np.ndarray) -> np.ndarray:
        """The map-aware filter's positions (each beacon's tracker, in time order), when the model has one."""
        if self.trackers is None:
            return predicted
        out = np.array(predicted, np.float64)
        for i in np.lexsort((t, beacons)):
            if beacons[i] not in self.trackers:
                self.trackers[beacons[i]] = self.model.tracker(seed=len(self.trackers))
            out[i] = self.trackers[beacons[i]].update(int(t[i]), predicted[i])
        return out

    def snapshot(self) -> dict:
        """What GET /positions returns: the latest position and recent track of each beacon."""
        return {"model": self.model.name, "session": self.session, "stats": self.stats.as_json(),
                "beacons": {b: {**p.as_json(), "track": [[q.x, q.y, q.t] for q in sorted(self.tracks[b], key=lambda q: q.t)]}
                            for b, p in sorted(self.latest.items())}}

    def site_json(self) -> dict:
        site = self.model.site
        return {"site": site.name, "model": self.model.name,
                "floor_plan": site.floor_plan.as_json() if site.floor_plan else None,
                "gateways": [{"name": g.name, "position": g.position} for g in site.gateways],
                "beacons": site.target_beacons}
