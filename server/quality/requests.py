"""The request bodies of grading and the trade-off, as pydantic models, and how a body is
parsed against a model: what the routes, the job backends and the command line share.

:func:`parse` validates a decoded JSON body against a model with this deployment's limits
(server.config.Settings) and the asset library in the validation context, as the scene's
own model takes its limits (server/scene/parse.py).  Every rejection is a 422
``validation_error`` naming the field (``loc``) with a message a student can act on.  A
check whose ``loc`` is deeper than one field, or spans fields, raises the project error
with that ``loc`` (pydantic gives a model's own check no field).

A grade's scenes are kept as sent and parsed one by one when each is graded, so that a
scene's error is its own (server/quality/grading.py: grade).  A trade-off's scene and each
of its points are parsed with the body: the model checks that the sweep can be measured
against the analytic sphere and plans its points (server/quality/tradeoff.py).

Nothing here imports GL: both the web side and the render side parse with these models.
"""

from __future__ import annotations

import itertools
import math
import sys
from collections.abc import Callable
from typing import Annotated, Any, ClassVar, Literal, TypeVar, Union

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PlainValidator,
    PrivateAttr,
    TypeAdapter,
    ValidationError,
    ValidationInfo,
    WithJsonSchema,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from server.config import Settings
from server.errors import ShadeplayError, invalid, is_int
from server.quality.grading import DEFAULT_THRESHOLDS, MAX_SCENES
from server.quality.metrics import LOWER_IS_BETTER, Metric
from server.quality.tradeoff import (
    KNOBS,
    MAX_PIXELS,
    MAX_POINTS,
    MAX_REPEATS,
    MAX_SWEEP_BAKE,
    MAX_SWEEP_SAMPLES,
    apply,
    default_knobs,
)
from server.scene.baked import MIN_BAKE_SIDE
from server.scene.parse import parse_scene
from server.scene.schema import Int, Quality, Scene

REF = "#/components/schemas/{model}"
B = TypeVar("B", bound="Body")


class Body(BaseModel):
    """Every request body refuses fields it does not know (a 422 naming the field)."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True)
    # What a body that is no JSON object is told.
    NOT_AN_OBJECT: ClassVar[str] = "the request body is a JSON object"


def context_of(info: ValidationInfo) -> tuple[Settings | None, Any]:
    """The validation context's limits (Settings) and asset library; None without them."""
    context = info.context or {}
    return context.get("limits"), context.get("assets")


def parse(model: type[B], data: Any, settings: Settings, assets=None) -> B:
    """A decoded JSON body as ``model``, validated with ``settings``' limits and, given the
    asset library, the assets it names; a ShadeplayError (422 naming the field) otherwise."""
    if not isinstance(data, dict):
        raise invalid([], model.NOT_AN_OBJECT)
    try:
        return model.model_validate(data, context={"limits": settings, "assets": assets})
    except ValidationError as exc:
        raise _rejection(exc, model) from None


def _rejection(exc: ValidationError, model: type[Body]) -> ShadeplayError:
    """pydantic's errors as the project's: each with its loc, the first one leading the message."""
    errors = []
    for e in exc.errors(include_url=False, include_context=False, include_input=False):
        loc, msg = list(e["loc"]), e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            known = (KNOBS if loc[:1] == ["knobs"] and len(loc) == 2
                     else list(RubricEntry.model_fields) if loc[:1] == ["rubric"] and len(loc) == 3
                     else [f.alias or n for n, f in model.model_fields.items()])
            msg = f"unknown field; the fields are {', '.join(sorted(known))}"
        elif e["type"] == "missing":
            msg = "required"
        elif e["type"] == "model_type":  # pydantic's names the model's class
            msg = "a JSON object"
        errors.append({"loc": loc, "message": msg, "type": e["type"]})
    first = errors[0]
    more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
    where = ".".join(str(p) for p in first["loc"])
    return ShadeplayError("validation_error", f"{where}: {first['message']}{more}", loc=first["loc"], errors=errors)


# --- what bodies are made of ------------------------------------------------------------


def _no_default(schema: dict) -> None:
    schema.pop("default", None)


def absent(description: str | None = None, **kwargs: Any) -> Any:
    """A field that is left out of the body where it does not apply (not sent as null)."""
    return Field(None, description=description, json_schema_extra=_no_default, **kwargs)


Tolerance = Annotated[Int, Field(ge=0, le=255, description="8-bit levels a pixel may differ by and still count as equal")]


def _scene_fields(value: Any) -> dict:
    if not isinstance(value, dict):
        raise PydanticCustomError("dict_type", "an object of scene fields")
    return value


def finite_number(value: Any) -> float:
    """A JSON number that is finite as a float: 1e400 parses as inf and 10**400 has no float,
    and either would make an answer JSON cannot carry."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PydanticCustomError("float_type", "a number")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise PydanticCustomError("finite_number", f"a finite number, within ±{sys.float_info.max:.4g} (a float's range)")
    return number


# Scene fields kept as sent (laid over other scenes, or parsed where the body says), documented
# as the contract's Scene.
SceneFields = Annotated[dict[str, Any], PlainValidator(_scene_fields, json_schema_input_type=Scene)]
# None only as the field's default (a threshold left out): a null sent is no number.
FiniteNumber = Annotated[float | None, PlainValidator(finite_number, json_schema_input_type=float)]


def over_limit(count: int, noun: str, limit: int, setting: str) -> PydanticCustomError:
    return PydanticCustomError("too_long", f"{count} {noun} is over the limit of {limit} ({setting})")


# --- grading -----------------------------------------------------------------------


class ReferenceImage(Body):
    image: str = Field(description="an uploaded image asset's id, the reference for every scene")


class ReferenceImages(Body):
    images: list[str] = Field(description="one uploaded image asset's id per scene, in order")


MAX_POINTS_PER_SCENE = 1e6


def scene_points(value: Any) -> float:
    """A scene's points: a finite number from 0 to 1e6 (any more is no grade book's)."""
    number = finite_number(value)
    if not 0 <= number <= MAX_POINTS_PER_SCENE:
        raise PydanticCustomError("points_range", f"points are a number from 0 to {MAX_POINTS_PER_SCENE:.0f}")
    return number


Points = Annotated[float, PlainValidator(scene_points, json_schema_input_type=float),
                   WithJsonSchema({"type": "number", "minimum": 0, "maximum": MAX_POINTS_PER_SCENE})]


class RubricEntry(Body):
    """One scene's place in the grade: its name and points, and what passing it means."""

    name: str = absent('shown with its grade; default "scene <index>"', min_length=1, max_length=200)
    points: Points = Field(1.0, description="the scene's points: earned in full when it passes")
    metric: Metric = absent("the metric that decides this scene; default: the request's")
    threshold: FiniteNumber = absent(
        "full credit at or past this; default: the request's threshold when this scene's metric is the "
        "request's, else that metric's default")
    zero_credit: FiniteNumber = absent(
        "partial credit: none at or past this value, linear between it and the threshold; on the failing side "
        "of the threshold (above it for flip and max_abs, below it for psnr and ssim); left out: no partial credit")


class GradeRequest(Body):
    """A submission graded against a reference over the instructor's scenes (docs/autograding.md)."""

    NOT_AN_OBJECT = "a grade request is a JSON object"

    submission: SceneFields = Field(description='scene fields laid over each scene (objects merged key by key), usually {"shader": {...}}')
    reference: Annotated[dict[str, Any], PlainValidator(_scene_fields, json_schema_input_type=Scene | ReferenceImage | ReferenceImages)] = Field(
        description='scene fields laid over each scene (a built-in variant such as {"lighting": "phong"}, or a '
                    'reference shader), or the reference images')
    scenes: list[SceneFields] = Field([{}], min_length=1, json_schema_extra={"maxItems": MAX_SCENES},
                                      description="the instructor's scenes (at most SHADEPLAY_MAX_GRADE_SCENES)")
    metric: Metric = Field("flip", description="the metric that decides pass or fail; every metric is reported")
    threshold: FiniteNumber = absent(
        "pass at or below (flip, max_abs) or at or above (psnr, ssim) this; default per metric: "
        "flip 0.01, psnr 50, max_abs 4, ssim 0.995")
    tolerance: Tolerance = 2
    async_: Annotated[bool, Field(strict=True)] = Field(False, alias="async", description="answer 202 with a job to poll instead of waiting")
    rubric: list[RubricEntry] = absent(
        "one entry per scene, in order: its name, points, metric, threshold and partial credit; left out: each "
        "scene 1 point, graded on the request's metric and threshold, no partial credit")
    # Left out of the schema's defaults (as the rubric): a generated client sends it only when set.
    include_images: Annotated[bool, Field(strict=True)] = absent(
        "true: each graded scene's answer carries images, the submission's and the reference's renders as PNG "
        "data URLs; default false")

    @field_validator("scenes")
    @classmethod
    def _scenes_within_limit(cls, scenes: list, info: ValidationInfo) -> list:
        limits, _ = context_of(info)
        top = limits.max_grade_scenes if limits is not None else MAX_SCENES
        if len(scenes) > top:
            raise over_limit(len(scenes), "scenes", top, "SHADEPLAY_MAX_GRADE_SCENES")
        return scenes

    @model_validator(mode="after")
    def _reference_images(self) -> GradeRequest:
        # Checks across fields, and deeper than one: the project's error names the place.
        ref = self.reference
        if "images" in ref and (not isinstance(ref["images"], list) or len(ref["images"]) != len(self.scenes)):
            raise invalid(["reference", "images"], "one reference image id per scene")
        # An id that is no string names no asset (the lookup would fail with a 500).
        if ref.get("image") and not isinstance(ref["image"], str):
            raise invalid(["reference", "image"], "an uploaded image asset's id (a string)")
        for i, image_id in enumerate(ref.get("images") or []):
            if image_id and not isinstance(image_id, str):
                raise invalid(["reference", "images", i], "an uploaded image asset's id (a string)")
        return self

    @model_validator(mode="after")
    def _one_rubric_entry_per_scene(self) -> GradeRequest:
        if self.rubric is None:
            return self
        if len(self.rubric) != len(self.scenes):
            n, m = len(self.rubric), len(self.scenes)
            raise invalid(["rubric"], f"one rubric entry per scene: {n} entr{'y' if n == 1 else 'ies'} for "
                                      f"{m} scene{'s' * (m != 1)}")
        for i, entry in enumerate(self._rubric()):
            zero = entry.get("zero_credit")
            if zero is None:
                continue
            above = LOWER_IS_BETTER[entry["metric"]]  # the failing side: above for flip and max_abs
            if (zero <= entry["threshold"]) if above else (zero >= entry["threshold"]):
                side = "above" if above else "below"
                raise invalid(["rubric", i, "zero_credit"],
                              f"zero_credit is where {entry['metric']} earns no credit, so it lies {side} the threshold "
                              f"{entry['threshold']:g} ({entry['metric']} passes at or {'below' if above else 'above'} "
                              f"it); got {zero:g}")
        return self

    def _threshold(self) -> float:
        return float(DEFAULT_THRESHOLDS[self.metric]) if self.threshold is None else self.threshold

    def _rubric(self) -> list[dict]:
        """The rubric with its defaults filled in: a scene's threshold is the request's when
        its metric is the request's (else that metric's default)."""
        out = []
        for i, e in enumerate(self.rubric or ()):
            metric = e.metric or self.metric
            threshold = e.threshold if e.threshold is not None else (
                self._threshold() if metric == self.metric else float(DEFAULT_THRESHOLDS[metric]))
            entry = {"name": e.name or f"scene {i}", "points": e.points, "metric": metric, "threshold": threshold}
            if e.zero_credit is not None:  # left out, not null: the job backends parse this dict again
                entry["zero_credit"] = e.zero_credit
            out.append(entry)
        return out

    def request(self) -> dict:
        """What grade(), admission and the job backends take: the threshold filled in by the
        metric, the rubric by its defaults.  A request without the new fields (rubric,
        include_images) gives the dict it always did."""
        req = {"submission": self.submission, "reference": self.reference, "scenes": self.scenes, "metric": self.metric,
               "threshold": self._threshold(), "tolerance": self.tolerance, "async": self.async_}
        if self.rubric is not None:
            req["rubric"] = self._rubric()
        if self.include_images:
            req["include_images"] = True
        return req


# --- the trade-off -------------------------------------------------------------------

KNOB_VALUES = 16  # values per knob


def _values(t: Any) -> Any:
    """A knob's values: 1 to 16 of them, each checked (its loc the value's)."""
    return Annotated[list[t], Field(min_length=1, max_length=KNOB_VALUES)]


def _checked_values(t: Any, ok: Callable[[Any], bool], says: str) -> Any:
    """A knob's values checked as a list, its loc the knob's, documented as 1 to 16 ``t``."""

    def check(values: Any) -> list:
        if not isinstance(values, list) or not 1 <= len(values) <= KNOB_VALUES:
            raise PydanticCustomError("list_type", f"a knob takes a list of 1 to {KNOB_VALUES} values")
        if not all(ok(v) for v in values):
            raise PydanticCustomError("value_error", says)
        return values

    return Annotated[list[Any], PlainValidator(check), WithJsonSchema(TypeAdapter(_values(t)).json_schema())]


def _knob() -> Any:
    """A knob left out is not swept (a null sent is no list of values)."""
    return absent()


# The values the scene's own fields take (a knob's value is written into its field).
Msaa = Scene.model_fields["msaa"].annotation
Shading = Scene.model_fields["shading"].annotation
Precision = Quality.model_fields["precision"].annotation
SweepSamples = Annotated[int, Field(ge=1, le=MAX_SWEEP_SAMPLES)]
SweepBake = Union[Literal[0], Annotated[int, Field(ge=MIN_BAKE_SIDE, le=MAX_SWEEP_BAKE)]]
EnvironmentValues = _checked_values(
    Literal["prefiltered"] | SweepSamples, lambda v: v == "prefiltered" or (is_int(v) and 1 <= v <= MAX_SWEEP_SAMPLES),
    f'environment values are "prefiltered" or a sample count from 1 to {MAX_SWEEP_SAMPLES}')
BakeValues = _checked_values(
    SweepBake, lambda v: is_int(v) and (v == 0 or MIN_BAKE_SIDE <= v <= MAX_SWEEP_BAKE),
    f"bake values are 0 (live lighting) or a map side from {MIN_BAKE_SIDE} to {MAX_SWEEP_BAKE}")


class Knobs(Body):
    """Knob -> the values to sweep; every combination is one point."""

    msaa: _values(Msaa) = _knob()
    supersample: _values(Annotated[Int, Field(ge=1, le=4)]) = _knob()
    tessellation: _values(Annotated[Int, Field(ge=0, le=7)]) = _knob()
    shading: _values(Shading) = _knob()
    precision: _values(Precision) = _knob()
    environment: EnvironmentValues = _knob()
    bake: BakeValues = _knob()
    _sent: dict[str, list] = PrivateAttr(default_factory=dict)

    @model_validator(mode="wrap")
    @classmethod
    def _as_sent(cls, data: Any, handler) -> Knobs:
        """The knobs checked, and kept as sent: in the body's order (which is the points'),
        each value as written (msaa 4.0 stays 4.0 in a point's settings)."""
        knobs = handler(data)
        if isinstance(data, dict):
            knobs._sent = dict(data)
        return knobs

    @property
    def swept(self) -> dict[str, list]:
        """Knob -> its values, in the order the body gave them."""
        return self._sent


assert set(Knobs.model_fields) == set(KNOBS), "a knob the sweep knows is missing from its model, or the other way"
Knobs.__doc__ = f"Knob -> the values to sweep; every combination is one point (at most {MAX_POINTS} in all)."

# The trade is measured against the analytic float64 sphere: a sphere, no shader, no maps,
# at most 256² pixels (each side at most 256 here: JSON Schema cannot bound the product),
# and the environment builtin:sky if any.  Only the sides are in the schema: client
# generators cannot merge a narrowed mesh or shader with the scene's (docs/api.md).
SWEEP_SIDE = int(MAX_PIXELS**0.5)
SWEEP_SCENE = {
    "description": f"a scene of a sphere, with no shader and no maps, of at most {MAX_PIXELS} pixels "
                   "(256²), its environment builtin:sky if it has one",
    "allOf": [
        {"$ref": REF.format(model="Scene")},
        {
            "type": "object",
            "required": ["width", "height"],
            "properties": {
                "width": {"type": "integer", "maximum": SWEEP_SIDE},
                "height": {"type": "integer", "maximum": SWEEP_SIDE},
            },
        },
    ],
}


def _parse_scene(data: dict, prefix: tuple, info: ValidationInfo) -> Scene:
    """A scene parsed by the contract's parser with the context's limits and assets."""
    limits, assets = context_of(info)
    return parse_scene(data, limits, prefix=prefix, assets=assets)


class TradeoffRequest(Body):
    """A sweep of a scene's quality knobs, each setting timed and measured (docs/tradeoff.md)."""

    NOT_AN_OBJECT = "a tradeoff request is a JSON object"

    scene: SceneFields = Field(description=SWEEP_SCENE["description"])  # documented as SWEEP_SCENE
    knobs: Knobs = absent("left out: msaa, supersample, tessellation, shading and precision "
                                                 "(msaa, tessellation and environment for a glossy environment)")
    repeats: Int = Field(3, ge=1, le=MAX_REPEATS, description="renders timed per point (the median is reported)")
    _scene: Scene = PrivateAttr()
    _points: list[dict] = PrivateAttr()

    @model_validator(mode="before")
    @classmethod
    def _null_knobs_are_the_default(cls, data: Any) -> Any:
        if isinstance(data, dict) and "knobs" in data and data["knobs"] is None:
            return {k: v for k, v in data.items() if k != "knobs"}
        return data

    # The checks below run once the fields are checked, in this order (pydantic runs "after"
    # validators as they are defined), each using what the one before found.

    @model_validator(mode="after")
    def _an_analytic_sphere(self, info: ValidationInfo) -> TradeoffRequest:
        """The scene, parsed with the context's limits, is one the float64 reference knows: a
        sphere of at most 256² pixels, no shader, no maps, its environment builtin:sky if any."""
        scene = _parse_scene(self.scene, ("scene",), info)
        if scene.width * scene.height > MAX_PIXELS:
            raise invalid(["scene", "width"], f"a sweep renders at most {MAX_PIXELS} pixels (256²); this scene has {scene.width * scene.height}")
        if getattr(scene.mesh, "primitive", None) != "sphere" or scene.shader is not None:
            raise invalid(["scene", "mesh"], "the trade is measured against the analytic float64 sphere: give a sphere mesh and no shader")
        if scene.material.diffuse_map or scene.material.normal_map or scene.material.bump_map:
            raise invalid(["scene", "material"], "textured scenes have no analytic reference here; leave the maps out")
        env = scene.environment
        if env is not None and env.cubemap != "builtin:sky":
            raise invalid(["scene", "environment", "cubemap"], "the reference knows the environment builtin:sky only (as a function)")
        self._scene = scene
        return self

    @model_validator(mode="after")
    def _points_within_limit(self) -> TradeoffRequest:
        count = math.prod(len(values) for values in self.swept.values())
        if count > MAX_POINTS:
            raise invalid(["knobs"], f"the knobs make {count} settings, over the limit of {MAX_POINTS}")
        return self

    @model_validator(mode="after")
    def _each_point_a_scene(self, info: ValidationInfo) -> TradeoffRequest:
        """Every combination of the knobs' values written into the scene is a valid scene."""
        knobs, points = self.swept, []
        for combo in itertools.product(*knobs.values()):
            settings = dict(zip(knobs.keys(), combo))
            patched = apply(self.scene, settings)
            try:
                _parse_scene(patched, ("knobs",), info)
            except ShadeplayError as exc:
                raise invalid(["knobs"], f"the setting {settings} gives an invalid scene: {exc.message}") from None
            points.append({"settings": settings, "scene": patched})
        self._points = points
        return self

    @property
    def swept(self) -> dict[str, list]:
        """Knob -> its values: the body's knobs in its order, or the default sweep for the scene."""
        return self.knobs.swept if self.knobs is not None else default_knobs(self._scene)

    @property
    def plan(self) -> dict:
        """The checked plan measure() runs: the scene, each point's settings and scene, repeats."""
        return {"scene": self.scene, "points": self._points, "repeats": self.repeats}
