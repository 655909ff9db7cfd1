"""Who may post: per-gateway tokens and per-gateway rate limits (token buckets)."""

from __future__ import annotations

import hmac
import time
from dataclasses import dataclass, field
from typing import Any


@dataclass
class TokenBucket:
    """Allows `burst` requests at once and `rate_per_s` sustained."""

    rate_per_s: float
    burst: int
    _tokens: float = field(init=False)
    _updated: float = field(init=False)

    def __post_init__(self) -> None:
        self._tokens = float(self.burst)
        self._updated = time.monotonic()

    def allow(self) -> bool:
        now = time.monotonic()
        self._tokens = min(self.burst, self._tokens + (now - self._updated) * self.rate_per_s)
        self._updated = now
        if self._tokens >= 1:
            self._tokens -= 1
            return True
        return False

    def retry_after_s(self) -> float:
        return max(0.0, (1 - self._tokens) / self.rate_per_s)


class GatewayAccess:
    """Maps a token to its gateway's name, and holds each gateway's rate limit."""

    def __init__(self, gateways: list[dict[str, Any]], rate_per_s: float, burst: int):
        self._tokens = [(g["token"].encode(), g["name"]) for g in gateways]
        self.buckets = {g["name"]: TokenBucket(rate_per_s, burst) for g in gateways}

    def gateway_for(self, token: str | None) -> str | None:
        """The gateway whose token this is, or None. Compares every token in constant time."""
        if not token:
            return None
        given = token.encode()
        found = None
        for expected, name in self._tokens:
            if hmac.compare_digest(given, expected):
                found = name
        return found
