"""POST /v1/render?png=fast: a faster PNG encoder that costs bytes (docs/api.md).  The same
pixels as the default's PNG; its own ETag, so that If-None-Match and the PNG cache keep the
two encoders' bytes apart; an unknown value is a 422 naming the parameter and the values."""

from __future__ import annotations

import zlib

import numpy as np
import pytest

from server.encode import FILTERS, decode_png, decode_png16
from tests.unit.test_encode import chunks

SCENE = {"width": 64, "height": 48, "msaa": 0}


def post(client, body=SCENE, params=None, **headers):
    r = client.post("/v1/render", json=body, params=params, headers=headers)
    assert r.status_code in (200, 304), r.text
    return r


def row_filters(png: bytes, width: int) -> set[int]:
    raw = zlib.decompress(b"".join(p for k, p in chunks(png) if k == b"IDAT"))
    return set(raw[:: width * 3 + 1])


def test_fast_is_the_default_pixels_under_its_own_etag(client):
    default, fast = post(client), post(client, params={"png": "fast"})
    assert fast.headers["content-type"] == "image/png"
    assert np.array_equal(decode_png(fast.content), decode_png(default.content))
    assert fast.headers["etag"] != default.headers["etag"]
    assert row_filters(fast.content, SCENE["width"]) == {FILTERS["sub"]}  # its encoder ran
    # ?png=default is the PNG without the parameter: the same ETag and bytes.
    named = post(client, params={"png": "default"})
    assert named.headers["etag"] == default.headers["etag"] and named.content == default.content


def test_the_cache_keeps_the_encoders_apart(client):
    body = dict(SCENE, background=[0.31, 0.17, 0.52])  # a scene of its own: nothing cached yet
    fast = post(client, body, {"png": "fast"})
    default = post(client, body)
    assert default.headers["x-shadeplay-cache"] == "miss"  # not the fast PNG from the cache
    assert row_filters(default.content, SCENE["width"]) != {FILTERS["sub"]}
    again = post(client, body, {"png": "fast"})
    assert again.headers["x-shadeplay-cache"] == "hit" and again.content == fast.content


def test_an_etag_revalidates_its_own_encoder_only(client):
    fast = post(client, params={"png": "fast"})
    assert post(client, params={"png": "fast"}, **{"if-none-match": fast.headers["etag"]}).status_code == 304
    other = post(client, **{"if-none-match": fast.headers["etag"]})
    assert other.status_code == 200 and other.headers["etag"] != fast.headers["etag"]


def test_previews_ignore_it(client):
    webp = post(client, accept="image/webp")
    also = post(client, params={"png": "fast"}, accept="image/webp")
    assert also.headers["etag"] == webp.headers["etag"] and also.content == webp.content


def test_sixteen_bit_fast_is_exact(client):
    body = dict(SCENE, quality={"precision": "rgba16f", "png_bits": 16})
    default, fast = post(client, body), post(client, body, {"png": "fast"})
    assert np.array_equal(decode_png16(fast.content), decode_png16(default.content))


@pytest.mark.parametrize("value", ["fastest", "FAST", "", "fast,default", "1"])
def test_an_unknown_encoder_is_a_422_naming_the_values(client, value):
    r = client.post("/v1/render", json=SCENE, params={"png": value})
    assert r.status_code == 422
    body = r.json()
    assert body["loc"] == ["png"] and body["message"] == "png: one of default, fast (the PNG encoder)", body
