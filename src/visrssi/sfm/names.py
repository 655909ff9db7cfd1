"""How images are named inside the SfM database and models.

Every name is relative to the raw folder, so one database holds a session's images and the
reference images without copying either: `sessions/<s>/images/000017.jpg`, `reference/images/r1.jpg`.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path, PurePosixPath

import pycolmap

REFERENCE_DIR = PurePosixPath("reference/images")


class SfmError(RuntimeError):
    """A session cannot be reconstructed or aligned; the message says why and what to try."""


def session_prefix(session: str) -> str:
    return f"sessions/{session}/"


def in_database(session: str, image: str) -> str:
    """A session image as the parse table names it (`images/000017.jpg`) -> its database name."""
    return session_prefix(session) + image


def in_session(session: str, name: str) -> str | None:
    """A database name -> the session-relative image name, or None for a reference image."""
    prefix = session_prefix(session)
    return name[len(prefix):] if name.startswith(prefix) else None


def session_images(rec: pycolmap.Reconstruction, session: str) -> Iterator[tuple[int, str, pycolmap.Image]]:
    """The session's registered images of a model, in image-id order: (image_id, session-relative name, image)."""
    for image_id in rec.reg_image_ids():
        image = rec.image(image_id)
        name = in_session(session, image.name)
        if name is not None:
            yield image_id, name, image


def reference_name(file_name: str) -> str:
    """A reference image's file name (as locations.txt gives it) -> its database name."""
    return str(REFERENCE_DIR / PurePosixPath(file_name).name)


def is_reference(name: str) -> bool:
    return PurePosixPath(name).parent == REFERENCE_DIR


def database_images(database: Path | str) -> list[str]:
    """The names of all images in a COLMAP database, in image-id order."""
    db = pycolmap.Database.open(database)
    try:
        return [image.name for image in sorted(db.read_all_images(), key=lambda image: image.image_id)]
    finally:
        db.close()
