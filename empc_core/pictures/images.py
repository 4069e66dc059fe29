"""A question's picture as the tablet, the monitor and the export hand it on: an (H, W, 3) uint8
RGB array, PNG bytes; and an answer's value in a few plain words."""

from __future__ import annotations

import io
import math
from typing import Any

import numpy as np

__all__ = ["summarize", "as_rgb", "png_bytes"]


def summarize(value: Any) -> str:
    """A short plain form of an answer value ("green", "yes", "2 points, angle 30°")."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, dict) and "points" in value:
        n = len(value["points"])
        text = f"{n} point{'s' if n != 1 else ''}"
        if value.get("angle") is not None:
            text += f", angle {math.degrees(value['angle']):.0f}°"
        return text
    return str(value)


def as_rgb(image: Any) -> np.ndarray | None:
    """``image`` as a contiguous (H, W, 3) uint8 array (grey is repeated, alpha dropped)."""
    if image is None:
        return None
    array = np.asarray(image)
    if array.ndim == 2:
        array = np.repeat(array[:, :, None], 3, axis=2)
    return np.ascontiguousarray(array[:, :, :3], dtype=np.uint8)


def png_bytes(image: np.ndarray) -> bytes:
    """``image`` (H, W, 3) uint8 as PNG."""
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(image, "RGB").save(buffer, format="PNG", compress_level=3)
    return buffer.getvalue()
