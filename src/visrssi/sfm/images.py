"""Decode one image and say whether SfM can use it: keyframe selection and feature extraction
both check their images this way."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


def check_image(path: Path, expected_size: tuple[int, int] | None) -> tuple[np.ndarray | None, str | None]:
    """Decode one image to grayscale; return (pixels, None), or (None, reason) when it is unusable."""
    if not path.is_file():
        return None, "missing: no such file"
    pixels = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if pixels is None:
        return None, "unreadable: OpenCV cannot decode it (corrupt or not an image)"
    height, width = pixels.shape
    if expected_size is not None and (width, height) != tuple(expected_size):
        return None, (f"size {width}x{height} differs from the site.json camera "
                      f"{expected_size[0]}x{expected_size[1]}")
    return pixels, None
