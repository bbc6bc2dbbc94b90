"""The OpenAPI description against the service: real answers of every JSON route match
their documented models (pydantic) and the document itself (schemathesis's response
conformance); every operation has a clean operationId and its error statuses with the
error model; and binary answers are binary.  The request models, which parse the bodies,
have their own tests (tests/api/test_requests.py)."""

from __future__ import annotations

import io
import json
import re
import zipfile

import numpy as np
import pytest
import schemathesis
from fastapi.testclient import TestClient
from PIL import Image
from pydantic import ValidationError

from server.api import models as M
from server.app import create_app
from server.config import Settings
from tests.live import wait_until

OPERATION_IDS = {
    ("post", "/v1/render"): "render", ("post", "/v1/render/batch"): "renderBatch", ("post", "/v1/shader"): "composeShader",
    ("get", "/v1/assets"): "listAssets", ("post", "/v1/assets"): "uploadAsset", ("get", "/v1/assets/{asset_id}"): "getAsset",
    ("delete", "/v1/assets/{asset_id}"): "deleteAsset",
    ("post", "/v1/bake"): "bake", ("post", "/v1/grade"): "grade", ("get", "/v1/jobs/{job_id}"): "getJob",
    ("delete", "/v1/jobs/{job_id}"): "deleteJob",
    ("post", "/v1/compare"): "compare", ("post", "/v1/tradeoff"): "measureTradeoff",
    ("get", "/v1/schema"): "getSceneSchema", ("get", "/v1/materials"): "listMaterials",
    ("get", "/livez"): "getLiveness", ("get", "/healthz"): "getHealth", ("get", "/readyz"): "getReadiness",
    ("get", "/metrics"): "getMetrics",
}
# The error statuses each operation documents (what the code can raise; 504 is every route's budget).
ERROR_STATUSES = {
    "render": {413, 422, 429, 502, 503, 504}, "renderBatch": {413, 422, 429, 504}, "composeShader": {413, 422, 504},
    "listAssets": {504}, "uploadAsset": {413, 422, 503, 504, 507}, "getAsset": {404, 504},
    "deleteAsset": {404, 504}, "deleteJob": {404, 504},
    "bake": {413, 422, 429, 502, 503, 504, 507}, "grade": {413, 422, 429, 502, 503, 504, 507}, "getJob": {404, 504},
    "compare": {413, 422, 429, 502, 503, 504}, "measureTradeoff": {413, 422, 429, 502, 503, 504},
    "getSceneSchema": {504}, "listMaterials": {504}, "getLiveness": {504}, "getHealth": {429, 502, 503, 504},
    "getReadiness": {503, 504}, "getMetrics": {504},
}
ERROR_REF = {"$ref": "#/components/schemas/Error"}


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    folder = tmp_path_factory.mktemp("openapi-models")
    return create_app(Settings(workers=1, asset_dir=str(folder / "a"), jobs_db=str(folder / "j.db"),
                               max_texture_side=512, max_batch=4))


@pytest.fixture(scope="module")
def api(app):
    with TestClient(app) as c:
        yield c


@pytest.fixture(scope="module")
def spec(api):
    return api.get("/openapi.json").json()


@pytest.fixture(scope="module")
def document(spec):
    return schemathesis.openapi.from_dict(spec)


def operations(spec):
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            yield method, path, op


def test_operation_ids_are_the_documented_ones(spec):
    assert {(m, p): op["operationId"] for m, p, op in operations(spec)} == OPERATION_IDS
    assert all(re.fullmatch(r"[a-z]+(?:[A-Z][a-z]+)*", i) for i in OPERATION_IDS.values())


def test_every_error_status_is_documented_with_the_error_model(spec):
    for method, path, op in operations(spec):
        responses = op["responses"]
        errors = {int(s) for s in responses if s != "default" and int(s) >= 400}
        assert errors == ERROR_STATUSES[op["operationId"]], (method, path)
        for status in [*map(str, errors), "default"]:
            assert responses[status]["content"] == {"application/json": {"schema": ERROR_REF}}, (path, status)
        if 503 in errors:
            assert responses["503"]["headers"]["Retry-After"]["required"]
    assert "HTTPValidationError" not in spec["components"]["schemas"]


def test_every_answer_has_a_schema_and_files_are_binary(spec):
    schemas = spec["components"]["schemas"]
    for method, path, op in operations(spec):
        for status, response in op["responses"].items():
            for media, content in response.get("content", {}).items():
                schema = content.get("schema")
                assert schema, (path, status, media)
                if media == "application/json":
                    name = schema["$ref"].rsplit("/", 1)[1]
                    assert name in schemas and (schemas[name].get("properties") or name == "SceneSchema"), (path, status)
                elif media.startswith(("image/", "application/zip")):
                    assert schema == {"type": "string", "format": "binary"}, (path, status, media)
                else:
                    assert media == "text/plain" and schema == {"type": "string"}
        body = op.get("requestBody")
        if body:
            (content,) = body["content"].values()
            assert content["schema"]["$ref"].rsplit("/", 1)[1] in schemas, path
    # Plain names only: a clash would give module-qualified ones.
    assert all(re.fullmatch(r"[A-Z][A-Za-z]+", name) for name in schemas)


def test_the_deployment_limits_are_in_the_scene_schema(spec):
    schemas = spec["components"]["schemas"]
    scene = schemas["Scene"]["properties"]
    assert scene["width"]["maximum"] == 4096 and scene["lights"]["maxItems"] == 8
    assert schemas["BatchRequest"]["properties"]["scenes"]["maxItems"] == 4
    # The default map side (1024) is over this deployment's texture limit: size must be given.
    size = schemas["BakeRequest"]["properties"]["size"]
    assert size["maximum"] == 512 and "default" not in size and "size" in schemas["BakeRequest"]["required"]
    # Every number within the contract's magnitude; ge (pydantic's) written as JSON Schema's minimum.
    assert schemas["Model"]["properties"]["translate"]["prefixItems"][0] == {"type": "number", "minimum": -1e9, "maximum": 1e9}
    assert schemas["Material"]["properties"]["ambient"]["prefixItems"][0] == {"type": "number", "minimum": 0, "maximum": 1e9}
    assert "gold" in schemas["Material"]["properties"]["preset"]["anyOf"][0]["enum"]


def _png(pixels) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(pixels).save(buf, "PNG")
    return buf.getvalue()


SCENE = {"width": 24, "height": 24}


def _answers(api):
    """(operation path, method, model, response) for a real answer of every JSON route and status."""
    obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"
    image = _png(np.full((8, 8, 3), 90, np.uint8))
    uploaded = api.post("/v1/assets", files={"file": ("a.png", image, "image/png")})
    queued = api.post("/v1/grade", json={"submission": {}, "reference": {}, "scenes": [SCENE], "async": True})
    yield "/v1/grade", "post", M.JobQueued, queued
    yield "/v1/jobs/{job_id}", "get", M.Job, api.get(queued.json()["url"])
    yield "/v1/assets", "post", M.Asset, uploaded
    yield "/v1/assets", "post", M.Asset, api.post("/v1/assets", files={"file": ("a.png", image, "image/png")})
    yield "/v1/assets", "post", M.Asset, api.post("/v1/assets", files={"file": ("t.obj", obj, "text/plain")})
    yield "/v1/assets", "get", M.AssetList, api.get("/v1/assets")
    for asset in ("builtin:checker", "builtin:sky", "builtin:teapot", uploaded.json()["id"]):
        yield "/v1/assets/{asset_id}", "get", M.Asset, api.get(f"/v1/assets/{asset}")
    yield "/v1/assets/{asset_id}", "get", M.Error, api.get("/v1/assets/nope")
    for path in ("/livez", "/healthz", "/readyz"):
        yield path, "get", {"/livez": M.Liveness, "/healthz": M.Health, "/readyz": M.Readiness}[path], api.get(path)
    yield "/v1/schema", "get", M.SceneSchema, api.get("/v1/schema")
    yield "/v1/materials", "get", M.Materials, api.get("/v1/materials")
    yield "/v1/shader", "post", M.ShaderProgram, api.post("/v1/shader", json=SCENE)
    bad_shader = {**SCENE, "shader": {"fragment": "void main() { out_color = vec4(1.0) }"}}
    yield "/v1/render", "post", M.Error, api.post("/v1/render", json=bad_shader)
    yield "/v1/render", "post", M.Error, api.post("/v1/render", json={"width": -1, "lights": [{"type": "nope"}]})
    yield "/v1/render", "post", M.Error, api.post("/v1/render", content=b"{")
    yield "/v1/render", "post", M.Error, api.post("/v1/render", content=b" " * (2 * 1024 * 1024))
    # A scene no other test of this module bakes: the first bake stores its map (201), the
    # second finds it (200), in whatever order the tests run on the module's app.
    own = {"scene": {**SCENE, "material": {"diffuse": [0.31, 0.17, 0.23]}}, "size": 16}
    yield "/v1/bake", "post", M.BakeResult, api.post("/v1/bake", json=own)
    yield "/v1/bake", "post", M.BakeResult, api.post("/v1/bake", json=own)
    yield "/v1/compare", "post", M.Comparison, api.post("/v1/compare", json={"a": SCENE, "b": {**SCENE, "lighting": "phong"}})
    grade = {"submission": {"lighting": "phong"}, "reference": {},
             "scenes": [SCENE, {**SCENE, "lights": [{"type": "nope"}]}, {**SCENE, "lighting": "phong"}]}
    yield "/v1/grade", "post", M.GradeResult, api.post("/v1/grade", json=grade)
    yield "/v1/grade", "post", M.GradeResult, api.post("/v1/grade", json={"submission": {}, "reference": {"image": uploaded.json()["id"]}, "scenes": [SCENE]})
    sweep = {"scene": {"width": 16, "height": 16}, "knobs": {"msaa": [0], "bake": [0, 16]}, "repeats": 1}
    yield "/v1/tradeoff", "post", M.TradeoffResult, api.post("/v1/tradeoff", json=sweep)
    def finished():
        job = api.get(queued.json()["url"])
        return job if job.json()["status"] in ("done", "failed") else None

    yield "/v1/jobs/{job_id}", "get", M.Job, wait_until(finished, 60, "the async grade")
    yield "/v1/jobs/{job_id}", "get", M.Error, api.get("/v1/jobs/nope")


def test_real_answers_match_their_models_and_the_document(api, document):
    seen = set()
    for path, method, model, response in _answers(api):
        assert response.headers["content-type"].startswith("application/json"), (path, response.status_code)
        body = response.json()
        model.model_validate(body)  # the pydantic model
        document[path][method.upper()].validate_response(response)  # the document, as schemathesis reads it
        if model is not M.Error:
            assert response.status_code < 300, (path, response.text[:300])
        seen.add((path, method, response.status_code))
    # Every JSON answer of the API, 201 and 200 of an upload and a bake among them.
    assert {(p, m, s) for p, m, s in seen if s < 300} >= {
        ("/v1/assets", "post", 201), ("/v1/assets", "post", 200), ("/v1/bake", "post", 201), ("/v1/bake", "post", 200),
        ("/v1/grade", "post", 200), ("/v1/grade", "post", 202), ("/v1/jobs/{job_id}", "get", 200),
    }
    assert {s for p, m, s in seen if s >= 400} == {404, 413, 422}


def test_models_refuse_fields_the_answers_do_not_have():
    with pytest.raises(ValidationError):
        M.Liveness.model_validate({"status": "alive", "render_processes": 1, "jobs": "sqlite", "extra": 1})
    with pytest.raises(ValidationError):
        M.Error.model_validate({"type": "x", "message": "y"})  # request_id is always there


def test_the_batch_manifest_matches_its_model(api, document):
    r = api.post("/v1/render/batch", json={"scenes": [SCENE, {"width": -1}]})
    document["/v1/render/batch"]["POST"].validate_response(r)
    manifest = json.loads(zipfile.ZipFile(io.BytesIO(r.content)).read("manifest.json"))
    parsed = M.BatchManifest.model_validate(manifest)
    assert parsed.ok == 1 and parsed.failed == 1 and parsed.results[1].error.loc == ["scenes", 1, "width"]


def test_binary_answers_are_what_the_document_says(api, document):
    for accept, media in (("image/png", "image/png"), ("image/webp", "image/webp"), ("image/jpeg", "image/jpeg")):
        r = api.post("/v1/render", json=SCENE, headers={"Accept": accept})
        assert r.status_code == 200 and r.headers["content-type"] == media
        document["/v1/render"]["POST"].validate_response(r)
    r = api.post("/v1/bake", json={"scene": SCENE, "size": 16}, headers={"Accept": "image/png"})
    assert r.headers["content-type"] == "image/png" and r.headers["x-shadeplay-asset"].startswith("sha256:")
    document["/v1/bake"]["POST"].validate_response(r)
