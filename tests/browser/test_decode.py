"""The service's PNGs decoded by Chromium (Debian's, through Playwright), to the bit.

Each image is drawn into a canvas and read back with getImageData: an opaque PNG without
colour chunks is sRGB to the browser, so the canvas holds its bytes unchanged."""

from __future__ import annotations

import base64

import numpy as np
import pytest

from server.encode import PNG_ENCODERS, encode_png, encode_webp
from tests.browser.chromium import chromium


DECODE = """async (url) => {
  const img = new Image();
  img.src = url;
  await img.decode();
  const c = document.createElement('canvas');
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext('2d', {colorSpace: 'srgb'});
  g.drawImage(img, 0, 0);
  return Array.from(g.getImageData(0, 0, c.width, c.height).data);
}"""


@pytest.fixture(scope="module")
def page():
    # sRGB: the canvas then holds an untagged PNG's bytes unchanged.
    with chromium("--force-color-profile=srgb") as browser:
        yield browser.new_page()


def decoded(page, data: bytes, mime: str, shape) -> np.ndarray:
    url = f"data:{mime};base64," + base64.b64encode(data).decode()
    rgba = np.asarray(page.evaluate(DECODE, url), dtype=np.uint8).reshape(shape[0], shape[1], 4)
    assert (rgba[..., 3] == 255).all()
    return rgba[..., :3]


def images():
    rng = np.random.default_rng(7)
    y, x = np.mgrid[0:48, 0:40]
    smooth = np.stack([x * 6, y * 5, 255 - x * 6], -1).astype(np.uint8)
    return {"noise": rng.integers(0, 256, (37, 29, 3), dtype=np.uint8), "smooth": smooth}


@pytest.mark.parametrize("encoder", PNG_ENCODERS)  # ?png=fast's too
@pytest.mark.parametrize("name", ["noise", "smooth"])
def test_chromium_decodes_our_png_to_the_bit(page, name, encoder):
    pixels = images()[name]
    assert np.array_equal(decoded(page, encode_png(pixels, encoder), "image/png", pixels.shape), pixels)


@pytest.mark.parametrize("encoder", PNG_ENCODERS)
def test_chromium_decodes_a_render(page, renderer, encoder):
    from server.scene.parse import parse_scene

    pixels = renderer.render(parse_scene({"width": 96, "height": 80, "msaa": 0})).pixels
    assert np.array_equal(decoded(page, encode_png(pixels, encoder), "image/png", pixels.shape), pixels)


def test_chromium_decodes_lossless_webp_to_the_bit(page):
    pixels = images()["noise"]
    assert np.array_equal(decoded(page, encode_webp(pixels), "image/webp", pixels.shape), pixels)
