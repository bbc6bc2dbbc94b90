"""The request models parse the JSON bodies (server/api/requests.py): each bad field is
refused with its loc and a message that says what is wanted, a configured limit with its
value and its setting; what they accept is what the routes run."""

from __future__ import annotations

import pytest

from server.api import requests as R
from server.config import Settings
from server.errors import ShadeplayError

# Limits below the defaults, so that a model reading the defaults instead would pass.
LIMITS = Settings(max_grade_scenes=3, max_batch=2, max_texture_side=64, max_width=256, max_height=256)
S = {"width": 16, "height": 16}
G = {"submission": {}, "reference": {}}

REFUSED = [
    # (model, body, loc, words the message has)
    (R.GradeRequest, {"reference": {}}, ["submission"], "required"),
    (R.GradeRequest, {**G, "extra": 1}, ["extra"], "unknown field; the fields are async, include_images, metric, reference"),
    (R.GradeRequest, {**G, "submission": []}, ["submission"], "an object of scene fields"),
    (R.GradeRequest, {**G, "reference": "phong"}, ["reference"], "an object of scene fields"),
    (R.GradeRequest, {**G, "scenes": []}, ["scenes"], "at least 1 item"),
    (R.GradeRequest, {**G, "scenes": [{}] * 4}, ["scenes"], "4 scenes is over the limit of 3 (SHADEPLAY_MAX_GRADE_SCENES)"),
    (R.GradeRequest, {**G, "scenes": [{}, 5]}, ["scenes", 1], "an object of scene fields"),
    (R.GradeRequest, {**G, "metric": "mse"}, ["metric"], "'flip', 'psnr', 'max_abs' or 'ssim'"),
    (R.GradeRequest, {**G, "threshold": "high"}, ["threshold"], "a number"),
    (R.GradeRequest, {**G, "threshold": True}, ["threshold"], "a number"),
    (R.GradeRequest, {**G, "threshold": None}, ["threshold"], "a number"),
    (R.GradeRequest, {**G, "threshold": float("inf")}, ["threshold"], "a finite number"),
    (R.GradeRequest, {**G, "threshold": float("nan")}, ["threshold"], "a finite number"),
    (R.GradeRequest, {**G, "threshold": 10**400}, ["threshold"], "a finite number"),
    (R.GradeRequest, {**G, "tolerance": 256}, ["tolerance"], "less than or equal to 255"),
    (R.GradeRequest, {**G, "tolerance": -1}, ["tolerance"], "greater than or equal to 0"),
    (R.GradeRequest, {**G, "tolerance": 1.5}, ["tolerance"], "integer"),
    (R.GradeRequest, {**G, "tolerance": True}, ["tolerance"], "integer"),
    (R.GradeRequest, {**G, "async": "yes"}, ["async"], "boolean"),
    (R.GradeRequest, {**G, "async": 1}, ["async"], "boolean"),
    (R.GradeRequest, {**G, "reference": {"images": ["a"]}, "scenes": [{}, {}]}, ["reference", "images"], "one reference image id per scene"),
    (R.GradeRequest, {**G, "reference": {"images": "a"}}, ["reference", "images"], "one reference image id per scene"),
    (R.GradeRequest, {**G, "reference": {"image": 5}}, ["reference", "image"], "asset's id (a string)"),
    (R.GradeRequest, {**G, "reference": {"images": [[None, None]]}}, ["reference", "images", 0], "asset's id (a string)"),
    (R.CompareRequest, {"a": S}, ["b"], "required"),
    (R.CompareRequest, {"a": S, "b": S, "c": S}, ["c"], "unknown field; the fields are a, b, tolerance"),
    (R.CompareRequest, {"a": S, "b": S, "tolerance": 10**400}, ["tolerance"], "less than or equal to 255"),
    (R.CompareRequest, {"a": {"width": 0}, "b": S}, ["a", "width"], "greater than or equal to 1"),
    (R.CompareRequest, {"a": S, "b": {"width": 257, "height": 16}}, ["b", "width"], "over the limit of 256"),
    (R.CompareRequest, {"a": S, "b": {"width": 32, "height": 16}}, ["b", "width"], "the same width and height"),
    (R.BatchRequest, {"scenes": []}, ["scenes"], "at least 1 item"),
    (R.BatchRequest, {"scenes": [S] * 3}, ["scenes"], "3 scenes is over the limit of 2 (SHADEPLAY_MAX_BATCH)"),
    (R.BatchRequest, {"scenes": {}}, ["scenes"], "list"),
    (R.BatchRequest, {"scene": [S]}, ["scenes"], "required"),
    (R.BatchRequest, {"scenes": [S], "zip": True}, ["zip"], "unknown field; the fields are scenes"),
    (R.BakeRequest, {"scene": S, "size": 8}, ["size"], "an integer from 16 to 64 (texels per side)"),
    (R.BakeRequest, {"scene": S, "size": 128}, ["size"], "an integer from 16 to 64"),
    # The default side (1024) is over this deployment's texture limit: the size must be given.
    (R.BakeRequest, {"scene": S}, ["size"], "an integer from 16 to 64"),
    (R.BakeRequest, {"scene": S, "size": "big"}, ["size"], "integer"),
    (R.BakeRequest, {"scene": S, "size": 32.0}, ["size"], "integer"),
    (R.BakeRequest, {"size": 32}, ["scene"], "required"),
    (R.BakeRequest, {"scene": {"width": 0}, "size": 32}, ["scene", "width"], "greater than or equal to 1"),
    (R.BakeRequest, {"scene": S, "size": 32, "colour": 1}, ["colour"], "unknown field; the fields are scene, size"),
    (R.TradeoffRequest, {"knobs": {"msaa": [0]}}, ["scene"], "required"),
    (R.TradeoffRequest, {"scene": S, "knobs": {"gamma": [1]}}, ["knobs", "gamma"], "unknown field; the fields are bake, environment"),
    (R.TradeoffRequest, {"scene": S, "knobs": 5}, ["knobs"], "a JSON object"),
    (R.TradeoffRequest, {"scene": S, "knobs": {"msaa": []}}, ["knobs", "msaa"], "at least 1 item"),
    (R.TradeoffRequest, {"scene": S, "knobs": {"msaa": None}}, ["knobs", "msaa"], "list"),
    (R.TradeoffRequest, {"scene": S, "knobs": {"msaa": [0] * 17}}, ["knobs", "msaa"], "at most 16 items"),
    (R.TradeoffRequest, {"scene": S, "knobs": {"msaa": [3]}}, ["knobs", "msaa", 0], "0, 2, 4 or 8"),
    (R.TradeoffRequest, {"scene": S, "knobs": {"tessellation": [9]}}, ["knobs", "tessellation", 0], "less than or equal to 7"),
    (R.TradeoffRequest, {"scene": S, "knobs": {"environment": [4096]}}, ["knobs", "environment"], "a sample count from 1 to 256"),
    (R.TradeoffRequest, {"scene": S, "knobs": {"environment": []}}, ["knobs", "environment"], "a list of 1 to 16 values"),
    (R.TradeoffRequest, {"scene": S, "knobs": {"bake": [8]}}, ["knobs", "bake"], "a map side from 16 to 1024"),
    (R.TradeoffRequest, {"scene": S, "knobs": {"bake": [True]}}, ["knobs", "bake"], "0 (live lighting)"),
    (R.TradeoffRequest, {"scene": S, "repeats": 10}, ["repeats"], "less than or equal to 9"),
    (R.TradeoffRequest, {"scene": S, "repeats": 0}, ["repeats"], "greater than or equal to 1"),
    (R.TradeoffRequest, {"scene": {**S, "mesh": {"primitive": "cube"}}}, ["scene", "mesh"], "analytic float64 sphere"),
    (R.TradeoffRequest, {"scene": {"width": 256, "height": 257}}, ["scene", "height"], "over the limit of 256"),
    (R.TradeoffRequest, {"scene": S, "knobs": {"msaa": [0, 2, 4, 8], "tessellation": list(range(8)),
                                               "shading": ["flat", "phong"], "precision": ["rgba8", "rgba32f"]}},
     ["knobs"], "the knobs make 128 settings, over the limit of 96"),
    # What the float64 reference cannot measure, and a point that is no scene.
    (R.TradeoffRequest, {"scene": {**S, "shader": {"fragment": "void main() {}"}}}, ["scene", "mesh"], "a sphere mesh and no shader"),
    (R.TradeoffRequest, {"scene": {**S, "material": {"diffuse_map": "builtin:checker"}}}, ["scene", "material"], "leave the maps out"),
    (R.TradeoffRequest, {"scene": {**S, "material": {"bump_map": {"texture": "builtin:checker"}}}}, ["scene", "material"], "leave the maps out"),
    (R.TradeoffRequest, {"scene": {**S, "environment": {"cubemap": "builtin:studio"}}}, ["scene", "environment", "cubemap"],
     "builtin:sky only"),
    (R.TradeoffRequest, {"scene": {**S, "quality": {"precision": "rgba32f", "png_bits": 16}}, "knobs": {"precision": ["rgba32f", "rgba8"]}},
     ["knobs"], "the setting {'precision': 'rgba8'} gives an invalid scene: knobs.quality.png_bits"),
]


def refusal(model, body, settings=LIMITS) -> dict:
    with pytest.raises(ShadeplayError) as caught:
        R.parse(model, body, settings)
    err = caught.value
    assert err.status == 422 and err.type == "validation_error"
    return err.to_dict()


@pytest.mark.parametrize("model, body, loc, says", REFUSED,
                         ids=[f"{m.__name__} {'.'.join(map(str, loc)) or '-'} {i}" for i, (m, _, loc, _) in enumerate(REFUSED)])
def test_each_bad_field_is_refused_with_its_loc_and_limit(model, body, loc, says):
    err = refusal(model, body)
    assert err["loc"] == loc, err
    assert says in err["message"], err["message"]
    assert err["message"].startswith(".".join(map(str, loc)) + ": ")  # the field leads the message
    for item in err.get("errors", []):  # pydantic's errors, each the project's shape
        assert set(item) == {"loc", "message", "type"} and "Value error" not in item["message"]


@pytest.mark.parametrize("model", R.JSON_BODIES, ids=lambda m: m.__name__)
def test_a_body_that_is_no_object_is_refused_as_a_whole(model):
    for body in ([S], "scene", None, 3):
        err = refusal(model, body)
        assert err["loc"] == [] and ("JSON object" in err["message"] or " is {" in err["message"]), err


def test_every_error_of_a_body_is_listed():
    err = refusal(R.GradeRequest, {"reference": {}, "metric": "mse", "tolerance": 300})
    assert [e["loc"] for e in err["errors"]] == [["submission"], ["metric"], ["tolerance"]]
    assert err["message"].endswith("(and 2 more)")


def test_the_limits_come_from_the_settings_given():
    """The same bodies pass under the default limits: the models read the context's."""
    for model, body in ((R.GradeRequest, {**G, "scenes": [{}] * 4}), (R.BatchRequest, {"scenes": [S] * 3}),
                        (R.BakeRequest, {"scene": S, "size": 128}), (R.CompareRequest, {"a": {"width": 257, "height": 16},
                                                                                       "b": {"width": 257, "height": 16}})):
        R.parse(model, body, Settings())
    assert "limit of 32" in refusal(R.GradeRequest, {**G, "scenes": [{}] * 33}, Settings())["message"]
    # Under the default sides, the sweep's own bound on the product bites.
    err = refusal(R.TradeoffRequest, {"scene": {"width": 512, "height": 256}}, Settings())
    assert err["loc"] == ["scene", "width"] and "at most 65536 pixels" in err["message"]


def test_a_grade_request_is_what_grade_takes():
    req = R.parse(R.GradeRequest, {**G, "metric": "max_abs", "async": True}, LIMITS).request()
    assert req == {"submission": {}, "reference": {}, "scenes": [{}], "metric": "max_abs", "threshold": 4.0,
                   "tolerance": 2, "async": True}
    assert isinstance(req["threshold"], float)  # the answer says 4.0, as it always has
    given = R.parse(R.GradeRequest, {**G, "threshold": 10**300, "tolerance": 0}, LIMITS).request()
    assert given["threshold"] == 1e300 and given["tolerance"] == 0 and given["metric"] == "flip"
    # A reference image's id that is empty is left to the scene's own error (as before).
    R.parse(R.GradeRequest, {**G, "reference": {"images": ["", "x"]}, "scenes": [{}, {}]}, LIMITS)


def test_scenes_are_parsed_where_the_route_renders_them_and_kept_where_each_stands_alone():
    compared = R.parse(R.CompareRequest, {"a": S, "b": {**S, "material": {"preset": "gold"}}}, LIMITS)
    assert compared.b.material.preset is None and compared.b.material.specular != (0.5, 0.5, 0.5)  # canonical
    baked = R.parse(R.BakeRequest, {"scene": S, "size": 64}, LIMITS)
    assert baked.scene.width == 16 and baked.size == 64
    # A batch's scenes and a grade's are the objects sent: each is parsed (and fails) alone.
    batch = R.parse(R.BatchRequest, {"scenes": [{"width": -1}, 7]}, LIMITS)
    assert batch.scenes == [{"width": -1}, 7]
    # A scene that is no object, where it is parsed with the body: the scene parser's words.
    assert refusal(R.CompareRequest, {"a": S, "b": 5})["loc"] == ["b"]
    grade = R.parse(R.GradeRequest, {**G, "scenes": [{"width": -1}]}, LIMITS)
    assert grade.scenes == [{"width": -1}]


def test_a_sweep_is_planned_in_the_knobs_order():
    plan = R.parse(R.TradeoffRequest, {"scene": S, "knobs": {"shading": ["phong"], "msaa": [0, 4]}, "repeats": 1},
                   LIMITS).plan
    assert [p["settings"] for p in plan["points"]] == [{"shading": "phong", "msaa": 0}, {"shading": "phong", "msaa": 4}]
    assert plan["scene"] == S and plan["repeats"] == 1
    # Knobs left out or null: the default sweep.
    default = R.parse(R.TradeoffRequest, {"scene": S}, LIMITS).plan
    assert len(default["points"]) == 2 * 2 * 3 * 3 * 2
    assert R.parse(R.TradeoffRequest, {"scene": S, "knobs": None}, LIMITS).plan["points"] == default["points"]
    # A glossy environment's default sweep: its methods, at fewer other settings.
    glossy = {**S, "environment": {"cubemap": "builtin:sky", "reflect": {"roughness": 0.5}}}
    points = R.parse(R.TradeoffRequest, {"scene": glossy}, LIMITS).plan["points"]
    assert len(points) == 2 * 2 * 4 and list(points[0]["settings"]) == ["msaa", "tessellation", "environment"]
    # Each value as sent: msaa 4.0 is a point's setting as written.
    sent = R.parse(R.TradeoffRequest, {"scene": S, "knobs": {"msaa": [4.0]}}, LIMITS).plan["points"]
    assert [p["settings"] for p in sent] == [{"msaa": 4.0}] and isinstance(sent[0]["settings"]["msaa"], float)
