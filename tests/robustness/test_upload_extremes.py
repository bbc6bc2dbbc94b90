"""Uploads at the numeric extremes (docs/uploads.md): coordinates checked on the float32
values stored, empty and degenerate meshes, bad normals, decompression bombs refused from
their headers, metadata from what was stored, messages free of Python internals, and a
Hypothesis property: every accepted mesh renders finite float32 pixels that agree with
the float64 reference."""

from __future__ import annotations

import io
import math
import re
import struct
import time
import zlib
from types import SimpleNamespace
from unittest import mock

import numpy as np
import pytest
import trimesh
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings, strategies as st
from PIL import Image, ImageFile

from server.app import create_app
from server.assets.ingest import read_image
from server.assets.store import AssetStore
from server.config import Settings
from server.errors import ShadeplayError
from server.scene.parse import parse_scene
from tests.support import interior

LIMITS = dict(max_mesh_faces=5000, max_upload_bytes=4 * 1024 * 1024, max_texture_side=512)
F32_TINY = float(np.finfo(np.float32).tiny)


@pytest.fixture(scope="module")
def env(assets):
    """The app storing into the same directory as the in-process renderer's assets."""
    with TestClient(create_app(Settings(workers=1, asset_dir=str(assets.store.root), log_level="WARNING", **LIMITS))) as c:
        yield c, assets


def post(client, files, data=None):
    return client.post("/v1/assets", files=files, data=data or {})


def stored(assets) -> set[str]:
    return {p.name for p in assets.store.root.iterdir()}


def obj(vertices, faces, normals=None, uvs=None) -> bytes:
    """An OBJ with exact float reprs; faces count from 0 here (written from 1)."""
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in np.asarray(vertices, dtype=np.float64).tolist()]
    lines += [f"vn {x!r} {y!r} {z!r}" for x, y, z in np.asarray(normals, dtype=np.float64).tolist()] if normals is not None else []
    lines += [f"vt {u!r} {v!r}" for u, v in np.asarray(uvs, dtype=np.float64).tolist()] if uvs is not None else []
    corner = "{0}//{0}" if normals is not None and uvs is None else "{0}/{0}" if uvs is not None and normals is None else \
        "{0}/{0}/{0}" if uvs is not None else "{0}"
    lines += ["f " + " ".join(corner.format(i + 1) for i in f) for f in faces]
    return ("\n".join(lines) + "\n").encode()


def ply(vertices, faces, normals=None) -> bytes:
    """A binary PLY with float64 coordinates (so 1e39 survives until our float32 check)."""
    v = np.asarray(vertices, dtype="<f8")
    props = ["x", "y", "z"] + (["nx", "ny", "nz"] if normals is not None else [])
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(v)}\n" + "".join(f"property double {p}\n" for p in props)
            + f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n").encode()
    body = (np.hstack([v, np.asarray(normals, dtype="<f8")]) if normals is not None else v).tobytes()
    f = np.zeros(len(faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    f["n"], f["i"] = 3, faces
    return head + body + f.tobytes()


TRI = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
QUAD = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]
QUAD_FACES = [[0, 1, 2], [1, 3, 2]]


def rejected(client, assets, files, status=422):
    before = stored(assets)
    r = post(client, files)
    assert r.status_code == status, (r.status_code, r.text)
    body = r.json()
    assert body["loc"] == ["file"], body
    assert stored(assets) == before  # nothing stored, not even a temporary file
    return body["message"]


# --- 1. bounds, on the float32 values -------------------------------------------------


@pytest.mark.parametrize("value, why", [(1e39, "overflows float32"), (3.5e38, "overflows float32"), (-2e9, "beyond ±1e9"),
                                        (3e38, "beyond ±1e9"), (float("nan"), "not a number"), (float("inf"), "infinite")])
@pytest.mark.parametrize("fmt", ["obj", "ply"])
def test_coordinates_out_of_bounds_are_422_naming_the_first_vertex(env, fmt, value, why):
    client, assets = env
    vertices = np.array(QUAD + [[0.5, 0.5, 0.0], [0.2, 0.2, 0.0]])
    vertices[3, 1] = value
    vertices[4, 2] = value  # a second offender: the message names the first
    data = obj(vertices, QUAD_FACES) if fmt == "obj" else ply(vertices, QUAD_FACES)
    message = rejected(client, assets, {"file": (f"m.{fmt}", data)})
    assert "vertex 3 " in message and "±1e9" in message and why in message and "y = " in message, message


def test_nonfinite_obj_vertex_is_named_by_its_index(env):
    client, assets = env
    message = rejected(client, assets, {"file": ("m.obj", obj([TRI[0], TRI[1], [float("nan"), 1, 0]], [[0, 1, 2]]))})
    assert "vertex 2 " in message and "x = nan" in message and "±1e9" in message, message


def test_the_bound_is_checked_after_rounding_to_float32(env):
    """float32's spacing at 1e9 is 64: 1e9 + 30 is stored as 1e9 (accepted), 1e9 + 40 as
    1e9 + 64 (over the bound).  Both are over 1e9 in float64."""
    client, assets = env
    ok = post(client, {"file": ("edge.ply", ply([[0, 0, 0], [1e9 + 30, 0, 0], [0, 1, 0]], [[0, 1, 2]]))})
    assert ok.status_code in (200, 201), ok.text
    assert ok.json()["bounds"][1][0] == 1e9  # what was stored, not the file's 1000000030
    message = rejected(client, assets, {"file": ("over.ply", ply([[0, 0, 0], [1e9 + 40, 0, 0], [0, 1, 0]], [[0, 1, 2]]))})
    assert "vertex 1 " in message and "±1e9" in message


def test_two_infinite_files_no_longer_share_an_id(env):
    """1e39 and 3.5e38 both became inf in float32, and got one content id: now neither is stored."""
    client, assets = env
    for v in (1e39, 3.5e38):
        rejected(client, assets, {"file": ("inf.obj", obj([TRI[0], [v, 0, 0], TRI[2]], [[0, 1, 2]]))})


@pytest.mark.parametrize("size", [1e-30, 1e-10, 5e-10])
def test_an_extent_under_1e_minus_9_is_422(env, size):
    client, assets = env
    message = rejected(client, assets, {"file": ("tiny.obj", obj(np.array(TRI) * size, [[0, 1, 2]]))})
    assert "extent" in message and "1e-9" in message, message


def test_an_extent_of_1e_minus_8_is_accepted(env):
    client, assets = env
    r = post(client, {"file": ("small.obj", obj(np.array(TRI) * 1e-8, [[0, 1, 2]]))})
    assert r.status_code in (200, 201), r.text
    assert r.json()["degenerate_faces"] == 0


def test_subnormal_coordinates_are_flushed_to_zero_and_counted(env):
    """1e-40 is a float32 subnormal, which llvmpipe flushes to 0: the store keeps the 0."""
    client, assets = env
    r = post(client, {"file": ("sub.ply", ply([[0, 0, 0], [1, 1e-40, 0], [0, 1, -3e-39]], [[0, 1, 2]]))})
    assert r.status_code in (200, 201), r.text
    meta = r.json()
    assert meta["subnormals_flushed"] == 2
    positions = assets.store.load(meta["id"])[1]["positions"]
    assert positions[1, 1] == 0 and positions[2, 2] == 0
    assert not ((positions != 0) & (np.abs(positions) < F32_TINY)).any()


# --- 2. degenerate geometry and normals -------------------------------------------------

# At 1e6 float32's spacing is 0.0625: corners 0.01 apart there coincide once stored.
FAR = 1e6


@pytest.mark.parametrize("name, vertices, faces", [
    ("three identical vertices", [[1, 1, 1]] * 3, [[0, 1, 2]]),
    ("collinear", [[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]]),
    ("two triangles with repeated corners", [[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1], [1, 2, 2]]),
    ("zero area only in float32", [[FAR, 0, 0], [FAR + 0.01, 0, 0], [FAR, 0, 1]], [[0, 1, 0], [0, 1, 1]]),
])
def test_a_mesh_of_zero_area_triangles_is_422(env, name, vertices, faces):
    client, assets = env
    message = rejected(client, assets, {"file": ("flat.ply", ply(vertices, faces))})
    assert "zero area" in message or "extent" in message, message
    if name != "three identical vertices":  # that one has no extent at all: the extent rule names it
        assert ("only triangle has" if len(faces) == 1 else f"all {len(faces)} triangles have") in message, message
        assert "zero area in float32" in message, message


def test_float32_degeneracy_is_what_counts(env):
    """A triangle with corners 0.01 apart at x = 1e6 has area 0.005 in float64 and none in
    float32; with one proper triangle beside it the mesh is accepted, the sliver counted."""
    client, assets = env
    vertices = [[FAR, 0, 0], [FAR + 0.01, 0, 0], [FAR, 0.01, 0], [FAR, 0, 0], [FAR + 1, 0, 0], [FAR, 1, 0]]
    r = post(client, {"file": ("sliver.ply", ply(vertices, [[0, 1, 2], [3, 4, 5]]))})
    assert r.status_code in (200, 201), r.text
    assert r.json()["degenerate_faces"] == 1 and r.json()["faces"] == 2


def test_some_degenerate_triangles_are_accepted_and_counted(env):
    client, assets = env
    sphere = trimesh.creation.icosphere(subdivisions=1)
    faces = np.vstack([sphere.faces, [[0, 0, 1], [2, 3, 3], [4, 4, 4]]])
    r = post(client, {"file": ("s.ply", ply(sphere.vertices, faces))})
    assert r.status_code in (200, 201), r.text
    meta = r.json()
    assert meta["degenerate_faces"] == 3 and meta["faces"] == len(faces)


def grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    """A flat n × n grid over [-1, 1]² facing +z, two triangles per cell."""
    u, v = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n))
    vertices = np.stack([u.ravel(), v.ravel(), np.zeros(n * n)], axis=1)
    quads = [(i * n + j, i * n + j + 1, (i + 1) * n + j, (i + 1) * n + j + 1) for i in range(n - 1) for j in range(n - 1)]
    return vertices, np.array([t for a, b, c, d in quads for t in ((a, b, d), (a, d, c))], dtype=np.int64)


def test_bad_normals_are_renormalised_or_recomputed_and_counted(env):
    """Given normals on a flat grid facing +z: zero, NaN and 1e-20 (under 1e-12: no
    direction) are recomputed from the faces; 1e30 and 7 times +z, and a 1e300-long one,
    and 1.01 long, are renormalised; a tilted one 1.0005 long and one 0.9995 long are made
    unit, within the 1e-3 tolerance, and not counted."""
    client, assets = env
    vertices, faces = grid(3)
    tilt = np.array([0.6, 0.0, 0.8]) * 1.0005
    normals = np.array([[0, 0, 0], [np.nan, 0, 1], [0, 0, 1e-20], [0, 0, 1e30], [0, 0, 7], tilt, [0, 1e300, 1e300],
                        [0, 0, 1.01], [0, 0, 0.9995]])
    r = post(client, {"file": ("n.ply", ply(vertices, faces, normals))})
    assert r.status_code in (200, 201), r.text
    meta = r.json()
    assert meta["normals"] == {"given": True, "renormalised": 4, "recomputed": 3, "defaulted": 0}, meta["normals"]
    n = assets.store.load(meta["id"])[1]["normals"].astype(np.float64)
    assert np.isfinite(n).all() and np.allclose(np.linalg.norm(n, axis=1), 1, atol=1e-6)
    assert np.allclose(n[[0, 1, 2, 3, 4, 7, 8]], [0, 0, 1], atol=1e-6)
    assert np.allclose(n[5], tilt / np.linalg.norm(tilt), atol=1e-6)  # its direction kept
    assert np.allclose(n[6], [0, 2 ** -0.5, 2 ** -0.5], atol=1e-6)
    again = post(client, {"file": ("n.obj", obj(vertices, faces, normals))})  # OBJ reads the same
    assert again.json()["normals"] == meta["normals"], again.text


def test_a_vertex_with_no_direction_anywhere_gets_plus_z(env):
    """A zero normal on a vertex whose only triangle is degenerate: nothing to recompute
    from, so +z, counted as defaulted."""
    client, assets = env
    vertices = TRI + [[5, 5, 5]]
    normals = [[0, 0, 1]] * 3 + [[0, 0, 0]]
    r = post(client, {"file": ("d.ply", ply(vertices, [[0, 1, 2], [3, 3, 0]], normals))})
    assert r.status_code in (200, 201), r.text
    assert r.json()["normals"]["defaulted"] == 1 and r.json()["degenerate_faces"] == 1
    assert np.allclose(assets.store.load(r.json()["id"])[1]["normals"][3], [0, 0, 1])


def test_nonfinite_uvs_are_dropped_and_said(env):
    client, assets = env
    r = post(client, {"file": ("uv.obj", obj(TRI, [[0, 1, 2]], uvs=[[0, 0], [1e39, 0], [0, 1]]))})
    assert r.status_code in (200, 201), r.text
    assert r.json()["has_uvs"] is False and r.json()["uvs_dropped"] == 1
    assert "uvs" not in assets.store.load(r.json()["id"])[1]


# --- 4. metadata from the stored values -------------------------------------------------


def test_metadata_comes_from_the_stored_float32_values(env):
    client, assets = env
    vertices = [[0.1, -0.3, 1 / 3], [1.7, 0.2, 0.0], [0.0, 2.9, -1e-3]]
    r = post(client, {"file": ("m.obj", obj(vertices, [[0, 1, 2], [0, 2, 1]]))})
    assert r.status_code in (200, 201), r.text
    meta = r.json()
    arrays = assets.store.load(meta["id"])[1]
    p = arrays["positions"]
    assert p.dtype == np.float32
    assert meta["bounds"] == [p.min(axis=0).astype(float).tolist(), p.max(axis=0).astype(float).tolist()]
    assert meta["bounds"][0][0] == float(np.float32(0.0)) and meta["bounds"][1][2] == float(np.float32(1 / 3)) != 1 / 3
    assert meta["faces"] == len(arrays["indices"]) == 2 and meta["vertices"] == len(p)
    assert client.get(f"/v1/assets/{meta['id']}").json() == meta


def test_a_second_upload_reports_its_own_repairs(env):
    """Same stored content, different files: the 200 describes the file just sent."""
    client, assets = env
    clean = post(client, {"file": ("a.obj", obj([[0, 0, 0], [2, 0, 0], [0, 2, 0]], [[0, 1, 2]]))})
    flushed = post(client, {"file": ("b.obj", obj([[0, 0, 0], [2, 1e-41, 0], [0, 2, 0]], [[0, 1, 2]]))})
    assert flushed.json()["id"] == clean.json()["id"]
    assert clean.json()["subnormals_flushed"] == 0 and flushed.json()["subnormals_flushed"] == 1 and flushed.status_code == 200


def test_the_store_refuses_non_finite_arrays(tmp_path):
    store = AssetStore(tmp_path)
    with pytest.raises(ValueError):
        store.put("mesh", {"positions": np.array([[np.inf, 0, 0]], np.float32)}, {})
    assert list(tmp_path.iterdir()) == []


# --- 3. decompression bombs, refused from the header ------------------------------------


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def bomb_png(side: int) -> bytes:
    """A valid IHDR declaring side × side RGB, and a real IDAT: 16 filtered scanlines of a
    gradient, deflated (a decoder would start decoding them)."""
    row = np.arange(side * 3, dtype=np.uint32).astype(np.uint8).tobytes()
    raw = b"".join(b"\x00" + row for _ in range(16))
    ihdr = _chunk(b"IHDR", struct.pack(">IIBBBBB", side, side, 8, 2, 0, 0, 0))
    return b"\x89PNG\r\n\x1a\n" + ihdr + _chunk(b"IDAT", zlib.compress(raw, 9)) + _chunk(b"IEND", b"")


def bomb_jpeg(width: int, height: int) -> bytes:
    """A real baseline JPEG (tables, scan data) whose SOF0 is rewritten to declare width × height."""
    buf = io.BytesIO()
    Image.fromarray(np.random.default_rng(1).integers(0, 255, (64, 64, 3), dtype=np.uint8)).save(buf, "JPEG")
    data = bytearray(buf.getvalue())
    sof = data.find(b"\xff\xc0")
    assert sof > 0
    struct.pack_into(">HH", data, sof + 5, height, width)
    return bytes(data)


@pytest.fixture
def decodes(monkeypatch):
    """Counts pixel decodes (ImageFile.load, which PNG and JPEG inherit)."""
    calls = []
    original = ImageFile.ImageFile.load

    def spy(self):
        calls.append(self.format)
        return original(self)

    monkeypatch.setattr(ImageFile.ImageFile, "load", spy)
    return calls


@pytest.mark.parametrize("name, data, declared", [
    ("png", bomb_png(100_000), "100000×100000"),
    ("jpg", bomb_jpeg(65_000, 60_000), "65000×60000"),
])
def test_bombs_get_413_before_any_decoding(env, decodes, name, data, declared):
    client, assets = env
    assert len(data) < 64 * 1024
    t0 = time.monotonic()
    before = stored(assets)
    r = post(client, {"file": (f"bomb.{name}", data)})
    elapsed = time.monotonic() - t0
    assert r.status_code == 413 and r.json()["type"] == "too_large", r.text
    assert declared in r.json()["message"] and "SHADEPLAY_MAX_TEXTURE_SIDE" in r.json()["message"], r.json()
    assert stored(assets) == before and elapsed < 5
    # Decoding runs in a CPU worker process, out of the spy's sight: what that process runs
    # (ingest.read_image) is watched here, in this one.
    with pytest.raises(ShadeplayError) as refused:
        read_image(data, "file", LIMITS["max_texture_side"])
    assert refused.value.status == 413 and declared in refused.value.message
    assert decodes == [], "a pixel was decoded"
    # The spy can see a decode: a real image of the same kind is decoded.
    good = io.BytesIO()
    Image.fromarray(np.zeros((8, 8, 3), np.uint8)).save(good, "PNG" if name == "png" else "JPEG")
    assert post(client, {"file": (f"ok.{name}", good.getvalue())}).status_code in (200, 201)
    read_image(good.getvalue(), "file", LIMITS["max_texture_side"])
    assert decodes and set(decodes) == {"PNG" if name == "png" else "JPEG"}


def test_a_bomb_as_a_cube_face_names_the_face(env, decodes):
    client, assets = env
    face = io.BytesIO()
    Image.fromarray(np.zeros((8, 8, 3), np.uint8)).save(face, "PNG")
    faces = {f: (f"{f}.png", face.getvalue()) for f in ("px", "nx", "py", "ny", "pz", "nz")}
    faces["py"] = ("py.png", bomb_png(100_000))
    r = post(client, faces)
    assert r.status_code == 413 and r.json()["loc"] == ["py"] and "100000×100000" in r.json()["message"]


# --- issue 15: messages without Python internals ----------------------------------------

INTERNALS = [r"0x[0-9a-f]{6,}", r"<[^>]*object at", r"\b[A-Z][a-zA-Z]+(Error|Exception)\b", "Traceback", r"\bself\b"]


def _png(side_x=8, side_y=8) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.zeros((side_y, side_x, 3), np.uint8)).save(buf, "PNG")
    return buf.getvalue()


def _malformed() -> list[tuple[str, dict, dict | None]]:
    rng = np.random.default_rng(15)
    noise = rng.bytes(4096)
    good_png = _png(16, 16)
    sphere = trimesh.creation.icosphere(subdivisions=1)
    glb = sphere.export(file_type="glb")
    faces = {f: (f"{f}.png", _png()) for f in ("px", "nx", "py", "ny", "pz", "nz")}
    cases = [(f"random bytes .{ext}", {"file": (f"x.{ext}", noise)}, None) for ext in ("png", "jpg", "obj", "ply", "stl", "glb")]
    cases += [(f"empty .{ext}", {"file": (f"x.{ext}", b"")}, None) for ext in ("png", "obj", "ply", "stl", "glb")]
    cases += [
        ("truncated png", {"file": ("t.png", good_png[: len(good_png) // 2])}, None),
        ("png header only", {"file": ("t.png", good_png[:33])}, None),
        ("png signature only", {"file": ("t.png", good_png[:8])}, None),
        ("png with a bad crc", {"file": ("t.png", good_png[:29] + b"\x00\x00\x00\x00" + good_png[33:])}, None),
        ("truncated jpeg", {"file": ("t.jpg", bomb_jpeg(64, 64)[:400])}, None),
        ("jpeg signature only", {"file": ("t.jpg", b"\xff\xd8\xff")}, None),
        ("obj index out of range", {"file": ("r.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n")}, None),
        ("obj negative index out of range", {"file": ("r.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -9\n")}, None),
        ("obj garbage faces", {"file": ("r.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf a b c\n")}, None),
        ("obj with only vertices", {"file": ("r.obj", b"v 0 0 0\nv 1 0 0\n")}, None),
        ("ply index out of range", {"file": ("r.ply", ply(TRI, [[0, 1, 9]]))}, None),
        ("ply negative index", {"file": ("r.ply", ply(TRI, [[0, 1, -1]]))}, None),
        ("ply header only", {"file": ("r.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n")}, None),
        ("ply truncated", {"file": ("r.ply", ply(TRI, [[0, 1, 2]])[:-7])}, None),
        ("stl truncated binary", {"file": ("r.stl", b"\x00" * 80 + struct.pack("<I", 1000) + b"\x00" * 60)}, None),
        ("stl ascii broken", {"file": ("r.stl", b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\nendloop\nendfacet\nendsolid\n")},
         None),
        ("glb truncated", {"file": ("r.glb", glb[: len(glb) // 2])}, None),
        ("glb bad json", {"file": ("r.glb", b"glTF" + struct.pack("<II", 2, 28) + struct.pack("<I4s", 8, b"JSON") + b"{nope}  ")}, None),
        ("glb child not an index", {"file": ("r.glb", _gltf_with_child({"a": [1]}))}, None),
        ("mesh at 1e39", {"file": ("m.obj", obj([TRI[0], [1e39, 0, 0], TRI[2]], [[0, 1, 2]]))}, None),
        ("flat mesh", {"file": ("m.obj", obj([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]]))}, None),
        ("tiny mesh", {"file": ("m.obj", obj(np.array(TRI) * 1e-30, [[0, 1, 2]]))}, None),
        ("png bomb", {"file": ("b.png", bomb_png(100_000))}, None),
        ("jpeg bomb", {"file": ("b.jpg", bomb_jpeg(65_000, 65_000))}, None),
        ("cubemap missing a face", {k: v for k, v in faces.items() if k != "nz"}, None),
        ("cubemap unknown face", dict(faces, top=("top.png", _png())), None),
        ("cubemap face sizes differ", dict(faces, nz=("nz.png", _png(16, 16))), None),
        ("cubemap face not square", dict(faces, py=("py.png", _png(8, 9))), None),
        ("cubemap face is random bytes", dict(faces, px=("px.png", noise)), None),
        ("cross not 4:3", {"file": ("c.png", _png(30, 30))}, {"kind": "cubemap"}),
        ("image kind for an obj", {"file": ("x.obj", b"v 0 0 0\n")}, {"kind": "image"}),
        ("mesh kind for a png", {"file": ("x.png", good_png)}, {"kind": "mesh"}),
        ("unknown extension", {"file": ("x.xyz", b"1 2 3")}, None),
        ("a filename that looks like a repr", {"file": ("<object at 0xdeadbeef>", b"1")}, None),
        ("bad kind", {"file": ("x.png", good_png)}, {"kind": "video"}),
        ("file and faces", dict(faces, file=("x.png", good_png)), None),
        ("too many files", dict(faces, file=("x.png", good_png), a=("a", b"1"), b=("b", b"2")), None),
    ]
    return cases


def _gltf_with_child(child) -> bytes:
    import json

    js = json.dumps({"asset": {"version": "2.0"}, "nodes": [{"children": [child]}]}).encode()
    js += b" " * (-len(js) % 4)
    body = struct.pack("<I4s", len(js), b"JSON") + js
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


MALFORMED = _malformed()


def _internals(message: str) -> list[str]:
    return [p for p in INTERNALS if re.search(p, message)]


@pytest.mark.parametrize("name, files, data", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_uploads_get_messages_without_python_internals(env, name, files, data):
    client, assets = env
    before = stored(assets)
    r = post(client, files, data)
    assert 400 <= r.status_code < 500, (r.status_code, r.text)
    body = r.json()
    messages = [body["message"]] + [e.get("message", "") for e in body.get("errors") or []]
    for message in messages:
        assert message and not _internals(message), (name, message)
    assert stored(assets) == before


def test_the_internals_check_can_fail():
    for leaked in ["UnidentifiedImageError: cannot identify image file <_io.BytesIO object at 0x7f3a2c1b9e50>",
                   "IndexError: index 1 is out of bounds", "Traceback (most recent call last)", "missing 1 required positional argument: 'self'"]:
        assert _internals(leaked), leaked


def test_render_failures_reach_clients_without_internals():
    """The 502's message (and the batch route's) keeps the pool's sentences and replaces
    one carrying a render process's exception text."""
    from server.api.errors import render_failed_message
    from server.errors import RenderFailed

    kept = "the render process died while rendering; it has been replaced"
    assert render_failed_message(RenderFailed(kept)) == kept
    for leaked in ["a render process could not create its GL context: EGLError: eglInitialize failed",
                   "a new render process failed its first render: ('error', 'internal_error', 'x')"]:
        message = render_failed_message(RenderFailed(leaked))
        assert message != leaked and not _internals(message), message


def test_malformed_multipart_bodies(env):
    client, _ = env
    for body, ctype in [(b"--xx\r\nnonsense", "multipart/form-data; boundary=xx"), (b"\x00" * 100, "multipart/form-data"),
                        (b"--b\r\nContent-Disposition: form-data\r\n\r\n1\r\n--b--\r\n", "multipart/form-data; boundary=b")]:
        r = client.post("/v1/assets", content=body, headers={"Content-Type": ctype})
        assert 400 <= r.status_code < 500 and not _internals(r.json()["message"]), r.text


# --- 5. the properties ------------------------------------------------------------------

SPECIAL = [0.0, 1e-40, -1e-45, 1e-30, 1.0, 1e9, 1e9 + 64, 3e38, 3.5e38, 1e39, float("nan"), float("inf"), float("-inf")]
BROKEN = [1.0, 1.0, 1.0, 0.0, 1e-20, 7.0, 1e30, float("nan"), float("inf")]  # factors on the true normal


def bumped_grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    """grid(n) with a smooth bump, so that normals and lighting vary across it."""
    vertices, faces = grid(n)
    vertices[:, 2] = 0.3 * np.exp(-2 * (vertices[:, 0] ** 2 + vertices[:, 1] ** 2))
    return vertices, faces


@st.composite
def meshes(draw, extreme: bool):
    """A bumped grid with degenerate triangles (a corner repeated) and broken normals.
    ``extreme``: any scale and offset, and special coordinates (NaN, inf, 1e39, subnormals,
    the bound ± a float32 step); else a scale giving an extent in [1e-9, 2e9] and an offset
    of at most 100 extents, which float32 holds to a small fraction of a pixel."""
    vertices, faces = bumped_grid(draw(st.integers(2, 6)))
    if extreme:
        # The first choices are the plain ones (what Hypothesis shrinks towards), then the extremes.
        scale = 10.0 ** draw(st.sampled_from([0, 0, 3, -3, 8, -8, 9, -9, 10, -10, -12, 38, -31, -40]) | st.floats(-12, 12))
        offset = np.array([draw(st.sampled_from([0.0, 0.0, 0.0, 1.0, -3.0, 1e3, 1e6, -1e9])) for _ in range(3)])
    else:
        scale = 10.0 ** draw(st.floats(-8.5, 8.5))
        offset = np.array([draw(st.floats(-100, 100)) for _ in range(3)]) * scale
        offset = np.clip(offset, -(1e9 - 2 * scale), 1e9 - 2 * scale)
    vertices = vertices * scale + offset
    if extreme:
        for _ in range(draw(st.sampled_from([0, 0, 0, 1, 2]))):
            vertices[draw(st.integers(0, len(vertices) - 1)), draw(st.integers(0, 2))] = draw(st.sampled_from(SPECIAL))
    k = draw(st.integers(0, len(faces) if extreme else len(faces) // 2))
    faces[:k, 2] = faces[:k, 1]
    normals = None
    if draw(st.booleans()):
        factors = np.array(draw(st.lists(st.sampled_from(BROKEN), min_size=len(vertices), max_size=len(vertices))))
        with np.errstate(invalid="ignore"):  # inf × 0 is NaN: one more broken normal
            normals = np.tile([0.0, 0.0, 1.0], (len(vertices), 1)) * factors[:, None]
    fmt = draw(st.sampled_from(["obj", "ply"]))
    return fmt, obj(vertices, faces, normals) if fmt == "obj" else ply(vertices, faces, normals)


def framed(meta: dict, asset_id: str) -> dict:
    """A scene looking at the mesh scaled to about unit size (the scale within the
    schema's [1e-9, 1e9]) and moved to the origin, when that move is within ±1e9."""
    lo, hi = np.array(meta["bounds"])
    extent = float((hi - lo).max())
    s = float(np.clip(2.0 / extent, 1e-9, 1e9))
    move = -(lo + hi) / 2 * s
    size = max(extent * s, 1e-3)
    fields = {"mesh": {"asset": asset_id}, "width": 48, "height": 48, "msaa": 0, "quality": {"precision": "rgba32f"},
              "shading": "phong", "lights": [{"type": "directional", "direction": [-0.3, -0.4, -1]}],
              "camera": {"eye": [0, 0, 3 * size], "target": [0, 0, 0], "near": 1e-3 * size, "far": 10 * size}}
    if np.abs(move).max() <= 1e9:
        fields["model"] = {"scale": [s] * 3, "translate": move.tolist()}
    return fields


def reference_of_stored(scene, arrays):
    """The float64 reference of the scene with the stored triangles.  It builds primitives
    only (it shares no geometry code with the renderer), so it is handed the stored float32
    arrays, as float64, in place of a primitive."""
    from server.reference import render as reference

    stored = SimpleNamespace(positions=arrays["positions"].astype(np.float64), normals=arrays["normals"].astype(np.float64),
                             indices=arrays["indices"].astype(np.int64))
    shapes = getattr(reference, "shapes", None)
    target = (shapes, "triangles") if shapes is not None and hasattr(shapes, "triangles") else (reference, "build")
    with mock.patch.object(*target, lambda *_: stored):
        return reference.reference_image(scene, geometry="mesh")


def upload_and_render(client, assets, renderer, fmt, data):
    """Upload; when accepted, check what was stored and render it: (meta, arrays, scene,
    result), or None when refused (a 422 at file naming the problem, nothing stored)."""
    before = stored(assets)
    r = post(client, {"file": (f"h.{fmt}", data)})
    assert r.status_code in (200, 201, 422), r.text
    body = r.json()
    if r.status_code == 422:
        assert body["loc"] == ["file"] and body["message"] and not _internals(body["message"]), body
        assert stored(assets) == before
        return None
    arrays = assets.store.load(body["id"])[1]
    for name, a in arrays.items():
        if a.dtype.kind == "f":
            assert np.isfinite(a).all(), name
    assert np.abs(arrays["positions"]).max() <= 1e9
    assert np.allclose(np.linalg.norm(arrays["normals"], axis=1), 1, atol=1e-5)
    assert body["faces"] == len(arrays["indices"]) and body["degenerate_faces"] < body["faces"]
    scene = parse_scene(framed(body, body["id"]))
    result = renderer.render(scene)
    assert result.linear is not None and np.isfinite(result.linear).all(), "a NaN or Inf reached a pixel"
    return body, arrays, scene, result


SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@settings(max_examples=150, **SETTINGS)
@given(case=meshes(extreme=True))
def test_every_accepted_mesh_renders_finite_pixels(env, renderer, case):
    client, assets = env
    upload_and_render(client, assets, renderer, *case)


def test_the_extreme_draws_include_accepted_meshes():
    """A draw that rejects everything would make the property above prove nothing.  Counted
    on its own draws through the ingest alone (no render), so it holds in any test order and
    process.  Measured: 30-45 % of the draws are accepted."""
    from server.assets.ingest import read_mesh
    from server.errors import ShadeplayError

    counts = {"runs": 0, "accepted": 0}

    @settings(max_examples=150, derandomize=True, database=None, **SETTINGS)
    @given(case=meshes(extreme=True))
    def draw(case):
        counts["runs"] += 1
        try:
            read_mesh(case[1], case[0], 2_000_000)
            counts["accepted"] += 1
        except ShadeplayError:
            pass

    draw()
    assert counts["runs"] >= 100 and counts["accepted"] >= 0.15 * counts["runs"], counts


@settings(max_examples=60, **SETTINGS)
@given(case=meshes(extreme=False))
def test_accepted_meshes_agree_with_the_reference(env, renderer, case):
    """Within the bounds, with degenerate triangles and broken normals, every mesh is
    accepted and renders like the float64 reference traces the stored triangles."""
    client, assets = env
    out = upload_and_render(client, assets, renderer, *case)
    assert out is not None, "a mesh within the bounds was refused"
    _, arrays, scene, result = out
    ref = reference_of_stored(scene, arrays)
    mask = interior(ref.mask, result.coverage, margin=2)
    assert mask.sum() >= 20, "the framing missed the mesh"
    d = np.abs(result.linear - ref.color)[mask] * 255
    # Measured over 1,100 draws: at most 0.009/255 (float32 against float64 in a float target).
    assert d.max() <= TOLERANCE_255, (float(d.max()), float(np.sqrt(np.mean(d * d))))
    # The comparison can fail: normals turned by 5° (about x) move the lighting past it.
    c, s_ = math.cos(math.radians(5)), math.sin(math.radians(5))
    turned = dict(arrays, normals=arrays["normals"] @ np.array([[1, 0, 0], [0, c, s_], [0, -s_, c]], np.float32))
    wrong = np.abs(result.linear - reference_of_stored(scene, turned).color)[mask] * 255
    assert wrong.max() > TOLERANCE_255, float(wrong.max())


TOLERANCE_255 = 0.05


# --- issue 25: the glTF node check is linear ---------------------------------------------


def _gltf_nodes(nodes: list) -> bytes:
    import json

    js = json.dumps({"asset": {"version": "2.0"}, "nodes": nodes}).encode()
    js += b" " * (-len(js) % 4)
    body = struct.pack("<I4s", len(js), b"JSON") + js
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def chain(n: int) -> list:
    return [{"children": [i + 1]} for i in range(n - 1)] + [{}]


@pytest.mark.parametrize("n", [2_000, 200_000])
def test_the_node_check_follows_each_link_once(n):
    """Counted, not timed: walking from every node to its root followed n²/2 links on a chain."""
    from server.assets.ingest import walk_tree

    parent = {i + 1: i for i in range(n - 1)}
    steps: list[int] = []
    assert walk_tree(parent, n, steps) == (None, n - 1)
    assert steps == [n]


@pytest.mark.parametrize("name, nodes, message", [
    ("a cycle", [{"children": [1]}, {"children": [2]}, {"children": [0]}], "cycle through node"),
    ("a cycle below a root", [{"children": [1]}, {"children": [2]}, {"children": [3]}, {"children": [1]}], "more than one parent"),
    ("a loop with no root", [{}, {"children": [2]}, {"children": [1]}], "cycle through node"),
    ("two parents", [{"children": [2]}, {"children": [2]}, {}], "more than one parent"),
    ("its own child", [{"children": [0]}], "its own child"),
    ("a child that is true", [{"children": [True]}, {}], "not a node index"),
])
def test_graphs_that_are_not_trees_are_refused(env, name, nodes, message):
    client, assets = env
    before = stored(assets)
    r = post(client, {"file": ("g.glb", _gltf_nodes(nodes))})
    assert r.status_code == 422 and r.json()["loc"] == ["file"] and message in r.json()["message"], (name, r.text)
    assert stored(assets) == before


def test_deep_or_huge_node_graphs_are_413_before_trimesh(env):
    client, _ = env
    r = post(client, {"file": ("many.glb", _gltf_nodes(chain(60_000)))})
    assert r.status_code == 413 and "60000 nodes, over the limit of 50000" in r.json()["message"], r.text
    from server.assets.ingest import check_gltf_nodes

    with pytest.raises(ShadeplayError, match="over the limit of 50000"):  # the 22 MB kind of file
        check_gltf_nodes(_gltf_nodes(chain(1_000_000)), "file")
    r = post(client, {"file": ("deep.glb", _gltf_nodes(chain(1_002)))})
    assert r.status_code == 413 and "1001 levels deep" in r.json()["message"], r.text
    wide = [{"children": list(range(1, 1_001))}] + [{}] * 1_000  # 1,001 nodes, one level: no refusal for depth
    assert "levels deep" not in post(client, {"file": ("wide.glb", _gltf_nodes(wide))}).json()["message"]
