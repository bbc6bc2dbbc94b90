"""Pixels -> image bytes: PNG (lossless, the default), WebP and JPEG (previews).

The PNG encoders were chosen by measurement (``bench/encoders.py``, docs/benchmarks.md):
the fastest that stays a valid, lossless PNG no larger than the previous encoder's (Pillow,
zlib level 1, Z_RLE) on every standard scene at 256² to 2048².

* 8 bits: libpng through imagecodecs, zlib level 1 with Z_RLE, each row's filter chosen
  among None, Sub and Up (libpng's ``FAST`` set).  0.58× Pillow's time (median over the
  table), 0.98× its bytes, never larger.  Pillow also tries Average and Paeth on every
  row, which is where most of its time went; a single fixed filter with a faster deflate
  (ISA-L, libdeflate, zlib-ng) was 3–10× faster but up to 1.2–2.3× larger on the textured
  scene, so it is not the 8-bit default (it is ``fast``, below).
* 16 bits: the Up filter on every row, deflated by ISA-L (``isal``) at level 1, in the
  few lines of PNG chunk framing below: 0.15× pypng's time (the previous 16-bit encoder)
  and 0.57× its bytes; libpng's best at 16 bits took 0.52× the time.  The high byte of a
  16-bit channel changes slowly from row to row, which Up turns into zeros.

``encoder="fast"`` (``POST /v1/render?png=fast``, docs/api.md) trades bytes for time: at 8
bits the Sub filter on every row, deflated by ISA-L at level 1, in the same framing:
0.07–0.27× the default's time and 0.84–1.50× its bytes (median 1.11×) on the standard
scenes at 256² to 2048².  fpng (the ``fpng`` package) was no faster (0.08–0.27×) and
1.23–1.90× the bytes, so it is not used.  At 16 bits the default is already the fastest
measured: ``fast`` is the same PNG.
"""

from __future__ import annotations

import base64
import binascii
import io
import struct
import zlib
from typing import Callable

import imagecodecs
import isal.isal_zlib as isal_zlib
import numpy as np
import png as pypng
from PIL import Image

# The wire formats: Accept's media type -> the encoder's name (server/api/render.py).
MEDIA_TYPES = {"png": "image/png", "webp": "image/webp", "jpeg": "image/jpeg"}
DEFAULT_JPEG_QUALITY = 90

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# How the answers carry images in JSON (grades' heatmaps and renders, the graders' outputs).
PNG_DATA_URL = "data:image/png;base64,"
# PNG's per-row filter types (the PNG specification, section 9).
FILTERS = {"none": 0, "sub": 1, "up": 2}
_RGB = 2  # PNG colour type: truecolour
# The PNG encoders a request can choose (?png=): the default is the smallest of the fast ones.
PNG_ENCODERS = ("default", "fast")


def png_data_url(png: bytes) -> str:
    return PNG_DATA_URL + base64.b64encode(png).decode("ascii")


def png_from_data_url(url) -> bytes | None:
    """The PNG a data URL holds; None for anything else (not base64, no PNG signature)."""
    if not isinstance(url, str) or not url.startswith(PNG_DATA_URL):
        return None
    try:
        data = base64.b64decode(url[len(PNG_DATA_URL):], validate=True)
    except (binascii.Error, ValueError):
        return None
    return data if data.startswith(PNG_SIGNATURE) and len(data) >= 24 else None


def _isal_1(data) -> bytes:
    return isal_zlib.compress(data, 1)


def encode_png(pixels: np.ndarray, encoder: str = "default") -> bytes:
    """``pixels``: (H, W, 3) uint8, or uint16 for a 16-bit PNG; row 0 at the top.
    ``encoder``: one of PNG_ENCODERS (the same pixels either way; "fast" costs bytes)."""
    if encoder not in PNG_ENCODERS:
        raise ValueError(f"encoder: one of {', '.join(PNG_ENCODERS)}")
    if min(pixels.strides) < 0:
        pixels = pixels.copy()  # libpng takes rows in memory order; a flipped view is copied
    if pixels.dtype == np.uint16:
        return frame_png(pixels, "up", _isal_1)
    if encoder == "fast":
        return frame_png(pixels, "sub", _isal_1)
    return imagecodecs.png_encode(
        pixels, level=1, strategy=imagecodecs.PNG.STRATEGY.RLE, filter=imagecodecs.PNG.FILTER.FAST
    )


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind)))


def filtered_scanlines(pixels: np.ndarray, filter_name: str) -> np.ndarray:
    """PNG's image data before deflate: per row the filter type byte, then the row's bytes
    (big-endian for 16 bits) filtered by it; every row gets the same filter."""
    h, w, c = pixels.shape
    bpp = c * pixels.dtype.itemsize  # bytes per pixel: what Sub reaches back by
    out = np.empty((h, w * bpp + 1), np.uint8)
    out[:, 0] = FILTERS[filter_name]
    body = out[:, 1:]
    raw = np.ascontiguousarray(pixels, dtype=">u2" if pixels.dtype == np.uint16 else np.uint8).view(np.uint8).reshape(h, w * bpp)
    if filter_name == "none":
        body[...] = raw
    elif filter_name == "up":  # each byte less the one above it (row 0: above is 0)
        body[0] = raw[0]
        np.subtract(raw[1:], raw[:-1], out=body[1:])
    else:  # sub: each byte less the same channel's byte one pixel to the left
        body[:, :bpp] = raw[:, :bpp]
        np.subtract(raw[:, bpp:], raw[:, :-bpp], out=body[:, bpp:])
    return out


def frame_png(pixels: np.ndarray, filter_name: str, deflate: Callable[[bytes], bytes]) -> bytes:
    """A PNG of ``pixels`` (RGB, 8 or 16 bits) with one filter on every row, its image data
    compressed by ``deflate`` (any zlib-format compressor): signature, IHDR, one IDAT, IEND."""
    h, w, c = pixels.shape
    if c != 3 or pixels.dtype not in (np.uint8, np.uint16):
        raise ValueError("frame_png takes (H, W, 3) uint8 or uint16")
    bits = 16 if pixels.dtype == np.uint16 else 8
    ihdr = struct.pack(">IIBBBBB", w, h, bits, _RGB, 0, 0, 0)  # no interlace
    idat = deflate(filtered_scanlines(pixels, filter_name).data)
    return PNG_SIGNATURE + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", idat) + _chunk(b"IEND", b"")


def encode_webp(pixels: np.ndarray, quality: int | None = None) -> bytes:
    """Lossless WebP (method 0: the fastest) when ``quality`` is None, else lossy at it."""
    buf = io.BytesIO()
    if quality is None:
        Image.fromarray(pixels, "RGB").save(buf, format="WEBP", lossless=True, method=0, quality=0)
    else:
        Image.fromarray(pixels, "RGB").save(buf, format="WEBP", quality=quality, method=0)
    return buf.getvalue()


def encode_jpeg(pixels: np.ndarray, quality: int | None = None) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(pixels, "RGB").save(buf, format="JPEG", quality=quality or DEFAULT_JPEG_QUALITY)
    return buf.getvalue()


def encode_image(result, png_bits: int, fmt: dict | None = None) -> bytes:
    """A render's image in ``fmt`` = {"type": "png" | "webp" | "jpeg", "quality": int | None,
    and for PNG "encoder": one of PNG_ENCODERS, absent: the default} (PNG when None).  PNG
    honours the scene's png_bits; WebP and JPEG are 8-bit formats."""
    kind = (fmt or {}).get("type", "png")
    if kind == "png":
        return encode_png(result.channels(png_bits), (fmt or {}).get("encoder") or "default")
    quality = (fmt or {}).get("quality")
    return encode_webp(result.pixels, quality) if kind == "webp" else encode_jpeg(result.pixels, quality)


def decode_png16(data: bytes) -> np.ndarray:
    """(H, W, 3) uint16 of a 16-bit RGB PNG (8-bit ones are scaled by 257).  pypng: a
    decoder independent of the encoders above."""
    w, h, rows, info = pypng.Reader(bytes=data).asRGB()
    out = np.vstack([np.asarray(row, dtype=np.uint16) for row in rows]).reshape(h, w, 3)
    return out if info["bitdepth"] == 16 else out * 257


def decode_png(data: bytes) -> np.ndarray:
    """(H, W, 3) uint8 of an image (Pillow: PNG, WebP, JPEG)."""
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))
