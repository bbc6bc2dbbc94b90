"""Schemathesis against the app's own OpenAPI, in process over ASGI, on every operation:
no 5xx, and every response conforms to its documented schema.  Fixed example budget."""

from __future__ import annotations

import os
import tempfile

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import response_schema_conformance

from server.app import create_app
from server.config import Settings

EXAMPLES = int(os.environ.get("SHADEPLAY_SCHEMATHESIS_EXAMPLES", "20"))
_dir = tempfile.mkdtemp(prefix="shadeplay-schemathesis-")
# Pixel, batch and grade limits keep generated requests cheap (the default 512² still
# renders); the code paths are the same as with the defaults.
app = create_app(Settings(workers=2, asset_dir=f"{_dir}/a", jobs_db=f"{_dir}/j.db", max_pixels=512 * 512,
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
heavy_app = create_app(Settings(workers=1, asset_dir=f"{_dir}/a", jobs_db=f"{_dir}/j2.db", max_width=64, max_height=64,
                                max_pixels=64 * 64, max_batch=4, max_grade_scenes=4, render_timeout_s=20,
                                max_queue=256, log_level="WARNING"))


# Its own document: the limits it is built with are written into the scene's schema.
heavy_schema = schemathesis.openapi.from_dict(heavy_app.openapi())


@pytest.fixture(scope="module")
def heavy_client():
    with TestClient(heavy_app, base_url="http://testserver") as c:
        yield c


def _check(case, client):
    kwargs = case.as_transport_kwargs(base_url="http://testserver")
    kwargs.pop("cookies", None)
    if kwargs.get("files"):
        kwargs["files"] = [_as_file(f) for f in kwargs["files"]]
    if isinstance(kwargs.get("data"), (bytes, str)):  # a raw body is content= (data= for it is deprecated)
        kwargs["content"] = kwargs.pop("data")
    response = client.request(**{k: v for k, v in kwargs.items() if k in ("method", "url", "headers", "params", "content", "json", "files", "data")})
    response.request.read()  # a multipart body is a stream; the check reads it
    case.validate_response(response, checks=[not_a_server_error, response_schema_conformance])


@schema.exclude(path=HEAVY).parametrize()
@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
def test_no_server_errors_and_documented_responses(case, client):
    _check(case, client)


@heavy_schema.include(path=HEAVY).parametrize()
@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
def test_grading_operations(case, heavy_client):
    _check(case, heavy_client)
