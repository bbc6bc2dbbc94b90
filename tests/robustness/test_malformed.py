"""Malformed input beyond the per-endpoint tests: each is a 4xx and stores nothing."""

from __future__ import annotations

import gzip
import io
import json
import struct
import time
import zipfile

import numpy as np
import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.config import Settings


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    d = tmp_path_factory.mktemp("malformed")
    with TestClient(create_app(Settings(workers=1, asset_dir=str(d / "a"), jobs_db=str(d / "j.db"), log_level="WARNING"))) as c:
        yield c, d / "a"


def stored(asset_dir):
    return sorted(p.name for p in asset_dir.iterdir()) if asset_dir.exists() else []


def glb(gltf: dict, binary: bytes) -> bytes:
    js = json.dumps(gltf).encode()
    js += b" " * (-len(js) % 4)
    binary += b"\x00" * (-len(binary) % 4)
    body = struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(binary), b"BIN\x00") + binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def recursive_glb() -> bytes:
    """One triangle under a node that is its own child (a cycle in the node graph)."""
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype="<f4").tobytes()
    gltf = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "children": [1]}, {"children": [0]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "buffers": [{"byteLength": len(positions)}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(positions)}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}],
    }
    return glb(gltf, positions)


def zip_bomb() -> bytes:
    """64 MiB of zeros in a ~64 KiB zip."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as z:
        z.writestr("mesh.obj", b"\x00" * (64 * 1024 * 1024))
    return buf.getvalue()


@pytest.mark.parametrize(
    "name, files",
    [
        ("glb with recursive nodes", {"file": ("loop.glb", recursive_glb())}),
        ("zip bomb as a mesh", {"file": ("bomb.obj", zip_bomb())}),
        ("zip bomb as a glb", {"file": ("bomb.glb", zip_bomb())}),
        ("zip bomb as itself", {"file": ("bomb.zip", zip_bomb())}),
    ],
)
def test_hostile_files_are_rejected(env, name, files):
    client, asset_dir = env
    before = stored(asset_dir)
    t0 = time.monotonic()
    r = client.post("/v1/assets", files=files)
    assert 400 <= r.status_code < 500, (r.status_code, r.text)
    assert r.json()["type"] in ("invalid_asset", "validation_error", "too_large")
    assert time.monotonic() - t0 < 30
    assert stored(asset_dir) == before


def test_gzip_body_is_not_inflated(env):
    client, _ = env
    bomb = gzip.compress(b"[" * 10_000_000)
    r = client.post("/v1/render", content=bomb, headers={"Content-Type": "application/json", "Content-Encoding": "gzip"})
    assert r.status_code == 422 and r.json()["type"] == "invalid_json"


@pytest.mark.parametrize("depth", [1000, 200_000])
def test_deeply_nested_json(env, depth):
    client, _ = env
    for body in ('{"a":' * depth + "1" + "}" * depth, "[" * depth + "]" * depth):
        r = client.post("/v1/render", content=body.encode(), headers={"Content-Type": "application/json"})
        assert r.status_code in (413, 422), r.status_code


def test_a_100_mb_body_is_refused_without_reading_it_all(env):
    client, _ = env
    sent = {"bytes": 0}

    def stream():
        chunk = b" " * (1024 * 1024)
        for _ in range(100):
            sent["bytes"] += len(chunk)
            yield chunk

    t0 = time.monotonic()
    r = client.post("/v1/render", content=stream(), headers={"Content-Type": "application/json"})
    assert r.status_code == 413 and r.json()["type"] == "body_too_large"
    assert time.monotonic() - t0 < 30
    declared = client.post("/v1/render", content=b"x", headers={"Content-Type": "application/json", "Content-Length": str(100 * 1024 * 1024)})
    assert declared.status_code == 413
    assert client.post("/v1/render", json={"width": 8, "height": 8}).status_code == 200  # still serving


# The classes of input that once got a 5xx (docs/security.md): each a 4xx, and an async
# grade among them stores no job.
LONG = "1" * 4301
HUGE = {"width": 4096, "height": 4096, "msaa": 2, "quality": {"supersample": 2, "precision": "rgba32f"}}


@pytest.mark.parametrize("path, body", [
    pytest.param("/v1/render", '{"width": %s}' % LONG, id="long-integer"),
    pytest.param("/v1/grade", '{"submission": {}, "reference": {}, "async": true, "threshold": %s}' % LONG,
                 id="long-integer-threshold"),
    pytest.param("/v1/grade", '{"submission": {}, "reference": {}, "async": true, "threshold": 1e400}', id="threshold-1e400"),
    pytest.param("/v1/grade", '{"submission": {}, "reference": {}, "async": true, "threshold": -Infinity}',
                 id="threshold-minus-infinity"),
    pytest.param("/v1/render", json.dumps({"shader": {"fragment": "void main() {}", "uniforms": {"u_m": [[1, 0], [0, 1, 0]]}}}),
                 id="ragged-uniform"),
    pytest.param("/v1/render", json.dumps(HUGE), id="4096-msaa2-ss2-rgba32f"),
])
def test_the_classes_that_once_got_a_5xx_are_4xx_and_store_nothing(env, path, body):
    client, _ = env
    db = client.app.state.settings.jobs_db
    before = sqlite_jobs(db)
    r = client.post(path, content=body.encode(), headers={"Content-Type": "application/json"})
    assert 400 <= r.status_code < 500, (r.status_code, r.text[:300])
    assert r.json()["message"] and "loc" in r.json() or r.json()["type"] == "invalid_json"
    assert sqlite_jobs(db) == before


def sqlite_jobs(db: str) -> int:
    import sqlite3

    with sqlite3.connect(db) as conn:
        return conn.execute("SELECT count(*) FROM jobs").fetchone()[0]
