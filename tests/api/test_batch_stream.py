"""POST /v1/render/batch streams its ZIP (issue 25): PNGs as scenes finish, the manifest
last with attempts per scene; a batch that could pass SHADEPLAY_MAX_OUTPUT_BYTES refused
up front (413 naming it); real output past the cap ends the rest with the limit's error;
a scene whose render process died on every try is the service's 503, not a failure."""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest
from fastapi.testclient import TestClient

from server.api import batch
from server.api.models import BatchManifest
from server.app import create_app
from server.config import Settings
from server.errors import RenderFailed, ShadeplayError

MiB = 1024 * 1024
# White noise from an integer hash of the pixel (GLSL 4.10 has uint): PNG cannot shrink it.
NOISE = """#version 410 core
out vec4 c;
uint hash(uint x) { x ^= x >> 16; x *= 0x7feb352du; x ^= x >> 15; x *= 0x846ca68bu; x ^= x >> 16; return x; }
void main() {
    uvec2 p = uvec2(gl_FragCoord.xy);
    uint h = hash(p.x * 1664525u + hash(p.y));
    c = vec4(float(h & 255u), float((h >> 8) & 255u), float((h >> 16) & 255u), 255.0) / 255.0;
}
"""


@pytest.fixture(scope="module")
def api():
    with TestClient(create_app(Settings(workers=2, max_output_bytes=MiB, log_level="WARNING"))) as c:
        yield c


def unzip(r) -> tuple[zipfile.ZipFile, dict]:
    zf = zipfile.ZipFile(io.BytesIO(r.content))
    assert zf.testzip() is None  # every member's CRC checks
    return zf, json.loads(zf.read("manifest.json"))


def test_the_zip_is_streamed_with_the_manifest_last(api):
    scenes = [{"width": 64 + i, "height": 48, "msaa": 0} for i in range(5)] + [{"width": -1}]
    r = api.post("/v1/render/batch", json={"scenes": scenes})
    assert r.status_code == 200 and r.headers["content-type"] == "application/zip"
    assert "x-shadeplay-failed" not in r.headers  # unknowable when the status line is sent
    zf, manifest = unzip(r)
    BatchManifest.model_validate(manifest)
    assert zf.namelist()[-1] == "manifest.json" and sorted(zf.namelist()[:-1]) == [f"{i:03d}.png" for i in range(5)]
    assert (manifest["count"], manifest["ok"], manifest["failed"], manifest["infrastructure_errors"]) == (6, 5, 1, 0)
    assert [e["attempts"] for e in manifest["results"]] == [1] * 5 + [0]
    # Each PNG is the scene's own render, byte for byte.
    assert zf.read("002.png") == api.post("/v1/render", json=scenes[2]).content


def test_a_batch_that_could_pass_the_output_cap_is_refused_up_front(api):
    # 1024² RGB is 3 MiB raw: over the 1 MiB cap before anything renders.
    r = api.post("/v1/render/batch", json={"scenes": [{"width": 1024, "height": 1024}]})
    assert r.status_code == 413 and r.json()["type"] == "too_large" and r.json()["loc"] == ["scenes"], r.text
    assert "SHADEPLAY_MAX_OUTPUT_BYTES" in r.json()["message"] and str(MiB) in r.json()["message"]
    # 16 bits a channel doubles the estimate: 320² is under the cap at 8 bits, over it at 16.
    sixteen = {"width": 420, "height": 420, "quality": {"precision": "rgba16f", "png_bits": 16}}
    assert api.post("/v1/render/batch", json={"scenes": [dict(sixteen, quality={})]}).status_code == 200
    assert api.post("/v1/render/batch", json={"scenes": [sixteen]}).status_code == 413


def test_the_estimate_bounds_a_real_png(api):
    """The estimate is an upper bound: a sphere of noise, which PNG cannot shrink, stays under it."""
    from server.scene.parse import parse_scene

    for quality in ({}, {"precision": "rgba16f", "png_bits": 16}):
        data = {"width": 300, "height": 200, "msaa": 0, "shader": {"fragment": NOISE}, "quality": quality}
        png = api.post("/v1/render", json=data).content
        bound = batch.output_bound(parse_scene(data, Settings()))
        assert 0 < len(png) <= bound, (len(png), bound)


def test_output_past_the_cap_ends_the_remaining_scenes(api, monkeypatch):
    # The estimate is a bound (above), so only a broken estimate lets real bytes reach the
    # cap: break it here, and the stream's own count must still stop at the limit.
    monkeypatch.setattr(batch, "output_bound", lambda scene: 1)
    scenes = [{"width": 400, "height": 400 + i, "msaa": 0, "shader": {"fragment": NOISE}} for i in range(5)]
    r = api.post("/v1/render/batch", json={"scenes": scenes})
    assert r.status_code == 200
    zf, manifest = unzip(r)
    ok = [e for e in manifest["results"] if e["status"] == 200]
    over = [e for e in manifest["results"] if e["status"] == 413]
    assert ok and over and len(ok) + len(over) == 5, manifest
    assert all("SHADEPLAY_MAX_OUTPUT_BYTES" in e["error"]["message"] for e in over)
    assert sum(zf.getinfo(e["file"]).file_size for e in ok) <= MiB


def test_a_crash_on_every_try_is_an_infrastructure_error_not_a_failure():
    died = RenderFailed("the render process died while rendering; it has been replaced")
    died.attempts = 3
    entry = batch._entry(0, died)
    assert entry["status"] == 503 and entry["error"]["type"] == "infrastructure_error" and entry["attempts"] == 3
    assert "3 tries" in entry["error"]["message"]
    assert batch._entry(1, RenderFailed("x"))["attempts"] == 1  # before the pool counts attempts
    bad = batch._entry(2, ShadeplayError("render_timeout", "too slow", status=504))
    assert bad["status"] == 504 and bad["error"]["type"] == "render_timeout"


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_the_estimate_bounds_the_encoder_on_white_noise(dtype):
    """The encoder's worst case: every pixel random, which deflate can only store."""
    from types import SimpleNamespace

    from server.encode import encode_png

    h, w = 300, 257
    pixels = np.random.default_rng(5).integers(0, np.iinfo(dtype).max, (h, w, 3), dtype=dtype, endpoint=True)
    scene = SimpleNamespace(width=w, height=h, quality=SimpleNamespace(png_bits=16 if dtype == np.uint16 else 8))
    png = encode_png(pixels)
    assert pixels.nbytes < len(png) <= batch.output_bound(scene), (pixels.nbytes, len(png), batch.output_bound(scene))
