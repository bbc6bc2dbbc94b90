"""Grading's fast paths: identical images skip the metrics with the same answer, and a
grade renders each distinct pair once (a submission equal to its reference once)."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

from server.config import Settings
from server.encode import encode_png
from server.quality.grading import grade
from server.quality.metrics import compare, identical
from server.quality.requests import GradeRequest, parse
from server.render.grading import PngPairs


@pytest.mark.parametrize("shape", [(1, 1, 3), (2, 5, 3), (6, 6, 3), (40, 31, 3)])
def test_identical_is_compare_of_an_image_with_itself(shape):
    a = np.random.default_rng(3).integers(0, 256, shape, dtype=np.uint8)
    assert identical(a.shape) == compare(a, a)


class Counting:
    """A render function: scene -> PNG, counting renders by scene."""

    def __init__(self):
        self.calls: list[str] = []

    async def __call__(self, scene) -> bytes:
        self.calls.append(scene.lighting)
        level = {"blinn_phong": 120, "phong": 121}.get(scene.lighting, 60)
        return encode_png(np.full((scene.height, scene.width, 3), level, np.uint8))


def checked(body: dict) -> dict:
    """The grade request as the route and the job backends take it."""
    return parse(GradeRequest, body, Settings()).request()


def run(body, render):
    return asyncio.run(grade(checked(body), PngPairs(render, None), Settings(), None))


def test_equal_submission_is_rendered_once_and_repeated_scenes_once():
    render = Counting()
    scenes = [{"width": 16, "height": 16}] * 3 + [{"width": 16, "height": 16, "lighting": "phong"}]
    out = run({"submission": {}, "reference": {}, "scenes": scenes}, render)
    assert [s["index"] for s in out["scenes"]] == [0, 1, 2, 3]
    assert len(render.calls) == 2  # one render per distinct scene; the submission is the reference
    assert out["passed"] and all(s["flip"] == 0 and s["psnr"] == 100 for s in out["scenes"])


def test_repeated_pairs_are_graded_once_and_answered_alike():
    render = Counting()
    scenes = [{"width": 8, "height": 8}] * 4
    out = run({"submission": {"lighting": "phong"}, "reference": {"lighting": "blinn_phong"}, "scenes": scenes}, render)
    assert sorted(render.calls) == ["blinn_phong", "phong"]
    first = {k: v for k, v in out["scenes"][0].items() if k not in ("index", "name")}
    assert all({k: v for k, v in s.items() if k not in ("index", "name")} == first for s in out["scenes"])
    assert out["scenes"][0]["max_abs"] == 1


@pytest.mark.parametrize("reference, loc", [
    ({"image": 5}, ["reference", "image"]),
    ({"image": {"id": "x"}}, ["reference", "image"]),
    ({"images": ["sha256:ab", 7]}, ["reference", "images", 1]),
])
def test_a_reference_image_id_that_is_no_string_is_refused_by_field(reference, loc):
    """Once a 500 (the asset lookup of a number): the request's check names the field."""
    from server.errors import ShadeplayError

    scenes = [{}] * len(reference.get("images", [None]))
    with pytest.raises(ShadeplayError) as e:
        checked({"submission": {}, "reference": reference, "scenes": scenes})
    assert e.value.status == 422 and e.value.loc == loc and "a string" in str(e.value)


class Failing(Counting):
    """A render function whose renders of some lighting models fail as the pool fails them:
    RenderFailed (the process died, ``attempts`` tries) or render_timeout (the scene's cost)."""

    def __init__(self, crash=(), timeout=()):
        super().__init__()
        self.crash, self.timeout = set(crash), set(timeout)

    async def __call__(self, scene) -> bytes:
        from server.errors import RenderFailed, ShadeplayError

        if scene.lighting in self.crash:
            exc = RenderFailed("the render process died while rendering; it has been replaced")
            exc.attempts = 3
            raise exc
        if scene.lighting in self.timeout:
            raise ShadeplayError("render_timeout", "the render took longer than the limit of 10 s", status=504)
        return await super().__call__(scene)


SCENES = [{"width": 8, "height": 8, "lighting": name} for name in ("blinn_phong", "phong", "lambert", "ggx")]


def test_a_crashed_pair_is_not_graded_and_the_score_is_over_the_graded():
    out = run({"submission": {}, "reference": {}, "scenes": SCENES}, Failing(crash={"phong"}, timeout={"lambert"}))
    by = {s["index"]: s for s in out["scenes"]}
    assert by[1]["status"] == "infrastructure_error" and by[1]["passed"] is None and by[1]["attempts"] == 3
    assert by[1]["error"]["type"] == "render_failed" and "flip" not in by[1]
    # A timeout is the scene's own cost: graded, failed.
    assert by[2]["status"] == "graded" and by[2]["passed"] is False and by[2]["error"]["type"] == "render_timeout"
    assert by[0]["passed"] is True and by[0]["attempts"] == 1
    assert out["graded"] == 3 and out["not_graded"] == 1
    assert out["score"] == 2 / 3 and out["passed"] is False


def test_passed_is_null_when_every_graded_scene_passed_but_one_was_not_graded():
    out = run({"submission": {}, "reference": {}, "scenes": SCENES[:2]}, Failing(crash={"phong"}))
    assert out["score"] == 1.0 and out["passed"] is None and out["not_graded"] == 1


def test_a_grade_with_no_graded_scene_raises_instead_of_scoring_0():
    from server.quality.grading import NothingGraded

    with pytest.raises(NothingGraded) as e:
        run({"submission": {}, "reference": {}, "scenes": SCENES[:2]}, Failing(crash={"blinn_phong", "phong"}))
    assert "no scene could be graded" in str(e.value)


@pytest.mark.parametrize("value", [float("inf"), float("-inf"), float("nan"), 10**400, True, "0.1", None])
def test_a_threshold_is_a_finite_number(value):
    from server.errors import ShadeplayError

    with pytest.raises(ShadeplayError) as e:
        checked({"submission": {}, "reference": {}, "threshold": value})
    assert e.value.loc == ["threshold"]
    assert checked({"submission": {}, "reference": {}, "threshold": 10**300})["threshold"] == 1e300
