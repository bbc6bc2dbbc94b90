"""?png=fast's encoder (server/encode.py: encode_png(..., "fast")): a valid PNG that Pillow
and pypng (decoders independent of the encoder) decode to the same pixels, the Sub filter
on every row at 8 bits, and at 16 bits the default's own bytes.  Chromium decodes it too
(tests/browser/test_decode.py)."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest

from bench.scenes import ENCODER_SCENES
from server.encode import FILTERS, PNG_ENCODERS, decode_png, decode_png16, encode_png
from server.scene.parse import parse_scene
from tests.unit.test_encode import SHAPES, chunks, noise, render_like


def image_data(png: bytes) -> bytes:
    """The decompressed scanlines: every IDAT's payload, inflated by the stdlib's zlib."""
    return zlib.decompress(b"".join(payload for kind, payload in chunks(png) if kind == b"IDAT"))


@pytest.mark.parametrize("shape", SHAPES)
def test_8_bit_round_trip(shape):
    pixels = noise(shape, np.uint8, 11)
    data = encode_png(pixels, "fast")
    assert np.array_equal(decode_png(data), pixels)  # Pillow
    assert np.array_equal(decode_png16(data), pixels.astype(np.uint16) * 257)  # pypng
    assert struct.unpack(">IIBBBBB", chunks(data)[0][1]) == (shape[1], shape[0], 8, 2, 0, 0, 0)


def test_every_row_is_sub_filtered():
    h, w = 37, 29
    raw = image_data(encode_png(render_like(64)[:h, :w].copy(), "fast"))
    assert len(raw) == h * (w * 3 + 1)
    assert set(raw[:: w * 3 + 1]) == {FILTERS["sub"]}


def test_smooth_image_costs_more_than_the_default_and_stays_exact():
    """The trade the choice documents: not the default's bytes (its own encoder ran), the
    same pixels."""
    image = render_like(256)
    fast, default = encode_png(image, "fast"), encode_png(image)
    assert fast != default
    assert np.array_equal(decode_png(fast), decode_png(default))


def test_16_bit_is_the_default():
    pixels = noise((19, 23, 3), np.uint16, 12)
    assert encode_png(pixels, "fast") == encode_png(pixels)
    assert np.array_equal(decode_png16(encode_png(pixels, "fast")), pixels)


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (5, 1), (32, 40)])
def test_a_flipped_view_encodes_as_its_values(shape):
    view = noise((*shape, 4), np.uint8, 13)[::-1, :, :3]  # as a readback is flipped, alpha dropped
    assert np.array_equal(decode_png(encode_png(view, "fast")), view)


def test_an_unknown_encoder_is_refused():
    with pytest.raises(ValueError, match="default, fast"):
        encode_png(noise((2, 2, 3), np.uint8), "fastest")
    assert PNG_ENCODERS == ("default", "fast")


@pytest.mark.parametrize("name", sorted(ENCODER_SCENES))
def test_lossless_on_the_standard_scenes(renderer, assets, name):
    scene = parse_scene(ENCODER_SCENES[name] | {"width": 256, "height": 256}, assets=assets)
    pixels = renderer.render(scene).pixels
    data = encode_png(pixels, "fast")
    assert np.array_equal(decode_png(data), pixels)
    assert np.array_equal(decode_png16(data), pixels.astype(np.uint16) * 257)
