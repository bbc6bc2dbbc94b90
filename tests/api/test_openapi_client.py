"""A Python client generated from the live service's /openapi.json (openapi-python-client,
as docs/api.md tells a course to) renders and grades: the document is good enough to
program against, not just to read.

The client is generated into tmp_path from what a running `python -m server` serves, with
the configuration docs/api.md gives (no post-hooks: no ruff run; the image types read as
bytes), and imported from there.  It talks to the server over HTTP with its own httpx.
"""

from __future__ import annotations

import importlib
import io
import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from server.reference import reference_image
from tests.live import wait_until
from tests.support import erode, errors_255, interior, scene

PACKAGE = "shadeplay_client"
# docs/api.md's configuration: the image and ZIP answers as bytes (File), no formatter run.
CONFIG = {
    "project_name_override": "shadeplay-client",
    "package_name_override": PACKAGE,
    "post_hooks": [],
    "content_type_overrides": {m: "application/octet-stream" for m in ("image/png", "image/webp", "image/jpeg", "application/zip")},
}


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    from tests.live import LiveServer

    folder = tmp_path_factory.mktemp("openapi-client-server")
    server = LiveServer(workers=1, data_dir=folder)
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture(scope="module")
def sc(live, tmp_path_factory):
    """The generated package, imported from where it was generated."""
    out = tmp_path_factory.mktemp("openapi-client")
    spec = live.client.get("/openapi.json")
    assert spec.status_code == 200
    (out / "openapi.json").write_bytes(spec.content)
    (out / "config.json").write_text(json.dumps(CONFIG))
    gen = subprocess.run(
        [sys.executable, "-m", "openapi_python_client", "generate", "--path", str(out / "openapi.json"),
         "--config", str(out / "config.json"), "--output-path", str(out / "client")],
        capture_output=True, text=True, timeout=120,
    )
    assert gen.returncode == 0, gen.stdout + gen.stderr
    # Every operation generated: the tool prints a warning for each piece it had to leave out.
    assert "Warning" not in gen.stdout + gen.stderr, gen.stdout + gen.stderr
    sys.path.insert(0, str(out / "client"))
    try:
        package = importlib.import_module(PACKAGE)
        yield package
    finally:
        sys.path.remove(str(out / "client"))
        for name in [m for m in sys.modules if m == PACKAGE or m.startswith(PACKAGE + ".")]:
            del sys.modules[name]


@pytest.fixture(scope="module")
def api(sc, live):
    import httpx  # the generated client's HTTP library (a requirement of openapi-python-client)

    with sc.Client(base_url=live.url, timeout=httpx.Timeout(60.0), raise_on_unexpected_status=True) as c:
        yield c


def test_every_operation_is_a_function_named_by_its_operation_id(sc, live):
    spec = live.client.get("/openapi.json").json()
    for path, ops in spec["paths"].items():
        for op in ops.values():
            tag = op["tags"][0]
            snake = "".join("_" + ch.lower() if ch.isupper() else ch for ch in op["operationId"])
            module = importlib.import_module(f"{PACKAGE}.api.{tag}.{snake}")
            assert callable(module.sync_detailed), (path, op["operationId"])


def test_render_with_the_client_matches_the_reference(sc, api):
    """The generated render() sends a typed Scene and gets the PNG's bytes: the picture is
    the float64 reference's, at the tolerance the plain HTTP test holds it to."""
    from shadeplay_client.api.render import render
    from shadeplay_client.models import Material, PointLight, Scene

    request = Scene(width=96, height=80, lights=[PointLight(type_="point", position=[2.0, 3.0, 4.0])], material=Material(shininess=50.0))
    body = request.to_dict()  # what the client sends: the fields given, and the defaults it fills in
    assert body["lights"] == [{"type": "point", "position": [2.0, 3.0, 4.0]}] and body["material"]["shininess"] == 50.0
    response = render.sync_detailed(client=api, body=request)
    assert response.status_code == 200 and response.headers["content-type"] == "image/png"
    assert response.headers["etag"] and response.headers["x-shadeplay-cache"] in ("hit", "miss")
    png = response.parsed.payload.read()
    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
    assert pixels.shape == (80, 96, 3)
    ref = reference_image(scene(**body))
    worst, rms = errors_255(pixels, ref.quantized(), interior(ref.mask, margin=3))
    assert worst <= 2 and rms <= 0.6
    background = erode(~ref.mask, 3)  # away from the silhouette's multisampled edge
    assert background.sum() > 1000 and (pixels[background] == ref.quantized()[background]).all()


def test_a_rejected_scene_comes_back_as_the_error_model(sc, api):
    from shadeplay_client.api.render import render
    from shadeplay_client.models import Error, Scene

    response = render.sync_detailed(client=api, body=Scene(width=0))
    assert response.status_code == 422
    error = response.parsed
    assert isinstance(error, Error)
    assert error.type_ == "validation_error" and error.loc == ["width"] and error.request_id == response.headers["x-request-id"]


# Two scenes: a highlight, where Phong's and Blinn-Phong's differ, and a matte sphere (no
# specular term), where the two are the same picture.
SCENES = [{"width": 48, "height": 48, "material": {"shininess": 20.0}},
          {"width": 48, "height": 48, "material": {"specular": [0.0, 0.0, 0.0]}}]


def test_grade_with_the_client_says_what_plain_http_says(sc, api, live):
    """A "student" render (Phong) graded against the reference (the default Blinn-Phong):
    the typed answer carries the score and verdicts of the plain HTTP answer, field by field.

    submission and reference are laid over each scene, so they are built with from_dict,
    which sends only the fields given (the constructor fills in every default, which would
    be laid over the scenes too: docs/api.md)."""
    from shadeplay_client.api.grading import grade
    from shadeplay_client.models import GradeRequest, GradeResult, Scene

    request = GradeRequest(submission=Scene.from_dict({"lighting": "phong"}), reference=Scene.from_dict({}),
                           scenes=[Scene.from_dict(s) for s in SCENES])
    assert request.to_dict() == {"submission": {"lighting": "phong"}, "reference": {}, "scenes": SCENES,
                                 "metric": "flip", "tolerance": 2, "async": False}
    response = grade.sync_detailed(client=api, body=request)
    assert response.status_code == 200
    result = response.parsed
    assert isinstance(result, GradeResult)
    plain = live.client.post("/v1/grade", json=request.to_dict()).json()
    assert result.to_dict() == plain
    assert result.score == plain["score"] == 0.5 and result.passed is False
    assert [s.passed for s in result.scenes] == [False, True]
    highlight, matte = result.scenes
    assert highlight.flip > result.threshold and "above the threshold" in highlight.reason
    assert matte.max_abs == 0 and matte.reason is None
    assert highlight.heatmap.startswith("data:image/png;base64,")


def test_async_grade_and_its_job_with_the_client(sc, api, live):
    from shadeplay_client.api.grading import get_job, grade
    from shadeplay_client.models import GradeRequest, Job, JobQueued, JobStatus, Scene, SceneLighting

    request = GradeRequest.from_dict({"submission": {"lighting": "phong"}, "reference": {}, "scenes": SCENES, "async": True})
    queued = grade.sync_detailed(client=api, body=request)
    assert queued.status_code == 202 and isinstance(queued.parsed, JobQueued)
    def finished():
        job = get_job.sync(queued.parsed.job, client=api)
        assert isinstance(job, Job)
        return job if job.status in (JobStatus.DONE, JobStatus.FAILED) else None

    job = wait_until(finished, 60, "the async grade")
    assert job.status == JobStatus.DONE
    assert job.result.score == 0.5 and [s.passed for s in job.result.scenes] == [False, True]
    assert isinstance(request.submission, Scene) and request.submission.lighting == SceneLighting.PHONG
