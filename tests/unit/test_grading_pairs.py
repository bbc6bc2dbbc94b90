"""Grading's fast paths: identical images skip the metrics with the same answer, and a
grade renders each distinct pair once (a submission equal to its reference once)."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

from server.encode import encode_png
from server.quality.grading import check_request, grade
from server.quality.metrics import compare, identical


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


def run(body, render):
    from server.config import Settings

    return asyncio.run(grade(check_request(body), render, Settings(), None))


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
    first = {k: v for k, v in out["scenes"][0].items() if k != "index"}
    assert all({k: v for k, v in s.items() if k != "index"} == first for s in out["scenes"])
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
        check_request({"submission": {}, "reference": reference, "scenes": scenes})
    assert e.value.status == 422 and e.value.loc == loc and "a string" in str(e.value)
