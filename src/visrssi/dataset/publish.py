"""How the dataset folder is published: the MAC pseudonyms (`publish.*`).

With `publish.pseudonymise_macs`, every MAC address is replaced by its keyed hash, HMAC-SHA256
under the secret key in `publish.mac_key_file`, first 12 hex digits: the same MAC gets the same
pseudonym in every file and build, and without the key nobody can tell which device it was. The
rule files import this module (the key is checked before any job), so it imports nothing heavy.
"""

from __future__ import annotations

import hashlib
import hmac
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from visrssi.contract.site import normalise_mac
from visrssi.core.settings import StepSettings

PSEUDONYM_HEX_DIGITS = 12  # as long as a MAC: the shipped site.json still meets the site contract


@dataclass(frozen=True)
class PublishSettings(StepSettings):
    section: ClassVar[str] = "publish"
    pseudonymise_macs: bool
    mac_key_file: str


class PublishError(ValueError):
    """The pseudonymisation key cannot be used; the message names the setting and the file."""


def mac_key(settings: PublishSettings) -> bytes | None:
    """The secret key of the MAC pseudonyms, or None when MACs are published as they are."""
    if not settings.pseudonymise_macs:
        return None
    path = Path(settings.mac_key_file)
    if not settings.mac_key_file or not path.is_file():
        raise PublishError(f"publish.mac_key_file {settings.mac_key_file!r}: no such file; with "
                           "publish.pseudonymise_macs: true, name a file holding a secret key "
                           "(e.g. `openssl rand -hex 32 > ~/.visrssi-mac-key`), kept out of the dataset")
    key = path.read_bytes().strip()
    if not key:
        raise PublishError(f"publish.mac_key_file {settings.mac_key_file!r}: the file is empty; "
                           "write a secret key into it")
    return key


def pseudonym(mac: str, key: bytes | None) -> str:
    """The MAC itself without a key, else its keyed hash in the same 12-hex-digit form."""
    if key is None:
        return mac
    return hmac.new(key, normalise_mac(mac).encode(), hashlib.sha256).hexdigest()[:PSEUDONYM_HEX_DIGITS].upper()
