"""Pixels -> PNG bytes."""

from __future__ import annotations

import io

import numpy as np
import png as pypng
from PIL import Image

# Pillow's zlib level: 1 encodes several times faster than the default 6 for a few
# per cent more bytes on these smooth renders (docs/benchmarks.md has the measurement).
PNG_COMPRESS_LEVEL = 1


def encode_png(pixels: np.ndarray, compress_level: int = PNG_COMPRESS_LEVEL) -> bytes:
    """``pixels``: (H, W, 3) uint8, or uint16 for a 16-bit PNG; row 0 at the top."""
    buf = io.BytesIO()
    if pixels.dtype == np.uint16:
        # Pillow writes no 16-bit RGB PNG; pypng does (big-endian rows, as PNG stores them).
        h, w, _ = pixels.shape
        writer = pypng.Writer(w, h, greyscale=False, bitdepth=16, compression=compress_level)
        writer.write(buf, pixels.astype(">u2").reshape(h, w * 3))
        return buf.getvalue()
    Image.fromarray(pixels, "RGB").save(buf, format="PNG", compress_level=compress_level)
    return buf.getvalue()


def decode_png16(data: bytes) -> np.ndarray:
    """(H, W, 3) uint16 of a 16-bit RGB PNG (8-bit ones are scaled by 257)."""
    w, h, rows, info = pypng.Reader(bytes=data).asRGB()
    out = np.vstack([np.asarray(row, dtype=np.uint16) for row in rows]).reshape(h, w, 3)
    return out if info["bitdepth"] == 16 else out * 257


def decode_png(data: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))
