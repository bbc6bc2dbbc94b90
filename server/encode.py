"""Pixels -> PNG bytes."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

# Pillow's zlib level: 1 encodes several times faster than the default 6 for a few
# per cent more bytes on these smooth renders (docs/benchmarks.md has the measurement).
PNG_COMPRESS_LEVEL = 1


def encode_png(pixels: np.ndarray, compress_level: int = PNG_COMPRESS_LEVEL) -> bytes:
    """``pixels``: (H, W, 3) uint8, row 0 at the top."""
    buf = io.BytesIO()
    Image.fromarray(pixels, "RGB").save(buf, format="PNG", compress_level=compress_level)
    return buf.getvalue()


def decode_png(data: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))
