"""Issue 25's adversarial requests, one at a time against one live server with two render
processes (tests/robustness/adversary.py measures each).  For every class, the bounds:

* the answer is the expected 2xx or 4xx (never a 5xx, never a dropped connection);
* /livez is never over 1 s and its p99 under 50 ms while the request runs (and over at
  least 100 polls: a short request's window is extended to about 2.5 s);
* the 64² renders sent meanwhile are all answered 200 (no 5xx: a render process that one
  request kills is that request's problem, not theirs);
* no render process's resident memory goes over its limit (SHADEPLAY_RENDER_MEMORY_MB).

Each request is the cheapest one that shows its class.  The figures are printed (-s) and,
with SHADEPLAY_FIGURES_DIR set, written as JSON lines (docs/reliability.md quotes them).
"""

from __future__ import annotations

import io
import json
import struct

import numpy as np
import pytest

from server.config import Settings
from tests.robustness.adversary import Adversary, Record

# The figures are the service's own: `make test` runs these after the parallel run, alone
# on the machine (a second test process on the two cores would be measured with them).
pytestmark = pytest.mark.serial

LIVEZ_MAX_MS = 1000.0  # issue 25: /livez never over 1 s ...
LIVEZ_P99_MS = 50.0    # ... and its p99 under 50 ms
RENDER_MEMORY_MB = 2048  # set here, so the memory classes meet the same limit on every machine
SETTINGS = Settings(render_memory_mb=RENDER_MEMORY_MB)
MiB = 2**20

NOISE = ("#version 410 core\nout vec4 fragColor;\n"
         "float h(vec2 p) { return fract(sin(dot(p, vec2(12.9898, 78.233))) * 43758.5453); }\n"
         "void main() { vec2 p = gl_FragCoord.xy; fragColor = vec4(h(p), h(p + 1.0), h(p + 2.0), 1.0); }\n")


@pytest.fixture(scope="module")
def adversary(tmp_path_factory):
    a = Adversary(tmp_path_factory.mktemp("adversary"), workers=2, render_memory_mb=str(RENDER_MEMORY_MB))
    yield a
    a.stop()


def check(record: Record, expect: str, loc: list | None = None) -> None:
    """The issue's bounds on one record; ``expect``: "2xx", "4xx" or "2xx|4xx"."""
    assert record.status is not None, f"no answer: {record.error_type}"
    assert record.status < 500, f"{record.name}: {record.status} {record.error_type}"
    classes = {f"{record.status // 100}xx"}
    assert classes & set(expect.split("|")), f"{record.name}: {record.status} {record.error_type}, expected {expect}"
    if loc is not None:
        assert record.loc == loc, record.loc
    assert not record.livez_failures, record.livez_failures
    assert record.livez_max_ms < LIVEZ_MAX_MS, f"/livez took {record.livez_max_ms} ms"
    assert record.livez_p99_ms < LIVEZ_P99_MS, \
        f"/livez p99 {record.livez_p99_ms} ms (before the request: {record.livez_baseline_p99_ms} ms)"
    assert not [f for f in record.render_failures if not (isinstance(f[0], int) and f[0] < 500)], record.render_failures
    for name, mib in record.rss_peak_mib.items():
        if name.startswith("render"):
            assert mib <= RENDER_MEMORY_MB, f"{name}: {mib} MiB resident, over its {RENDER_MEMORY_MB} MiB"


def post_json_text(path: str, text: str):
    """A body sent as written (JSON numbers Python's json would not write: 1e400, 4,301 digits)."""
    return lambda c: c.post(path, content=text.encode(), headers={"Content-Type": "application/json"})


# --- uploads ---


def big_obj(target: int) -> bytes:
    """An OBJ grid of real vertices and faces, padded with a comment to ``target`` bytes."""
    n = 600
    xs, ys = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    verts = "".join(f"v {x:.6f} {y:.6f} 0.000000\n" for x, y in zip(xs.ravel(), ys.ravel()))
    i = (np.arange(n - 1)[:, None] * n + np.arange(n - 1)[None, :]).ravel() + 1
    tris = np.concatenate([np.stack([i, i + 1, i + n], 1), np.stack([i + 1, i + n + 1, i + n], 1)])
    faces = "".join(f"f {a} {b} {c}\n" for a, b, c in tris)
    data = (verts + faces).encode()
    assert len(data) < target
    pad = target - len(data)
    return data + b"#" + b"x" * (pad - 2) + b"\n"


def test_a_32_mib_obj_upload(adversary):
    data = big_obj(SETTINGS.max_upload_bytes - 64 * 1024)  # the multipart envelope fits under the limit
    r = adversary.run("32 MiB OBJ upload", lambda c: c.post("/v1/assets", files={"file": ("big.obj", data)}),
                      note=f"{len(data)} bytes, {2 * 599 ** 2} triangles")
    check(r, "2xx")


def test_a_cubemap_of_six_4096_faces(adversary):
    from PIL import Image

    faces = {}
    for k, name in enumerate(("px", "nx", "py", "ny", "pz", "nz")):
        buf = io.BytesIO()
        Image.new("RGB", (4096, 4096), (40 * k, 255 - 40 * k, 128)).save(buf, "PNG")
        faces[name] = (f"{name}.png", buf.getvalue())
    size = sum(len(v[1]) for v in faces.values())
    r = adversary.run("6×4096² cubemap upload", lambda c: c.post("/v1/assets", files=faces),
                      note=f"{size} bytes of PNG, 302 MB of pixels")
    check(r, "2xx")


def chain_glb(nodes: int) -> bytes:
    """A glTF binary whose scene is a chain of ``nodes`` nested nodes, one triangle at the end."""
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32).tobytes()
    gltf = {
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"children": [i + 1]} for i in range(nodes - 1)] + [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]}],
        "bufferViews": [{"buffer": 0, "byteLength": len(positions)}],
        "buffers": [{"byteLength": len(positions)}],
    }
    js = json.dumps(gltf).encode()
    js += b" " * (-len(js) % 4)
    binary = positions + b"\0" * (-len(positions) % 4)
    body = struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(binary), b"BIN\0") + binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def test_a_glb_of_a_20000_node_chain(adversary):
    data = chain_glb(20_000)
    r = adversary.run("20,000-node chain GLB", lambda c: c.post("/v1/assets", files={"file": ("chain.glb", data)}),
                      note=f"{len(data)} bytes")
    check(r, "2xx|4xx")


# --- work for the render processes and the CPU pool ---


def test_compare_at_4096(adversary):
    scene = {"width": 4096, "height": 4096}
    r = adversary.run("/v1/compare at 4096²", lambda c: c.post("/v1/compare", json={
        "a": scene, "b": dict(scene, lighting="phong")}))
    check(r, "2xx|4xx")


def test_a_batch_of_32_noisy_4096_16_bit_scenes(adversary):
    scene = {"width": 4096, "height": 4096, "shader": {"fragment": NOISE},
             "quality": {"precision": "rgba16f", "png_bits": 16}}
    scenes = [dict(scene, background=[0, 0, i / 32]) for i in range(32)]
    r = adversary.run("batch of 32 noisy 4096² 16-bit scenes",
                      lambda c: c.post("/v1/render/batch", json={"scenes": scenes}),
                      note="each PNG about 100 MB: 3 GB of answer against SHADEPLAY_MAX_OUTPUT_BYTES 256 MiB")
    check(r, "4xx")


def test_a_grade_at_4096(adversary):
    r = adversary.run("4096² grade", lambda c: c.post("/v1/grade", json={
        "submission": {"lighting": "phong"}, "reference": {"lighting": "blinn_phong"},
        "scenes": [{"width": 4096, "height": 4096}]}))
    check(r, "2xx|4xx")


def test_a_4096_render_at_ss2_msaa4(adversary):
    r = adversary.run("4096² ss2 msaa4 render", lambda c: c.post("/v1/render", json={
        "width": 4096, "height": 4096, "msaa": 4, "quality": {"supersample": 2}}),
        note="an 8192² target with 4 samples: 2 GiB of framebuffer")
    check(r, "2xx|4xx")


def test_a_4096_render_at_msaa2_ss2_rgba32f(adversary):
    r = adversary.run("4096² msaa2 ss2 rgba32f render", lambda c: c.post("/v1/render", json={
        "width": 4096, "height": 4096, "msaa": 2, "quality": {"supersample": 2, "precision": "rgba32f"}}),
        note="an 8192² rgba32f target with 2 samples: 2 GiB of colour, more with depth")
    check(r, "2xx|4xx")


# --- student shaders ---


def test_a_shader_of_nested_defines(adversary):
    # Each macro doubles the one before: 2^30 tokens once expanded, from 1 KiB of source.
    defines = "".join(f"#define A{i} (A{i - 1} + A{i - 1})\n" for i in range(1, 31))
    frag = f"#version 410 core\nout vec4 fragColor;\n#define A0 1.0\n{defines}void main() {{ fragColor = vec4(A30); }}\n"
    r = adversary.run("nested #defines shader", lambda c: c.post("/v1/render", json={
        "width": 64, "height": 64, "shader": {"fragment": frag}}))
    check(r, "4xx")


def test_a_shader_summing_20000_terms(adversary):
    terms = "+".join(["a"] * 20_000)  # 40 KB: under the 64 KiB a stage may have
    frag = ("#version 410 core\nout vec4 fragColor;\nuniform float u_time;\n"
            f"void main() {{ float a = 0.00001; fragColor = vec4(vec3({terms}), 1.0); }}\n")
    r = adversary.run("20,000-term-sum shader", lambda c: c.post("/v1/render", json={
        "width": 64, "height": 64, "shader": {"fragment": frag}}), note=f"{len(frag)} bytes of source")
    check(r, "4xx")


def test_a_ragged_uniform_matrix(adversary):
    frag = "#version 410 core\nout vec4 fragColor;\nuniform mat2 m;\nvoid main() { fragColor = vec4(m[0], m[1]); }\n"
    r = adversary.run("ragged uniform matrix", lambda c: c.post("/v1/render", json={
        "width": 64, "height": 64, "shader": {"fragment": frag, "uniforms": {"m": [[1, 2], [3]]}}}))
    check(r, "4xx")
    # The field by its name, without the validator's internals ("function-after[...]").
    assert r.loc[:3] == ["shader", "uniforms", "m"] and all(isinstance(p, int) or p.isidentifier() for p in r.loc), r.loc


# --- numbers JSON allows and Python does not take as they are ---


def test_an_integer_of_4301_digits(adversary):
    r = adversary.run("4,301-digit integer", post_json_text("/v1/render", '{"width": ' + "9" * 4301 + ', "height": 64}'))
    check(r, "4xx")


def test_a_threshold_of_1e400(adversary):
    body = ('{"submission": {"lighting": "phong"}, "reference": {"lighting": "blinn_phong"}, '
            '"scenes": [{"width": 32, "height": 32}], "threshold": 1e400}')
    r = adversary.run("threshold 1e400", post_json_text("/v1/grade", body))
    check(r, "4xx", loc=["threshold"])
