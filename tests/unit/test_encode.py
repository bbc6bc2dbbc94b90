"""The encoders: every PNG is valid and lossless at 8 and 16 bits, decoded by Pillow and
pypng (decoders independent of the encoders); WebP lossless is exact and JPEG close (tests/browser/test_decode.py
decodes the same PNGs in Chromium; tests/gpu/test_encode_renders.py holds the chosen
encoder to its size on real renders)."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest

from server.encode import (
    FILTERS,
    decode_png,
    decode_png16,
    encode_jpeg,
    encode_png,
    encode_webp,
    frame_png,
)

SHAPES = [(1, 1, 3), (1, 7, 3), (7, 1, 3), (7, 13, 3), (64, 48, 3)]


def noise(shape, dtype, seed=1):
    info = np.iinfo(dtype)
    return np.random.default_rng(seed).integers(0, info.max + 1, shape, dtype=dtype)


def render_like(side=256):
    """Background, a shaded disc and a band of texture: what a render has."""
    y, x = np.mgrid[0:side, 0:side]
    disc = (x - side / 2) ** 2 + (y - side / 2) ** 2 < (0.35 * side) ** 2
    shade = np.stack([x, y, side - 1 - x], -1) * (255 / side)
    img = np.where(disc[..., None], shade, 25.0)
    img[: side // 8] = noise((side // 8, side, 3), np.uint8, 3)
    return img.astype(np.uint8)


def chunks(data: bytes) -> list[tuple[bytes, bytes]]:
    """(type, payload) of each chunk, checking length and CRC as a decoder would."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    out, i = [], 8
    while i < len(data):
        (n,) = struct.unpack(">I", data[i : i + 4])
        kind, payload = data[i + 4 : i + 8], data[i + 8 : i + 8 + n]
        (crc,) = struct.unpack(">I", data[i + 8 + n : i + 12 + n])
        assert crc == zlib.crc32(kind + payload), kind
        out.append((kind, payload))
        i += 12 + n
    return out


@pytest.mark.parametrize("shape", SHAPES)
def test_8_bit_round_trip(shape):
    pixels = noise(shape, np.uint8)
    data = encode_png(pixels)
    assert np.array_equal(decode_png(data), pixels)  # Pillow
    assert np.array_equal(decode_png16(data), pixels.astype(np.uint16) * 257)  # pypng


@pytest.mark.parametrize("shape", SHAPES)
def test_16_bit_round_trip(shape):
    # Values that differ in the low byte only, and the extremes, catch a byte-order slip.
    pixels = noise(shape, np.uint16, 2)
    pixels.flat[0], pixels.flat[-1] = 0x00FF, 0xFF00
    data = encode_png(pixels)
    assert np.array_equal(decode_png16(data), pixels)
    ihdr = chunks(data)[0]
    assert ihdr[0] == b"IHDR" and struct.unpack(">IIBBBBB", ihdr[1]) == (shape[1], shape[0], 16, 2, 0, 0, 0)


@pytest.mark.parametrize("filter_name", sorted(FILTERS))
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_framing_is_a_valid_png_for_every_filter(filter_name, dtype):
    pixels = noise((19, 23, 3), dtype, 4)
    data = frame_png(pixels, filter_name, lambda d: zlib.compress(d, 1))
    assert [k for k, _ in chunks(data)] == [b"IHDR", b"IDAT", b"IEND"]
    # Every row carries the filter's type byte.
    raw = zlib.decompress(chunks(data)[1][1])
    stride = 23 * 3 * np.dtype(dtype).itemsize + 1
    assert set(raw[::stride]) == {FILTERS[filter_name]}
    want = pixels if dtype == np.uint16 else pixels.astype(np.uint16) * 257
    assert np.array_equal(decode_png16(data), want)
    if dtype == np.uint8:
        assert np.array_equal(decode_png(data), pixels)


def test_a_strided_view_encodes_as_its_values():
    base = noise((32, 40, 4), np.uint8, 5)
    view = base[::-1, :, :3]  # as a readback is flipped and its alpha dropped
    assert np.array_equal(decode_png(encode_png(np.ascontiguousarray(view))), view)
    deep = noise((32, 40, 4), np.uint16, 6)[::-1, :, :3]
    assert np.array_equal(decode_png16(encode_png(deep)), deep)


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (5, 1)])
def test_a_flipped_view_one_pixel_thin_encodes(shape):
    """numpy calls a flipped view 1 pixel high or wide contiguous, negative strides and all
    (np.ascontiguousarray hands it back as it is); libpng must still get rows it can read."""
    for dtype, decode in ((np.uint8, decode_png), (np.uint16, decode_png16)):
        view = noise((*shape, 4), dtype, 7)[::-1, :, :3]
        assert np.array_equal(decode(encode_png(view)), view)


def test_webp_lossless_is_exact_and_lossy_is_close():
    image = render_like(64)
    assert np.array_equal(decode_png(encode_webp(image)), image)
    lossy = decode_png(encode_webp(image, 80)).astype(float)
    assert np.sqrt(np.mean((lossy - image) ** 2)) < 25


def test_jpeg_is_close():
    image = render_like(64)
    out = decode_png(encode_jpeg(image, 95)).astype(float)
    assert out.shape == image.shape and np.sqrt(np.mean((out - image) ** 2)) < 25
