"""Schemathesis against the app's own OpenAPI, in process over ASGI, on every operation:
no 5xx, and every response conforms to its documented schema.  Fixed example budget.

The apps run with SHADEPLAY_AUTH=required, so their documents carry the bearer scheme and
the 401/403 answers.  Every generated case is sent with an admin's token: the role that
may call every operation, so /healthz's and /metrics' own answers are generated and
checked too (a student's token would only ever get their 403).  The refusals (no token, an
unknown one, another scheme, a student on the admin routes) are sent to every operation
explicitly and held to the same two checks."""

from __future__ import annotations

import json
import os
import tempfile

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import response_schema_conformance

from server.app import create_app
from server.auth.http import REALM
from server.auth.tokens import TokenStore
from server.config import Settings

EXAMPLES = int(os.environ.get("SHADEPLAY_SCHEMATHESIS_EXAMPLES", "20"))
_dir = tempfile.mkdtemp(prefix="shadeplay-schemathesis-")
# One tokens file for both apps (SHADEPLAY_TOKENS_FILE).
AUTH = {"auth": "required", "tokens_file": f"{_dir}/tokens.json"}
_tokens = TokenStore.open(Settings(**AUTH))
ADMIN = "Bearer " + _tokens.add("schemathesis-admin", "admin")
STUDENT = "Bearer " + _tokens.add("schemathesis-student", "student")
# Pixel, batch and grade limits keep generated requests cheap (the default 512² still
# renders); the code paths are the same as with the defaults.
app = create_app(Settings(**AUTH, workers=2, asset_dir=f"{_dir}/a", jobs_db=f"{_dir}/j.db", max_pixels=512 * 512,
                          max_batch=4, max_grade_scenes=4, render_timeout_s=20, max_queue=256, log_level="WARNING"))
# From the document itself: loading it through the app would run (and replace) its lifespan.
schema = schemathesis.openapi.from_dict(app.openapi())


def _as_file(entry):
    """Generated multipart parts may be numbers or text; httpx wants bytes for a file part."""
    name, value = entry
    if isinstance(value, tuple):
        filename, data, *rest = value
        if not isinstance(data, (bytes, bytearray)):
            data = str(data).encode()
        return name, (filename, data, *rest)
    if not isinstance(value, (bytes, bytearray)):
        value = str(value).encode()
    return name, value


@pytest.fixture(scope="module")
def client():
    # One client for every call: the lifespan (and the worker pool's event loop) stays up.
    with TestClient(app, base_url="http://testserver") as c:
        yield c


# Grading and comparing run ꟻLIP and SSIM on every image (seconds at 512², and
# schemathesis adds boundary cases beyond the budget): they go to an app whose images are
# at most 64², so generated scenes are cheap (the default 512² is a 422 there).
HEAVY = ["/v1/grade", "/v1/compare"]
heavy_app = create_app(Settings(**AUTH, workers=1, asset_dir=f"{_dir}/a", jobs_db=f"{_dir}/j2.db", max_width=64, max_height=64,
                                max_pixels=64 * 64, max_batch=4, max_grade_scenes=4, render_timeout_s=20,
                                max_queue=256, log_level="WARNING"))


# Its own document: the limits it is built with are written into the scene's schema.
heavy_schema = schemathesis.openapi.from_dict(heavy_app.openapi())


@pytest.fixture(scope="module")
def heavy_client():
    with TestClient(heavy_app, base_url="http://testserver") as c:
        yield c


def _check(case, client, authorization: str | None = ADMIN):
    """Send ``case`` with ``authorization`` as its Authorization header (in place of any the
    generator wrote for the bearer scheme; None: no header), check the answer, return it."""
    case.headers.pop("Authorization", None)
    if authorization is not None:
        case.headers["Authorization"] = authorization
    kwargs = case.as_transport_kwargs(base_url="http://testserver")
    kwargs.pop("cookies", None)
    if kwargs.get("files"):
        kwargs["files"] = [_as_file(f) for f in kwargs["files"]]
    if isinstance(kwargs.get("data"), (bytes, str)):  # a raw body is content= (data= for it is deprecated)
        kwargs["content"] = kwargs.pop("data")
    response = client.request(**{k: v for k, v in kwargs.items() if k in ("method", "url", "headers", "params", "content", "json", "files", "data")})
    response.request.read()  # a multipart body is a stream; the check reads it
    case.validate_response(response, checks=[not_a_server_error, response_schema_conformance])
    return response


@schema.exclude(path=HEAVY).parametrize()
@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
def test_no_server_errors_and_documented_responses(case, client):
    _check(case, client)


@heavy_schema.include(path=HEAVY).parametrize()
@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
def test_grading_operations(case, heavy_client):
    _check(case, heavy_client)


# The classes of input that once got a 5xx (docs/security.md, "Input that used to get a
# 5xx"), sent raw to every JSON operation and held to the same two checks: generated
# requests did not find them (no generator writes a 4,301-digit integer, 1e400 or a ragged
# matrix of the right sizes).
LONG = "1" * 4301
_FRAG = "#version 330\nuniform mat2 u_m;\nout vec4 c;\nvoid main() { c = vec4(u_m[0][0]); }\n"
RAGGED = json.dumps({"width": 8, "height": 8, "shader": {"fragment": _FRAG, "uniforms": {"u_m": [[1, 0], [0, 1, 0]]}}})
STRING = json.dumps({"width": 8, "height": 8, "shader": {"fragment": _FRAG, "uniforms": {"u_m": "identity"}}})
# 4096² × supersample 2 × MSAA 2 in rgba32f: past a render process's memory (the GPU part
# of the issue refuses it up front).
HUGE = json.dumps({"width": 4096, "height": 4096, "msaa": 2, "quality": {"supersample": 2, "precision": "rgba32f"}})
CLASSES = {
    "/v1/render": ['{"width": %s}' % LONG, RAGGED, STRING, HUGE],
    "/v1/shader": ['{"width": %s}' % LONG, RAGGED],
    "/v1/render/batch": ['{"scenes": [{"width": %s}]}' % LONG, '{"scenes": [%s]}' % RAGGED],
    "/v1/grade": ['{"submission": {}, "reference": {}, "threshold": %s}' % LONG,
                  '{"submission": {}, "reference": {}, "threshold": 1e400}',
                  '{"submission": {}, "reference": {}, "threshold": 1e400, "async": true}',
                  '{"submission": {}, "reference": {}, "threshold": %s}' % ("1" + "0" * 400),
                  '{"submission": {"shader": %s}, "reference": {}}' % json.dumps(json.loads(RAGGED)["shader"])],
    "/v1/compare": ['{"a": {}, "b": {}, "tolerance": %s}' % LONG, '{"a": {}, "b": {}, "tolerance": 1e400}',
                    '{"a": %s, "b": {"width": 8, "height": 8}}' % RAGGED],
    "/v1/bake": ['{"scene": {}, "size": %s}' % LONG, '{"scene": {}, "size": 1e400}'],
    "/v1/tradeoff": ['{"scene": {}, "repeats": %s}' % LONG, '{"scene": {}, "repeats": 1e400}'],
}


@pytest.mark.parametrize("path, body", [(p, b) for p, bodies in CLASSES.items() for b in bodies],
                         ids=[f"{p}-{i}" for p, bodies in CLASSES.items() for i in range(len(bodies))])
def test_the_classes_that_once_got_a_5xx(client, path, body):
    case = schema[path]["POST"].Case(body={})
    response = client.post(path, content=body.encode(), headers={"Content-Type": "application/json", "Authorization": ADMIN})
    # 4xx; or 200 where the request holds scenes that fail alone (a batch's manifest, a
    # grade's scene), the scene's error in the answer.
    ok = 400 <= response.status_code < 500 or (path in ("/v1/render/batch", "/v1/grade") and response.status_code == 200)
    assert ok, (response.status_code, response.text[:300])
    case.validate_response(response, checks=[not_a_server_error, response_schema_conformance])


# The refusals, on every operation of the document: the header each sends (None: none).
REFUSED = {"no token": None, "unknown token": "Bearer spt_" + "A" * 43, "another scheme": "Basic eDp5"}
DOCUMENT = app.openapi()
OPERATIONS = [(method.upper(), path, op) for path, ops in DOCUMENT["paths"].items() for method, op in ops.items()]
PATH_VALUES = {"asset_id": "sha256:" + "0" * 64, "job_id": "0" * 32}


def _case(method: str, path: str):
    names = [p["name"] for op in DOCUMENT["paths"][path].values() for p in op.get("parameters", []) if p["in"] == "path"]
    return schema[path][method].Case(path_parameters={n: PATH_VALUES[n] for n in names})


@pytest.mark.parametrize("method, path, op", OPERATIONS, ids=[f"{m} {p}" for m, p, _ in OPERATIONS])
@pytest.mark.parametrize("refusal", REFUSED)
def test_every_operation_without_a_usable_token(client, refusal, method, path, op):
    """An operation the document marks with the bearer scheme answers 401 and its challenge
    (before reading any body); one it does not mark is open."""
    response = _check(_case(method, path), client, REFUSED[refusal])
    if "security" in op:
        assert response.status_code == 401, (response.status_code, response.text[:300])
        assert response.headers["WWW-Authenticate"].startswith(REALM)
        assert response.json()["type"] == "unauthorized"
    else:
        assert response.status_code in (200, 503), (response.status_code, response.text[:300])


# A 403 is documented where a role decides: always on the admin routes; on others for some
# requests only (e.g. a student's shared upload), so there a student's answer is only held
# to the two checks.
ROLE_DEPENDENT = [(m, p) for m, p, op in OPERATIONS if "403" in op["responses"]]
ADMIN_ONLY = {("GET", "/healthz"), ("GET", "/metrics")}


@pytest.mark.parametrize("method, path", ROLE_DEPENDENT, ids=[f"{m} {p}" for m, p in ROLE_DEPENDENT])
def test_a_student_where_a_role_decides(client, method, path):
    response = _check(_case(method, path), client, STUDENT)
    if (method, path) in ADMIN_ONLY:
        assert response.status_code == 403 and response.json()["type"] == "forbidden", response.text[:300]
        assert response.headers["WWW-Authenticate"] == REALM + ', error="insufficient_scope"'


def test_the_admin_routes_document_their_403():
    assert ADMIN_ONLY <= set(ROLE_DEPENDENT)
