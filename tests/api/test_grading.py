"""POST /v1/grade, /v1/compare and grading jobs: the mistake corpus is caught, correct
work passes, grades are deterministic, jobs survive a restart."""

from __future__ import annotations

import base64
import json

import numpy as np
import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.config import Settings
from server.encode import decode_png
from server.jobs import JobStore
from tests.grading_corpus import CASES, STANDARD_SCENES, source
from tests.support import wait_for_job


@pytest.fixture(scope="module")
def paths(tmp_path_factory):
    d = tmp_path_factory.mktemp("grading")
    return {"asset_dir": str(d / "assets"), "jobs_db": str(d / "jobs.sqlite3")}


@pytest.fixture(scope="module")
def api(paths):
    with TestClient(create_app(Settings(workers=2, **paths))) as c:
        yield c


def grade(api, **body):
    r = api.post("/v1/grade", json=body)
    assert r.status_code == 200, r.text
    return r.json()


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("metric", ["flip", "psnr", "max_abs", "ssim"])
def test_corpus_is_caught_and_correct_work_passes(api, name, metric):
    submission, reference, should_pass = CASES[name]
    result = grade(api, submission=submission, reference=reference, scenes=STANDARD_SCENES, metric=metric)
    assert result["passed"] is should_pass, [(s["index"], s[metric], s["reason"]) for s in result["scenes"]]
    if not should_pass:
        failed = [s for s in result["scenes"] if not s["passed"]]
        assert failed and all(s["reason"] and metric in s["reason"] for s in failed)


def test_reference_against_itself_is_perfect_and_reruns_are_identical(api):
    body = {"submission": {"lighting": "blinn_phong"}, "reference": {"lighting": "blinn_phong"}, "scenes": STANDARD_SCENES}
    first = api.post("/v1/grade", json=body)
    result = first.json()
    assert result["score"] == 1.0 and result["passed"]
    for s in result["scenes"]:
        assert s["flip"] == 0 and s["psnr"] == 100 and s["max_abs"] == 0 and s["ssim"] == 1 and s["reason"] is None
    assert api.post("/v1/grade", json=body).content == first.content


def test_result_shape_and_heatmap(api):
    result = grade(api, submission={"shader": {"fragment": source("spec_not_gated.frag")}}, reference={"lighting": "blinn_phong"},
                   scenes=STANDARD_SCENES[-1:], metric="flip", threshold=0.01)
    s = result["scenes"][0]
    assert set(s) >= {"index", "passed", "flip", "psnr", "max_abs", "over_tolerance_pct", "ssim", "heatmap", "reason"}
    assert s["heatmap"].startswith("data:image/png;base64,")
    heat = decode_png(base64.b64decode(s["heatmap"].split(",", 1)[1]))
    assert heat.shape == (128, 128, 3) and heat.std() > 0
    assert result["score"] == 0.0 and "above the threshold 0.01" in s["reason"]


def test_reference_image_upload(api):
    render = api.post("/v1/render", json=STANDARD_SCENES[0])
    image_id = api.post("/v1/assets", files={"file": ("ref.png", render.content)}).json()["id"]
    result = grade(api, submission={"shader": {"fragment": source("correct.frag")}}, reference={"image": image_id},
                   scenes=STANDARD_SCENES[:1])
    assert result["passed"] and result["scenes"][0]["max_abs"] <= 1
    wrong_size = grade(api, submission={}, reference={"image": image_id}, scenes=[{"width": 64, "height": 64}])
    assert not wrong_size["passed"] and wrong_size["scenes"][0]["error"]["type"] == "size_mismatch"


def test_a_shader_that_does_not_compile_fails_its_scenes_with_the_reason(api):
    result = grade(api, submission={"shader": {"fragment": "#version 410 core\nvoid main() { oops; }"}},
                   reference={"lighting": "blinn_phong"}, scenes=STANDARD_SCENES[:2])
    assert result["score"] == 0
    for s in result["scenes"]:
        assert s["error"]["type"] == "shader_compile_error" and "line 2" in s["reason"]


def test_an_interface_error_is_the_reason_naming_every_name(api):
    from tests.shader_corpus import CORRECT, source as corpus_source

    frag = corpus_source("learnopengl/basic_lighting.frag")
    result = grade(api, submission={"shader": {"fragment": frag}}, reference={"lighting": "phong"}, scenes=STANDARD_SCENES[:1])
    s = result["scenes"][0]
    assert s["passed"] is False and s["error"]["type"] == "shader_interface_error"
    for name in ("FragPos", "Normal", "lightPos", "viewPos", "lightColor", "objectColor"):
        assert name in s["reason"]
    assert '"dialect": "learnopengl"' in s["reason"]
    # The same shader with its dialect, against the model as LearnOpenGL teaches it, passes.
    submission, builtin = CORRECT["learnopengl/basic_lighting"]
    result = grade(api, submission={"shader": submission["shader"]}, reference=builtin,
                   scenes=[{"width": 128, "height": 128, "material": submission["material"], "lights": submission["lights"]}])
    assert result["passed"] is True, result["scenes"][0]


def test_nothing_drawn_is_a_warning_header(api):
    vert = ("#version 410 core\nlayout(location = 0) in vec3 a_position;\nout vec3 v_position;\nout vec3 v_normal;\n"
            "void main() { v_position = a_position; v_normal = a_position; gl_Position = vec4(9.0, 9.0, 0.0, 1.0); }\n")
    r = api.post("/v1/render", json={"width": 16, "height": 16, "shader": {"vertex": vert}})
    assert r.status_code == 200 and r.headers["x-shadeplay-warning"] == "nothing was drawn: check gl_Position"


@pytest.mark.parametrize(
    "body, loc",
    [
        ({"submission": {}, "reference": {}, "scenes": [{}] * 33}, ["scenes"]),
        ({"submission": {}, "reference": {}, "metric": "mse"}, ["metric"]),
        ({"submission": {}, "reference": {}, "extra": 1}, ["extra"]),
        ({"reference": {}}, ["submission"]),
        ({"submission": {}, "reference": {"images": ["a"]}, "scenes": [{}, {}]}, ["reference", "images"]),
        ({"submission": {}, "reference": {}, "tolerance": 300}, ["tolerance"]),
        ({"submission": {}, "reference": {}, "threshold": "high"}, ["threshold"]),
    ],
)
def test_bad_grade_requests_are_422(api, body, loc):
    r = api.post("/v1/grade", json=body)
    assert r.status_code == 422 and r.json()["loc"] == loc


def test_a_bad_scene_fails_alone(api):
    result = grade(api, submission={}, reference={"lighting": "phong"}, scenes=[{"width": 32, "height": 32}, {"width": -5}])
    assert result["scenes"][1]["error"]["loc"] == ["scenes", 1, "width"] and not result["scenes"][1]["passed"]
    assert "flip" in result["scenes"][0]


def test_compare(api):
    a, b = {"width": 64, "height": 64}, {"width": 64, "height": 64, "lighting": "phong"}
    r = api.post("/v1/compare", json={"a": a, "b": b})
    assert r.status_code == 200
    scores = r.json()["scores"]
    assert scores["flip"] > 0.005 and scores["psnr"] < 40 and scores["max_abs"] > 20
    # The scores are the two renders' own, by their definitions (docs/autograding.md),
    # computed here from the PNGs /v1/render returns for the same scenes.
    pa, pb = (decode_png(api.post("/v1/render", json=x).content).astype(np.int64) for x in (a, b))
    diff = np.abs(pa - pb).max(-1)
    mse = np.mean(((pa - pb) / 255.0) ** 2)
    assert scores["max_abs"] == diff.max()
    assert scores["psnr"] == pytest.approx(10 * np.log10(1 / mse), abs=1e-4)  # reported to 4 decimals
    assert scores["over_tolerance_pct"] == pytest.approx(100 * np.mean(diff > 2), abs=1e-4)
    same = api.post("/v1/compare", json={"a": {"width": 32, "height": 32}, "b": {"width": 32, "height": 32}}).json()["scores"]
    assert same["flip"] == 0 and same["psnr"] == 100
    assert api.post("/v1/compare", json={"a": {"width": 32}, "b": {"width": 64}}).status_code == 422



def test_async_grade_job(api):
    body = {"submission": {"shader": {"fragment": source("correct.frag")}}, "reference": {"lighting": "blinn_phong"},
            "scenes": STANDARD_SCENES, "async": True}
    r = api.post("/v1/grade", json=body)
    assert r.status_code == 202
    job = wait_for_job(api, r.json()["url"])
    assert job["status"] == "done" and job["done"] == job["total"] == len(STANDARD_SCENES)
    sync = grade(api, **{k: v for k, v in body.items() if k != "async"})
    assert job["result"] == sync  # the same grade, computed by the runner
    assert api.get("/v1/jobs/nope").status_code == 404


def test_a_job_interrupted_by_a_restart_is_requeued_and_finishes(tmp_path):
    paths = {"asset_dir": str(tmp_path / "a"), "jobs_db": str(tmp_path / "jobs.sqlite3")}
    store = JobStore(paths["jobs_db"])
    request = {"submission": {}, "reference": {"lighting": "phong"}, "scenes": [{"width": 32, "height": 32}], "metric": "flip",
               "threshold": 0.01, "tolerance": 2, "async": True}
    job_id = store.create("grade", request, 1)
    assert store.claim_next()[0] == job_id  # a service took it, then stopped mid-job
    store.close()
    assert json.loads(json.dumps(JobStore(paths["jobs_db"]).get(job_id)))["status"] == "running"
    with TestClient(create_app(Settings(workers=1, **paths))) as restarted:
        job = wait_for_job(restarted, f"/v1/jobs/{job_id}")
    assert job["status"] == "done" and job["attempts"] == 2 and job["result"]["score"] == 0.0


def test_the_documented_folder_script_writes_a_csv(tmp_path):
    """docs/autograding.md's script, run for real against a live service."""
    import csv
    import subprocess
    import sys
    from pathlib import Path

    from tests.live import LiveServer

    folder = tmp_path / "submissions"
    folder.mkdir()
    (folder / "alice.frag").write_text(source("correct.frag"))
    (folder / "bob.frag").write_text(source("spec_not_gated.frag"))
    server = LiveServer(workers=2, data_dir=tmp_path)
    try:
        script = Path(__file__).resolve().parents[2] / "docs" / "examples" / "grade_folder.py"
        out = subprocess.run([sys.executable, str(script), str(folder), str(tmp_path / "grades.csv"), "--url", server.url],
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
    finally:
        server.stop()
    rows = {r["student"]: r for r in csv.DictReader((tmp_path / "grades.csv").open())}
    assert rows["alice"]["passed"] == "True" and rows["alice"]["score"] == "1.000"
    assert rows["bob"]["passed"] == "False" and "scene 3" in rows["bob"]["reasons"]


def test_compare_runs_its_metrics_off_the_web_process(tmp_path):
    """/v1/compare's renders and metrics run on a render process (a graded pair): the web
    process holds only the answer.  Once FLIP ran on a web thread holding the GIL: 19–22 s
    without an answer to anything at 4096², and the web process at 3.5–4.8 GB.  The issue's
    own figure: /livez answers within 1 s throughout."""
    import threading
    import time

    from tests.live import LiveServer

    # A render timeout that a loaded machine's FLIP at 1024² stays within (one thread: the
    # render processes run FLIP single-threaded, server/worker/process.py).
    server = LiveServer(workers=1, data_dir=tmp_path, render_timeout_s="90")
    try:
        pid = server.process.pid

        def peak_rss_mb() -> float:
            with open(f"/proc/{pid}/status") as f:
                return int(next(line for line in f if line.startswith("VmHWM")).split()[1]) / 1024

        before = peak_rss_mb()
        a = {"width": 1024, "height": 1024, "msaa": 0}
        answer = {}
        t = threading.Thread(target=lambda: answer.update(r=server.client.post(
            "/v1/compare", json={"a": a, "b": dict(a, lighting="phong")}, timeout=300)))
        t0 = time.monotonic()
        t.start()
        worst = 0.0
        while t.is_alive():
            s = time.monotonic()
            assert server.client.get("/livez").status_code == 200
            worst = max(worst, time.monotonic() - s)
        took = time.monotonic() - t0
        r = answer["r"]
        assert r.status_code == 200, r.text[:300]
        assert r.json()["scores"]["flip"] > 0 and r.json()["heatmap"].startswith("data:image/png;base64,")
        grown = peak_rss_mb() - before
        print(f"compare 1024²: {took:.1f} s; /livez worst {worst * 1e3:.0f} ms; web peak RSS grew {grown:.0f} MB")
        assert worst < 1.0
        # Two decoded 1024² images alone are 6 MB, FLIP's float buffers ten times that.
        assert grown < 64, grown
    finally:
        server.stop()


def test_a_compare_past_the_render_timeout_is_refused_up_front(api):
    """4096² once stalled the web process 19–22 s; as a pair it is admitted by its cost."""
    a = {"width": 4096, "height": 4096, "msaa": 0}
    r = api.post("/v1/compare", json={"a": a, "b": dict(a, lighting="phong")})
    assert r.status_code == 422, r.text[:300]
    assert r.json()["loc"][0] == "a" and "SHADEPLAY_RENDER_TIMEOUT_S" in r.json()["message"]


def test_a_students_alpha_is_not_the_coverage(api):
    """Issue 28: a fragment stage writing alpha 0 (the three.js teapot demo does) drew the
    sphere, yet was told "nothing was drawn" with 0 pixels per triangle, and the PNG cache
    repeated it.  The coverage is the depth test's: the same pixels per triangle as the
    built-in program's, no warning, on the render and on its cached answer alike."""
    frag = "#version 410 core\nout vec4 frag_color;\nvoid main() { frag_color = vec4(0.8, 0.3, 0.1, 0.0); }\n"
    scene = {"width": 64, "height": 64, "mesh": {"primitive": "sphere", "subdivisions": 2}}
    builtin = api.post("/v1/render", json=scene)
    first = api.post("/v1/render", json=dict(scene, shader={"fragment": frag}))
    again = api.post("/v1/render", json=dict(scene, shader={"fragment": frag}))
    ppt = float(builtin.headers["x-shadeplay-pixels-per-triangle"])
    assert ppt > 5  # 64² over 320 triangles: no warning for the built-in either
    for r in (first, again):
        assert r.status_code == 200 and "x-shadeplay-warning" not in r.headers, r.headers.get("x-shadeplay-warning")
        assert float(r.headers["x-shadeplay-pixels-per-triangle"]) == ppt
    assert again.headers["x-shadeplay-cache"] == "hit" and first.headers["x-shadeplay-cache"] == "miss"
