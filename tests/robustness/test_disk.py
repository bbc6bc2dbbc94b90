"""Disk (issue 25): uploads and bakes refused below the free-space floor (507), assets
stored compressed with their amplification bounded (stored bytes / uploaded bytes), loaded
exactly, written atomically (a write the kernel refuses leaves nothing), and ids unchanged
for the same content."""

from __future__ import annotations

import io
import json
import struct
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from fastapi.testclient import TestClient
from PIL import Image

from server.app import create_app
from server.assets.store import AMPLIFICATION, AssetStore, content_id
from server.config import Settings
from server.disk import free_mb
from tests.live import ROOT

FACES = ("px", "nx", "py", "ny", "pz", "nz")


def png(pixels: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(pixels).save(buf, "PNG")
    return buf.getvalue()


def jpeg(pixels: np.ndarray, quality: int) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(pixels).save(buf, "JPEG", quality=quality)
    return buf.getvalue()


def smooth(side: int, seed: int) -> np.ndarray:
    ramp = (np.arange(side, dtype=np.uint32) * 255 // side).astype(np.uint8)
    return np.ascontiguousarray(np.stack([np.broadcast_to(ramp[None, :], (side, side)), np.broadcast_to(ramp[:, None], (side, side)),
                                          np.full((side, side), seed * 40, np.uint8)], axis=-1))


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    root = tmp_path_factory.mktemp("disk")
    with TestClient(create_app(Settings(workers=1, asset_dir=str(root), cpu_workers=1, log_level="WARNING"))) as c:
        yield c, root


def files_in(root) -> set[str]:
    return {p.name for p in root.iterdir()}


# --- the free-space floor ----------------------------------------------------------------


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    """The service with a floor above the disk's real free space: as if the disk were full."""
    root = tmp_path_factory.mktemp("full")
    floor = int(free_mb(root)) + 10_000
    with TestClient(create_app(Settings(workers=1, asset_dir=str(root), min_free_mb=floor, cpu_workers=1))) as c:
        yield c, root, floor


def test_an_upload_below_the_floor_is_507_and_stores_nothing(full):
    client, root, floor = full
    r = client.post("/v1/assets", files={"file": ("a.png", png(smooth(16, 1)))})
    assert r.status_code == 507 and r.json()["type"] == "insufficient_storage", r.text
    assert "SHADEPLAY_MIN_FREE_MB" in r.json()["message"] and str(floor) in r.json()["message"]
    assert r.headers["retry-after"]
    assert files_in(root) == set()


def test_a_bake_below_the_floor_is_507(full):
    client, root, _ = full
    r = client.post("/v1/bake", json={"scene": {"width": 32, "height": 32, "msaa": 0}, "size": 64})
    assert r.status_code == 507 and r.json()["type"] == "insufficient_storage", r.text
    assert files_in(root) == set()


def test_above_the_floor_the_same_upload_is_stored(api):
    client, root = api
    r = client.post("/v1/assets", files={"file": ("a.png", png(smooth(16, 1)))})
    assert r.status_code in (200, 201), r.text


# --- compressed, bounded, exact ------------------------------------------------------------


def test_a_cubemap_is_stored_compressed_and_loads_exactly(api):
    client, root = api
    faces = [smooth(1024, i) for i in range(6)]
    files = {f: (f"{f}.png", png(face)) for f, face in zip(FACES, faces)}
    uploaded = sum(len(v[1]) for v in files.values())
    r = client.post("/v1/assets", files=files)
    assert r.status_code in (200, 201), r.text
    stored = r.json()["bytes"]
    # Raw, the faces are 18 MiB; stored as 2-D differences, deflated, about the PNGs' size.
    print(f"cubemap: {uploaded} bytes uploaded, {stored} stored, {stored / uploaded:.2f}×")
    assert stored < 2 * uploaded and stored < np.stack(faces).nbytes / 20, (stored, uploaded)
    _, arrays = AssetStore(root).load(r.json()["id"])
    assert arrays["faces"].dtype == np.uint8 and np.array_equal(arrays["faces"], np.stack(faces))


@pytest.mark.parametrize("name, make, bound", [
    # stored / uploaded, measured: noise PNG 1.00, flat 0.69, ramps 0.96 (48× before pixels
    # were stored as differences), a noisy JPEG at quality 10 15.7 (the worst real content
    # found; AMPLIFICATION, 32, bounds every upload: below).
    ("noise png", lambda: png(np.random.default_rng(1).integers(0, 256, (512, 512, 3), dtype=np.uint8)), 1.01),
    ("flat png", lambda: png(np.full((512, 512, 3), 90, np.uint8)), 1.0),
    ("ramp png", lambda: png(smooth(512, 2)), 1.2),
    ("noisy jpeg q10", lambda: jpeg(np.random.default_rng(2).integers(0, 256, (512, 512, 3), dtype=np.uint8), 10), 20.0),
])
def test_amplification_is_bounded(api, name, make, bound):
    client, _ = api
    data = make()
    r = client.post("/v1/assets", files={"file": (f"x.{'jpg' if 'jpeg' in name else 'png'}", data)})
    assert r.status_code in (200, 201), r.text
    ratio = r.json()["bytes"] / len(data)
    print(f"{name}: {len(data)} bytes uploaded, {r.json()['bytes']} stored, {ratio:.2f}×")
    assert ratio <= bound, ratio


def instanced_glb(triangles: int, instances: int) -> bytes:
    """A GLB of one mesh of random triangles drawn by ``instances`` nodes, each moved: small
    to send, ``instances`` times its mesh once stored (every instance is its own vertices)."""
    rng = np.random.default_rng(3)
    pos = rng.random((3 * triangles, 3), dtype=np.float32)
    blob = pos.tobytes() + np.arange(3 * triangles, dtype="<u4").tobytes()
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": list(range(instances))}],
           "nodes": [{"mesh": 0, "translation": [float(i), 0.0, 0.0]} for i in range(instances)],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3 * triangles, "type": "VEC3",
                          "min": pos.min(axis=0).tolist(), "max": pos.max(axis=0).tolist()},
                         {"bufferView": 1, "componentType": 5125, "count": 3 * triangles, "type": "SCALAR"}],
           "bufferViews": [{"buffer": 0, "byteLength": pos.nbytes},
                           {"buffer": 0, "byteOffset": pos.nbytes, "byteLength": 12 * triangles}],
           "buffers": [{"byteLength": len(blob)}]}
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    body = struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(blob), b"BIN\0") + blob
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def test_an_upload_stored_past_its_amplification_bound_is_413_and_stores_nothing(api):
    client, root = api
    small = instanced_glb(1000, 4)  # stored about 4× its mesh: under the bound
    r = client.post("/v1/assets", files={"file": ("few.glb", small)})
    assert r.status_code in (200, 201) and r.json()["faces"] == 4000, r.text
    before = files_in(root)
    data = instanced_glb(1000, 400)  # 50 KB, 400 instances: ~30 MB stored, 600×
    r = client.post("/v1/assets", files={"file": ("many.glb", data)})
    assert r.status_code == 413 and r.json()["type"] == "too_large" and r.json()["loc"] == ["file"], r.text
    assert f"{AMPLIFICATION}×" in r.json()["message"], r.json()
    assert files_in(root) == before  # not the asset, not its temporary file


def test_a_bake_is_stored_compressed(api):
    client, root = api
    r = client.post("/v1/bake", json={"scene": {"width": 32, "height": 32, "msaa": 0}, "size": 2048})
    assert r.status_code in (200, 201), r.text
    # 12 MiB of raw texels (what a 136-byte request once stored); stored, deflated.
    assert r.json()["asset"]["bytes"] < 2 * 1024 * 1024, r.json()["asset"]
    _, arrays = AssetStore(root).load(r.json()["asset"]["id"])
    assert arrays["pixels"].shape == (2048, 2048, 3)


def test_ids_are_unchanged_for_the_same_content(api):
    """The id hashes the normalised arrays, not the file: compression changed no id."""
    pixels = np.full((4, 4, 3), 7, np.uint8)
    golden = "sha256:a3d5eee07d48aa75fc0cde6d42097ca0b459bf170ad22b45d7f67580007cd5b0"  # before compression
    assert content_id("image", {"pixels": pixels}) == golden
    client, _ = api
    assert client.post("/v1/assets", files={"file": ("p.png", png(pixels))}).json()["id"] == golden


# --- atomic writes ------------------------------------------------------------------------

FAILING_WRITE = textwrap.dedent("""
    import errno, resource, signal, sys
    import numpy as np
    from server.assets.store import AssetStore
    # The kernel refuses writes past 64 KiB (EFBIG, as ENOSPC would be refused): a real
    # failed write in the middle of the asset, not a mocked one.
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (65536, 65536))
    store = AssetStore(sys.argv[1])
    noise = np.random.default_rng(0).integers(0, 256, (256, 256, 3), dtype=np.uint8)
    try:
        store.put("image", {"pixels": noise}, {"width": 256, "height": 256})
    except OSError as exc:
        print("refused", errno.errorcode[exc.errno])
    else:
        print("written")
""")


def test_a_write_the_kernel_refuses_leaves_nothing(tmp_path):
    out = subprocess.run([sys.executable, "-c", FAILING_WRITE, str(tmp_path)], cwd=ROOT, capture_output=True, text=True,
                         timeout=120)
    assert out.stdout.strip() == "refused EFBIG", (out.stdout, out.stderr)
    assert list(tmp_path.iterdir()) == []  # no half asset, no temporary file
