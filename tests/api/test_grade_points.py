"""POST /v1/grade in points: a rubric's names, points, metrics and partial credit, the
renders on request, the reference cache, and "not gradable" for a scene the service failed on.

Small scenes (64²) on real render processes.  Partial credit is checked against its closed
form from each scene's own reported score; the images against /v1/render of the same scenes;
the cache by the PNG cache's counters on /metrics and by the same answer with it off.
"""

from __future__ import annotations

import base64

import numpy as np
import pytest
from fastapi.testclient import TestClient
from prometheus_client.parser import text_string_to_metric_families

from server.api import models as M
from server.app import create_app
from server.config import Settings
from server.encode import decode_png
from tests.support import wait_for_job

S = {"width": 64, "height": 64}
# The submission differs from the reference (the default material) everywhere its highlight is.
DULL = {"material": {"shininess": 8}}
NO_SPECULAR = {**S, "material": {"specular": [0, 0, 0]}}  # shininess does not show: both images are the same
BAD_GLSL = {"shader": {"fragment": "#version 410 core\nvoid main() { oops; }"}}


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    d = tmp_path_factory.mktemp("points")
    # One retry-free crash per crashed pair (the crash test kills a render process once).
    settings = Settings(workers=2, asset_dir=str(d / "a"), jobs_db=str(d / "j.db"), test_hooks=True, crash_retries=0,
                        log_level="WARNING")
    with TestClient(create_app(settings)) as c:
        yield c


@pytest.fixture(scope="module")
def uncached(tmp_path_factory):
    """The same service with SHADEPLAY_GRADE_REFERENCE_CACHE=0 (read from the environment)."""
    d = tmp_path_factory.mktemp("uncached")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SHADEPLAY_GRADE_REFERENCE_CACHE", "0")
        settings = Settings(workers=1, asset_dir=str(d / "a"), jobs_db=str(d / "j.db"), log_level="WARNING")
    assert settings.grade_reference_cache is False
    with TestClient(create_app(settings)) as c:
        yield c


def grade(client, **body) -> dict:
    r = client.post("/v1/grade", json={"reference": {}, **body})
    assert r.status_code == 200, r.text
    out = r.json()
    M.GradeResult.model_validate(out)  # every field documented (extra fields are refused)
    return out


def cache_lookups(client, result: str) -> float:
    for family in text_string_to_metric_families(client.get("/metrics").text):
        for sample in family.samples:
            if sample.name == "shadeplay_png_cache_total" and sample.labels.get("result") == result:
                return sample.value
    return 0.0


def pixels(data_url: str) -> np.ndarray:
    head, data = data_url.split(",", 1)
    assert head == "data:image/png;base64"
    return decode_png(base64.b64decode(data))


def test_partial_credit_is_linear_between_the_threshold_and_zero_credit(api):
    scenes = [S] * 6
    rubric = [
        {"name": "band", "points": 3, "zero_credit": 0.9},            # flip 0.01 .. 0.9
        {"name": "past zero", "points": 2, "zero_credit": 0.02},      # flip beyond 0.02: nothing
        {"name": "within", "points": 5, "threshold": 0.5, "zero_credit": 0.9},
        {"name": "psnr band", "points": 1.5, "metric": "psnr", "zero_credit": 5},  # 50 dB .. 5 dB
        {"name": "psnr past zero", "metric": "psnr", "zero_credit": 30},
        {"name": "psnr within", "points": 4, "metric": "psnr", "threshold": 10},
    ]
    out = grade(api, submission=DULL, scenes=scenes, rubric=rubric)
    by = {s["name"]: s for s in out["scenes"]}
    flip, psnr = by["band"]["flip"], by["psnr band"]["psnr"]
    # The bands below hold this pair's scores (the closed forms would be vacuous otherwise).
    assert 0.02 < flip < 0.5 and 10 < psnr < 30, (flip, psnr)
    expected = {"band": (0.9 - flip) / (0.9 - 0.01), "past zero": 0.0, "within": 1.0,
                "psnr band": (5 - psnr) / (5 - 50), "psnr past zero": 0.0, "psnr within": 1.0}
    for entry, s in zip(rubric, out["scenes"]):
        assert s["status"] == "graded" and s["name"] == entry["name"]
        assert s["metric"] == entry.get("metric", "flip")
        assert s["threshold"] == entry.get("threshold", 0.01 if s["metric"] == "flip" else 50.0)
        assert s["credit"] == pytest.approx(expected[s["name"]], abs=1e-9), s["name"]
        assert s["max_points"] == entry.get("points", 1)
        assert s["points"] == round(s["max_points"] * s["credit"], 6)
        assert s["passed"] is (s["credit"] == 1)
        assert (s["reason"] is None) is s["passed"]
    # Every scene is the same pair of images: the same scores whatever the rubric said.
    assert {s["flip"] for s in out["scenes"]} == {flip} and {s["psnr"] for s in out["scenes"]} == {psnr}
    assert 0 < by["band"]["credit"] < 1 and 0 < by["psnr band"]["credit"] < 1
    total = sum(s["points"] for s in out["scenes"])
    assert out["points"] == pytest.approx(total, abs=1e-9) and out["max_points"] == 3 + 2 + 5 + 1.5 + 1 + 4
    assert out["score"] == out["points"] / out["max_points"] and out["gradable"] is True
    # The request's own metric and threshold are still the top level's.
    assert out["metric"] == "flip" and out["threshold"] == 0.01 and out["passed"] is False


def test_without_a_rubric_the_score_is_the_fraction_passed(api):
    scenes = [S, NO_SPECULAR, {**S, "lights": [{"type": "point", "position": [3, 2, 1]}]}]
    out = grade(api, submission=DULL, scenes=scenes)
    passed = [s["passed"] for s in out["scenes"]]
    assert passed == [False, True, False]
    assert out["score"] == 1 / 3 and out["points"] == 1 and out["max_points"] == 3
    for i, s in enumerate(out["scenes"]):
        assert s["name"] == f"scene {i}" and s["max_points"] == 1 and s["metric"] == "flip" and s["threshold"] == 0.01
        assert s["credit"] == s["points"] == (1 if s["passed"] else 0)
        assert "images" not in s  # only when asked


@pytest.mark.parametrize("rubric, loc, words", [
    ([{}], ["rubric"], "one rubric entry per scene: 1 entry for 2 scenes"),
    ([{}, {"points": -1}], ["rubric", 1, "points"], "from 0 to 1000000"),
    ([{"points": 1e7}, {}], ["rubric", 0, "points"], "from 0 to 1000000"),
    ([{"zero_credit": 0.005}, {}], ["rubric", 0, "zero_credit"], "above the threshold 0.01"),
    ([{}, {"metric": "psnr", "zero_credit": 60}], ["rubric", 1, "zero_credit"], "below the threshold 50"),
    ([{}, {"metric": "ssim", "threshold": 0.9, "zero_credit": 0.9}], ["rubric", 1, "zero_credit"], "below the threshold 0.9"),
    ([{"weight": 2}, {}], ["rubric", 0, "weight"], "unknown field; the fields are metric, name, points, threshold, zero_credit"),
    ([{"name": ""}, {}], ["rubric", 0, "name"], "at least 1 character"),
    ([{"metric": "mse"}, {}], ["rubric", 0, "metric"], "'flip', 'psnr', 'max_abs' or 'ssim'"),
    ({"0": {}}, ["rubric"], "list"),
])
def test_a_bad_rubric_is_422_naming_the_field(api, rubric, loc, words):
    r = api.post("/v1/grade", json={"submission": {}, "reference": {}, "scenes": [S, S], "rubric": rubric})
    assert r.status_code == 422, r.text
    assert r.json()["loc"] == loc and words in r.json()["message"], r.json()


def test_include_images_is_strict(api):
    r = api.post("/v1/grade", json={"submission": {}, "reference": {}, "scenes": [S], "include_images": 1})
    assert r.status_code == 422 and r.json()["loc"] == ["include_images"]


@pytest.mark.parametrize("service", ["api", "uncached"])
def test_images_are_the_renders_of_the_two_scenes(service, request):
    client = request.getfixturevalue(service)
    scene = {**S, "background": [0.2, 0.1, 0.3]}
    out = grade(client, submission=DULL, scenes=[scene, {**NO_SPECULAR, "background": [0.2, 0.1, 0.3]}],
                include_images=True)
    for s, base in zip(out["scenes"], (scene, {**NO_SPECULAR, "background": [0.2, 0.1, 0.3]})):
        reference = decode_png(client.post("/v1/render", json=base).content)
        submission = decode_png(client.post("/v1/render", json={**base, "material": {**base.get("material", {}), **DULL["material"]}}).content)
        assert np.array_equal(pixels(s["images"]["reference"]), reference)
        assert np.array_equal(pixels(s["images"]["submission"]), submission)
    assert not np.array_equal(pixels(out["scenes"][0]["images"]["submission"]), pixels(out["scenes"][0]["images"]["reference"]))
    # A submission equal to its reference: one render, both images.
    same = grade(client, submission={}, scenes=[scene], include_images=True)["scenes"][0]
    assert same["images"]["submission"] == same["images"]["reference"]
    assert np.array_equal(pixels(same["images"]["reference"]), decode_png(client.post("/v1/render", json=scene).content))


def test_a_class_renders_each_reference_once_and_the_cache_changes_no_score(api, uncached):
    scenes = [{**S, "background": [0.05, 0.1, 0.15]}, {**S, "background": [0.05, 0.1, 0.15], "material": {"shininess": 90}}]
    rubric = [{"name": "lecture sphere", "points": 2, "zero_credit": 0.9}, {"metric": "psnr", "zero_credit": 5}]
    misses, hits = cache_lookups(api, "miss"), cache_lookups(api, "hit")
    first = api.post("/v1/grade", json={"submission": DULL, "reference": {}, "scenes": scenes, "rubric": rubric,
                                        "include_images": True})
    assert first.status_code == 200, first.text
    assert (cache_lookups(api, "miss") - misses, cache_lookups(api, "hit") - hits) == (2, 0)  # each reference rendered
    second = grade(api, submission={"material": {"shininess": 50}}, scenes=scenes, rubric=rubric)
    assert (cache_lookups(api, "miss") - misses, cache_lookups(api, "hit") - hits) == (2, 2)  # ...and only once
    assert second["scenes"][0]["flip"] != first.json()["scenes"][0]["flip"]  # another submission, another grade

    # Off, the references are rendered with their pairs (no lookups), and the answer is the
    # same to the byte: scores, credit, heatmaps and images.
    before = cache_lookups(uncached, "miss"), cache_lookups(uncached, "hit")
    off = uncached.post("/v1/grade", json={"submission": DULL, "reference": {}, "scenes": scenes, "rubric": rubric,
                                           "include_images": True})
    assert (cache_lookups(uncached, "miss"), cache_lookups(uncached, "hit")) == before
    assert off.status_code == 200 and off.content == first.content
    assert off.json()["scenes"][0]["credit"] not in (0, 1)


def test_a_reference_that_does_not_render_is_a_failed_scene_either_way(api, uncached):
    body = {"submission": {}, "reference": BAD_GLSL, "scenes": [S], "rubric": [{"points": 4}]}
    cached, off = api.post("/v1/grade", json=body), uncached.post("/v1/grade", json=body)
    assert cached.status_code == off.status_code == 200, cached.text
    s = cached.json()["scenes"][0]
    assert s["status"] == "graded" and s["passed"] is False and s["error"]["type"] == "shader_compile_error"
    assert s["reason"].startswith("the reference could not be rendered: ") and s["points"] == 0 and s["credit"] == 0
    assert cached.json()["gradable"] is True and cached.json()["max_points"] == 4
    assert cached.content == off.content, (cached.content[150:400], off.content[150:400])


def test_a_scene_the_service_failed_on_is_not_gradable_and_worth_nothing_either_way(api):
    scenes = [S, {**S, "background": [0.3, 0.2, 0.1]}]
    rubric = [{"name": "kept", "points": 2}, {"name": "crashed", "points": 3}]
    r = api.post("/v1/grade", json={"submission": {}, "reference": {}, "scenes": scenes, "rubric": rubric},
                 headers={"X-Shadeplay-Test-Crash-Scenes": "1"})
    assert r.status_code == 200, r.text
    out = r.json()
    M.GradeResult.model_validate(out)
    kept, crashed = out["scenes"]
    assert crashed["status"] == "infrastructure_error" and crashed["name"] == "crashed"
    assert crashed["points"] is None and crashed["credit"] is None and crashed["max_points"] == 3
    assert kept["points"] == 2 and kept["credit"] == 1
    assert out["gradable"] is False and out["points"] == 2 and out["max_points"] == 2 and out["score"] == 1.0
    clean = grade(api, submission={}, scenes=scenes, rubric=rubric)
    assert clean["gradable"] is True and clean["points"] == clean["max_points"] == 5


def test_an_async_grade_answers_the_same_fields(api):
    body = {"submission": DULL, "reference": {}, "scenes": [S, NO_SPECULAR],
            "rubric": [{"name": "one", "points": 2, "zero_credit": 0.9}, {"name": "two"}], "include_images": True}
    sync = grade(api, **body)
    queued = api.post("/v1/grade", json={**body, "async": True})
    assert queued.status_code == 202, queued.text
    job = wait_for_job(api, queued.json()["url"])
    assert job["status"] == "done", job
    M.Job.model_validate(job)
    assert job["result"] == sync
    assert [s["name"] for s in sync["scenes"]] == ["one", "two"] and 0 < sync["scenes"][0]["credit"] < 1


def test_a_pair_with_a_png_reference_is_costed_and_checked_as_its_submission():
    """The pool's users of a pair's scenes (fair-share cost, compiler-crash memory) see only
    the submission once the reference comes as PNG bytes: its render was a job of its own."""
    from server.admission import Speed, job_estimate_s, render_cost
    from server.protocol import GradePair
    from server.scene.parse import parse_scene
    from server.worker.compiler_crash import job_sources

    sub = parse_scene({**S, **BAD_GLSL})
    pair = GradePair({"png": b"\x89PNG"}, sub, "flip", 0.01, 2)
    assert pair.scenes() == (sub,) and job_sources(pair) == {"fragment": BAD_GLSL["shader"]["fragment"]}
    assert job_estimate_s(pair, Speed()) > render_cost(sub).ms / 1e3  # its render and the comparison
    assert GradePair({"png": b"\x89PNG"}, None, "flip", 0.01, 2).scenes() == ()
    assert job_estimate_s(GradePair({"png": b"\x89PNG"}, None, "flip", 0.01, 2), Speed()) == 0


def test_the_queue_workers_grader_has_no_cache_and_scores_the_rubric_alike():
    """PngPairs (the Redis path's grader) has no reference_png: each pair renders its
    reference, and the rubric's points come out as on the render processes."""
    import asyncio

    from server.encode import encode_png
    from server.quality.grading import grade as grade_request
    from server.quality.requests import GradeRequest, parse
    from server.render.grading import PngPairs

    async def render(scene) -> bytes:  # a flat image whose level is the shininess
        return encode_png(np.full((scene.height, scene.width, 3), int(scene.material.shininess), np.uint8))

    body = {"submission": {"material": {"shininess": 40}}, "reference": {"material": {"shininess": 32}},
            "scenes": [S, S], "rubric": [{"points": 2, "metric": "max_abs", "zero_credit": 12}, {"metric": "max_abs"}],
            "include_images": True}
    req = parse(GradeRequest, body, Settings()).request()
    out = asyncio.run(grade_request(req, PngPairs(render, None), Settings(), None))
    one, two = out["scenes"]
    assert one["max_abs"] == two["max_abs"] == 8 and one["threshold"] == two["threshold"] == 4.0
    assert one["credit"] == (12 - 8) / (12 - 4) and one["points"] == 1.0 and two["points"] == 0
    assert out["points"] == 1.0 and out["max_points"] == 3 and out["score"] == 1 / 3
    assert pixels(one["images"]["reference"])[0, 0, 0] == 32 and pixels(one["images"]["submission"])[0, 0, 0] == 40


def test_a_16_bit_reference_is_rendered_with_its_pair(api, uncached):
    """A 16-bit PNG is not the render's 8-bit pixels: such a reference skips the cache, and
    its grade is the uncached one."""
    scene = {**S, "quality": {"precision": "rgba16f", "png_bits": 16}, "background": [0.4, 0.5, 0.6]}
    body = {"submission": DULL, "reference": {}, "scenes": [scene], "include_images": True}
    misses = cache_lookups(api, "miss")
    cached = api.post("/v1/grade", json=body)
    assert cached.status_code == 200 and cache_lookups(api, "miss") == misses
    assert cached.content == uncached.post("/v1/grade", json=body).content


def test_an_uploaded_reference_image_comes_back_as_uploaded(api):
    scene = {**S, "background": [0.6, 0.5, 0.4]}
    png = api.post("/v1/render", json=scene).content
    image_id = api.post("/v1/assets", files={"file": ("ref.png", png)}).json()["id"]
    s = grade(api, submission=DULL, reference={"image": image_id}, scenes=[scene], include_images=True)["scenes"][0]
    assert np.array_equal(pixels(s["images"]["reference"]), decode_png(png)) and s["flip"] > 0
    assert np.array_equal(pixels(s["images"]["submission"]), decode_png(api.post("/v1/render", json={**scene, **DULL}).content))
