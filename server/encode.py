"""Pixels -> PNG bytes."""

from __future__ import annotations

import io
import zlib

import numpy as np
import png as pypng
from PIL import Image

# zlib level 1 with the run-length strategy, chosen by measurement (docs/benchmarks.md):
# level 6 takes 3× as long at 512²; at level 1, Z_RLE is as fast as the default strategy
# and 13–20 % smaller on these renders (long runs of background and of flat shading).
PNG_COMPRESS_LEVEL = 1
PNG_STRATEGY = zlib.Z_RLE


def encode_png(pixels: np.ndarray, compress_level: int = PNG_COMPRESS_LEVEL, strategy: int = PNG_STRATEGY) -> bytes:
    """``pixels``: (H, W, 3) uint8, or uint16 for a 16-bit PNG; row 0 at the top."""
    buf = io.BytesIO()
    if pixels.dtype == np.uint16:
        # Pillow writes no 16-bit RGB PNG; pypng does.  Rows go in packed (big-endian bytes,
        # as PNG stores them): 3.4× faster than handing pypng integers to pack in Python.
        h, w, _ = pixels.shape
        writer = pypng.Writer(w, h, greyscale=False, bitdepth=16, compression=compress_level)
        rows = np.ascontiguousarray(pixels, dtype=">u2").view(np.uint8).reshape(h, w * 6)
        writer.write_packed(buf, (row.tobytes() for row in rows))
        return buf.getvalue()
    Image.fromarray(pixels, "RGB").save(buf, format="PNG", compress_level=compress_level, compress_type=strategy)
    return buf.getvalue()


def decode_png16(data: bytes) -> np.ndarray:
    """(H, W, 3) uint16 of a 16-bit RGB PNG (8-bit ones are scaled by 257)."""
    w, h, rows, info = pypng.Reader(bytes=data).asRGB()
    out = np.vstack([np.asarray(row, dtype=np.uint16) for row in rows]).reshape(h, w, 3)
    return out if info["bitdepth"] == 16 else out * 257


def decode_png(data: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))
