"""The HTTP API, end to end through spawned render processes."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import textwrap

import pytest

from server.encode import decode_png
from server.reference import reference_image
from server.scene.presets import MATERIAL_PRESETS
from server.scene.schema import Scene
from server.shading.features import FeatureKey
from tests.rejections import REJECTIONS
from tests.support import errors_255, interior, scene


def _post(client, path, body):
    data = body if isinstance(body, str) else json.dumps(body)
    return client.post(path, content=data, headers={"Content-Type": "application/json"})


def test_render_matches_the_reference(client):
    """The PNG that comes back is the scene, not just a PNG: compared with the float64
    reference at the same 2/255, 0.6/255 as in-process."""
    body = {"width": 192, "height": 160, "lights": [{"type": "point", "position": [2, 3, 4]}], "material": {"shininess": 50}}
    r = _post(client, "/v1/render", body)
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    pixels = decode_png(r.content)
    assert pixels.shape == (160, 192, 3)
    ref = reference_image(scene(**body))
    worst, rms = errors_255(pixels, ref.quantized(), interior(ref.mask, margin=3))
    assert worst <= 2 and rms <= 0.6
    # Row 0 is the top: the light is above, so the top half is brighter.
    assert pixels[:80].mean() > pixels[80:].mean()


def test_server_timing_has_every_phase(client):
    # A scene no other test renders: the session's client shares one PNG cache, and a hit
    # has no render phases to time.
    r = _post(client, "/v1/render", {"width": 64, "height": 64, "background": [0.29, 0.13, 0.37]})
    assert r.headers["x-shadeplay-cache"] == "miss"
    timing = dict(re.findall(r"(\w+);dur=([0-9.]+)", r.headers["server-timing"]))
    assert set(timing) >= {"validate", "compile", "draw", "readback", "encode"}
    assert all(float(v) >= 0 for v in timing.values())
    assert float(timing["draw"]) > 0 and float(timing["encode"]) > 0


def test_second_request_of_a_key_uses_the_cached_program(client):
    states = []
    for i in range(4):  # two workers: each compiles at most once; other colours, same key
        body = {"width": 48, "height": 48, "shading": "gouraud", "lighting": "phong",
                "lights": [{"type": "spot", "diffuse": [1, i / 4, 0]}] * 3}
        r = _post(client, "/v1/render", body)
        assert r.headers["x-shadeplay-cache"] == "miss"
        states.append(r.headers["x-shadeplay-program"])
    assert states.count("compiled") <= 2 and "cached" in states


@pytest.mark.parametrize("name, body, loc", REJECTIONS, ids=[r[0] for r in REJECTIONS])
def test_rejections_are_422_naming_the_field(client, name, body, loc):
    r = _post(client, "/v1/render", body)
    assert r.status_code == 422, r.text
    err = r.json()
    assert err["type"] == "validation_error" and err["loc"] == loc
    assert err["message"] and err["request_id"] == r.headers["x-request-id"]


@pytest.mark.parametrize(
    "body",
    ["", "{", "null", "[]", '"scene"', "\xff\xfe", '{"lights": {"type": "point"}}', '{"mesh": null}', "[" * 5000],
)
def test_malformed_bodies_are_4xx_not_500(client, body):
    r = client.post("/v1/render", content=body.encode("utf-8", "surrogateescape") if isinstance(body, str) else body)
    assert 400 <= r.status_code < 500, (r.status_code, r.text)
    assert set(r.json()) >= {"type", "message", "request_id"}


def test_service_keeps_serving_after_bad_input(client):
    for _, body, _ in REJECTIONS[:5]:
        _post(client, "/v1/render", body)
    assert _post(client, "/v1/render", {"width": 16, "height": 16}).status_code == 200


def test_healthz_reports_the_gl_renderer(client):
    r = client.get("/healthz")
    assert r.status_code == 200
    gl = r.json()["gl"]
    assert gl["renderer"] and gl["version"].startswith(("4.", "3.3"))


def test_schema_endpoint(client):
    assert {k: v for k, v in client.get("/v1/schema").json().items() if k != "x-shadeplay"} == Scene.model_json_schema()
    spec = client.get("/openapi.json").json()
    assert spec["paths"]["/v1/render"]["post"]["requestBody"]["content"]["application/json"]["schema"] == {
        "$ref": "#/components/schemas/Scene"
    }
    assert "SpotLight" in spec["components"]["schemas"]


def test_materials_endpoint(client):
    items = {m["name"]: m for m in client.get("/v1/materials").json()["materials"]}
    assert set(items) == set(MATERIAL_PRESETS)
    for name in ("aluminium", "bronze", "chrome", "stainless_steel", "gold", "plastic", "rubber"):
        assert items[name]["source"] and len(items[name]["diffuse"]) == 3


# The names of /v1/shader's "key" (and the render meta's), pinned: a client may read them.
# Issue 18 renamed one, "attenuation" (a bool) to "attenuates" (docs/api.md).
KEY_FIELDS = {
    "shading", "lighting", "space", "directional_lights", "point_lights", "spot_lights", "attenuates",
    "cel_gradient", "outline", "uv", "diffuse_map", "normal_map", "environment", "skybox", "custom_vertex",
    "custom_fragment", "dialect", "specular_gate", "attenuate_ambient", "clamp_attenuation", "spot_soft_edge",
    "falloff", "output",
}


def test_the_shader_keys_names_are_pinned(client):
    key = _post(client, "/v1/shader", {"lights": [{"type": "point", "attenuation": {"quadratic": 1}}]}).json()["key"]
    assert set(key) == KEY_FIELDS
    assert key["attenuates"] is True and key["point_lights"] == 1


def test_shader_endpoint_returns_the_program_that_runs(client, renderer):
    body = {"lights": [{"type": "directional"}], "shading": "gouraud"}
    data = _post(client, "/v1/shader", body).json()
    assert data["key"]["directional_lights"] == 1 and data["key"]["point_lights"] == 0
    assert data["vertex"].startswith("#version 410 core")
    # The same text compiles into the program the renderer caches for this key.
    key = FeatureKey.of(scene(**body))
    assert key.to_dict() == data["key"]
    with renderer.ctx:
        program, _ = renderer.programs.get(key)
        compiled = renderer.ctx.program(vertex_shader=data["vertex"], fragment_shader=data["fragment"])
        assert sorted(compiled) == sorted(program)
        compiled.release()
    assert not re.search(r"(?i)point|spot|attenuation", data["vertex"] + data["fragment"])


def test_unknown_route_uses_the_error_shape(client):
    r = client.get("/v1/nope")
    assert r.status_code == 404 and r.json()["type"] == "not_found"


def test_playground_is_served(client):
    r = client.get("/")
    assert r.status_code == 200 and "<textarea" in r.text
    assert client.get("/app.js").status_code == 200


def test_web_process_never_creates_a_gl_context():
    """Everything the web process loads (the app, every route, both job backends' web
    sides) and a render through it, in a fresh interpreter: the GL stack and the GPU side
    are never imported there (issue 18)."""
    code = textwrap.dedent(
        """
        import importlib, pkgutil, sys
        from fastapi.testclient import TestClient
        import server.api
        import server.jobs.rq  # the Redis backend's web side: enqueues, never renders
        from server.app import create_app
        from server.config import Settings
        for m in pkgutil.iter_modules(server.api.__path__):
            importlib.import_module(f"server.api.{m.name}")
        with TestClient(create_app(Settings(workers=1))) as c:
            r = c.post("/v1/render", json={"width": 8, "height": 8})
            assert r.status_code == 200, r.text
        bad = [m for m in sys.modules if m.split(".")[0] in ("moderngl", "glcontext")
               or m.startswith("server.gpu") or m.split(".")[:2] == ["server", "render"]]
        print("GL-MODULES", bad)
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stderr
    assert "GL-MODULES []" in out.stdout
