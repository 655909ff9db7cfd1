"""The recorded Minew session in tests/fixtures/minew: its gateways, beacons and time span."""

from __future__ import annotations

from visrssi.parse import load_session_span
from visrssi.testing.collector import GATEWAYS, STATIC, TARGET  # noqa: F401 (the same gateways and beacons)
from visrssi.testing.project import REPO_ROOT

FIXTURE = REPO_ROOT / "tests" / "fixtures" / "minew"
GW1, GW2 = (gateway["mac"] for gateway in GATEWAYS)
SPAN = load_session_span(FIXTURE / "session.json")
