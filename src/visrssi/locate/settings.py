"""The live positions' settings: the collector settings' `positions` block (docs/locate.md), without
the model's imports (the collector reads it at every start, and loads the model only when it is set)."""

from __future__ import annotations

from dataclasses import dataclass

from visrssi.core.settings import Block


@dataclass(frozen=True)
class PositionSettings(Block):
    """Off while `model` is None; `token` is what a reader sends to read the positions."""

    model: str | None
    token: str | None
    settle_s: float
    track_s: float
    threads: int
