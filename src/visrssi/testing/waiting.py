"""Test support: wait for a condition, never for a clock.

A test that waits for a service, a page or a file polls for what it checks. The limit is generous
(the suite must pass at load 4 on 2 cores), and when it runs out the test fails with what it saw.
"""

from __future__ import annotations

import asyncio
import time
from typing import Any, Callable

import pytest

LIMIT_S = 120.0


def _give_up(what: str, limit_s: float, seen: Any) -> None:
    pytest.fail(f"waited {limit_s:g} s for {what}; last seen: {repr(seen)[:4000]}", pytrace=False)


def wait_until(look: Callable[[], Any], done: Callable[[Any], bool], what: str,
               limit_s: float = LIMIT_S, every_s: float = 0.1) -> Any:
    """Call `look()` until `done(seen)` holds and return that `seen`; past `limit_s`, fail with it."""
    deadline = time.monotonic() + limit_s
    while not done(seen := look()):
        if time.monotonic() > deadline:
            _give_up(what, limit_s, seen)
        time.sleep(every_s)
    return seen


async def wait_until_async(look: Callable[[], Any], done: Callable[[Any], bool], what: str,
                           limit_s: float = LIMIT_S, every_s: float = 0.001) -> Any:
    """`wait_until` inside an event loop: sleeps with asyncio, so the loop's other tasks go on."""
    deadline = time.monotonic() + limit_s
    while not done(seen := look()):
        if time.monotonic() > deadline:
            _give_up(what, limit_s, seen)
        await asyncio.sleep(every_s)
    return seen
