"""The PNG encoder is lossless at 8 and 16 bits, whatever the level and strategy."""

from __future__ import annotations

import zlib

import numpy as np
import pytest

from server.encode import decode_png, decode_png16, encode_png


@pytest.mark.parametrize("shape", [(1, 1, 3), (7, 13, 3), (64, 48, 3)])
@pytest.mark.parametrize("level,strategy", [(0, zlib.Z_DEFAULT_STRATEGY), (1, zlib.Z_RLE), (6, zlib.Z_DEFAULT_STRATEGY), (9, zlib.Z_RLE)])
def test_8_bit_round_trip(shape, level, strategy):
    pixels = np.random.default_rng(1).integers(0, 256, shape, dtype=np.uint8)
    assert np.array_equal(decode_png(encode_png(pixels, level, strategy)), pixels)


@pytest.mark.parametrize("shape", [(1, 1, 3), (7, 13, 3), (64, 48, 3)])
@pytest.mark.parametrize("level", [0, 1, 6])
def test_16_bit_round_trip(shape, level):
    # Values that differ in the low byte only, and the extremes, catch a byte-order slip.
    rng = np.random.default_rng(2)
    pixels = rng.integers(0, 65536, shape, dtype=np.uint16)
    pixels.flat[0], pixels.flat[-1] = 0x00FF, 0xFF00
    assert np.array_equal(decode_png16(encode_png(pixels, level)), pixels)


def test_run_length_strategy_is_smaller_on_a_render_like_image():
    # Background, a flat disc and a gradient: the runs Z_RLE is chosen for.
    y, x = np.mgrid[0:256, 0:256]
    disc = (x - 128) ** 2 + (y - 128) ** 2 < 90**2
    image = np.where(disc[..., None], np.stack([x, y, 255 - x], -1) // 2, 25).astype(np.uint8)
    rle = encode_png(image, 1, zlib.Z_RLE)
    default = encode_png(image, 1, zlib.Z_DEFAULT_STRATEGY)
    assert len(rle) < len(default)
