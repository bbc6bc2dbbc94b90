"""The request bodies of the JSON routes, as pydantic models: they parse each body, and
/openapi.json documents them.

A route reads its body with the byte limit enforced while reading (server/api/body.py)
and hands the decoded JSON to :func:`parse`, which validates it against the route's model
with this deployment's limits (server.config.Settings) and the asset library in the
validation context, as the scene's own model takes its limits (server/scene/parse.py).
Every rejection is a 422 ``validation_error`` naming the field (``loc``) with a message a
student can act on.  A scene inside a body is parsed by the contract's own parser
(:func:`server.scene.parse.parse_scene`) with the field as its ``loc``: where the route
renders it (compare, bake), when the body is parsed; where each scene stands alone (a
batch's, a grade's), when that scene is rendered, so that its error is its own.  A check
whose ``loc`` is deeper than one field, or spans fields, raises the project error with
that ``loc`` (pydantic gives a model's own check no field).

What JSON Schema cannot say (width × height within SHADEPLAY_MAX_PIXELS, the size of a
knob sweep's product) is in the descriptions; the limits a deployment configures are
written into the document when it is built (server/api/openapi.py).
"""

from __future__ import annotations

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
from pydantic.json_schema import SkipJsonSchema
from pydantic_core import PydanticCustomError

from server.api.models import Metric, absent
from server.config import Settings
from server.errors import ShadeplayError, invalid, is_int
from server.quality.grading import DEFAULT_THRESHOLDS, MAX_SCENES
from server.quality.tradeoff import (
    KNOBS,
    MAX_POINTS,
    MAX_REPEATS,
    MAX_SWEEP_BAKE,
    MAX_SWEEP_SAMPLES,
)
from server.quality.tradeoff import MAX_PIXELS as MAX_SWEEP_PIXELS
from server.quality.tradeoff import check_request as plan_sweep
from server.scene.baked import DEFAULT_BAKE_SIDE, MAX_BAKE_SIDE, MIN_BAKE_SIDE
from server.scene.parse import parse_scene
from server.scene.schema import Int, Quality, Scene

REF = "#/components/schemas/{model}"
B = TypeVar("B", bound="Body")


class Body(BaseModel):
    """Every request body refuses fields it does not know (a 422 naming the field)."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True)
    # What a body that is no JSON object is told.
    NOT_AN_OBJECT: ClassVar[str] = "the request body is a JSON object"


def _context(info: ValidationInfo) -> tuple[Settings | None, Any]:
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
            known = KNOBS if loc[:1] == ["knobs"] and len(loc) == 2 else [f.alias or n for n, f in model.model_fields.items()]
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


Tolerance = Annotated[Int, Field(ge=0, le=255, description="8-bit levels a pixel may differ by and still count as equal")]


def _scene_fields(value: Any) -> dict:
    if not isinstance(value, dict):
        raise PydanticCustomError("dict_type", "an object of scene fields")
    return value


def _scene(value: Any, info: ValidationInfo) -> Scene:
    limits, assets = _context(info)
    return parse_scene(value, limits, prefix=(info.field_name,), assets=assets)


def _finite_number(value: Any) -> float:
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


# Scene fields kept as sent: laid over other scenes (a grade's), or parsed one by one so that
# each scene's error is its own (a batch's).  Documented as the contract's Scene.
SceneFields = Annotated[dict[str, Any], PlainValidator(_scene_fields, json_schema_input_type=Scene)]
AnyScene = Annotated[Any, PlainValidator(lambda value: value, json_schema_input_type=Scene)]
# A scene parsed by the contract's parser when the body is, its loc under the field's name.
ParsedScene = Annotated[Scene, PlainValidator(_scene, json_schema_input_type=Scene)]
# None only as the field's default (a threshold left out): a null sent is no number.
FiniteNumber = Annotated[float | None, PlainValidator(_finite_number, json_schema_input_type=float)]


def _over_limit(count: int, noun: str, limit: int, setting: str) -> PydanticCustomError:
    return PydanticCustomError("too_long", f"{count} {noun} is over the limit of {limit} ({setting})")


# --- grading -----------------------------------------------------------------------


class ReferenceImage(Body):
    image: str = Field(description="an uploaded image asset's id, the reference for every scene")


class ReferenceImages(Body):
    images: list[str] = Field(description="one uploaded image asset's id per scene, in order")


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

    @field_validator("scenes")
    @classmethod
    def _scenes_within_limit(cls, scenes: list, info: ValidationInfo) -> list:
        limits, _ = _context(info)
        top = limits.max_grade_scenes if limits is not None else MAX_SCENES
        if len(scenes) > top:
            raise _over_limit(len(scenes), "scenes", top, "SHADEPLAY_MAX_GRADE_SCENES")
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

    def request(self) -> dict:
        """What grade(), admission and the job backends take: the threshold filled in by the metric."""
        threshold = float(DEFAULT_THRESHOLDS[self.metric]) if self.threshold is None else self.threshold
        return {"submission": self.submission, "reference": self.reference, "scenes": self.scenes, "metric": self.metric,
                "threshold": threshold, "tolerance": self.tolerance, "async": self.async_}


class CompareRequest(Body):
    """Two scenes of the same width and height, rendered and compared."""

    NOT_AN_OBJECT = 'a comparison is {"a": scene, "b": scene, "tolerance": levels}'

    a: ParsedScene
    b: ParsedScene = Field(description="the same width and height as a")
    tolerance: Tolerance = 2

    @model_validator(mode="after")
    def _same_size(self) -> CompareRequest:
        if (self.a.width, self.a.height) != (self.b.width, self.b.height):
            raise invalid(["b", "width"], "both scenes need the same width and height")
        return self


# --- render ------------------------------------------------------------------------


class BatchRequest(Body):
    NOT_AN_OBJECT = 'a batch is {"scenes": [scene, ...]}'

    scenes: list[AnyScene] = Field(min_length=1, json_schema_extra={"maxItems": 64},
                                   description="rendered one by one: a scene's error goes to the manifest (at most SHADEPLAY_MAX_BATCH)")

    @field_validator("scenes")
    @classmethod
    def _scenes_within_limit(cls, scenes: list, info: ValidationInfo) -> list:
        limits, _ = _context(info)
        if limits is not None and len(scenes) > limits.max_batch:
            raise _over_limit(len(scenes), "scenes", limits.max_batch, "SHADEPLAY_MAX_BATCH")
        return scenes


class BakeRequest(Body):
    NOT_AN_OBJECT = 'a bake request is a JSON object {"scene": {...}, "size": N}'

    scene: ParsedScene = Field(description="a static scene whose mesh has UVs (docs/bake.md)")
    size: Int = Field(DEFAULT_BAKE_SIDE, validate_default=True,
                      json_schema_extra={"minimum": MIN_BAKE_SIDE, "maximum": MAX_BAKE_SIDE},
                      description="the map's side in texels (at most SHADEPLAY_MAX_TEXTURE_SIDE)")

    @field_validator("size")
    @classmethod
    def _side_within_limit(cls, size: int, info: ValidationInfo) -> int:
        limits, _ = _context(info)
        top = min(MAX_BAKE_SIDE, limits.max_texture_side) if limits is not None else MAX_BAKE_SIDE
        if not MIN_BAKE_SIDE <= size <= top:
            kind = "greater_than_equal" if size < MIN_BAKE_SIDE else "less_than_equal"
            raise PydanticCustomError(kind, f"an integer from {MIN_BAKE_SIDE} to {top} (texels per side)")
        return size


class AssetUpload(BaseModel):
    """A multipart form: one file, or the six faces of a cubemap."""

    kind: Literal["mesh", "image", "cubemap"] | SkipJsonSchema[None] = absent(
        "inferred from the file name, or cubemap when six faces come")
    file: bytes | SkipJsonSchema[None] = absent(
        "a mesh (.obj, .ply, .stl, .glb), an image (.png, .jpg) or a horizontal-cross cubemap; its file name's "
        "extension tells which")
    px: bytes | SkipJsonSchema[None] = absent("cube face +X (send all six faces, or file)")
    nx: bytes | SkipJsonSchema[None] = absent("cube face -X")
    py: bytes | SkipJsonSchema[None] = absent("cube face +Y")
    ny: bytes | SkipJsonSchema[None] = absent("cube face -Y")
    pz: bytes | SkipJsonSchema[None] = absent("cube face +Z")
    nz: bytes | SkipJsonSchema[None] = absent("cube face -Z")


# --- quality -----------------------------------------------------------------------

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


assert set(Knobs.model_fields) == set(KNOBS), "a knob the sweep knows is missing from its model, or the other way"
Knobs.__doc__ = f"Knob -> the values to sweep; every combination is one point (at most {MAX_POINTS} in all)."

# The trade is measured against the analytic float64 sphere: a sphere, no shader, no maps,
# at most 256² pixels (each side at most 256 here: JSON Schema cannot bound the product),
# and the environment builtin:sky if any.  Only the sides are in the schema: client
# generators cannot merge a narrowed mesh or shader with the scene's (docs/api.md).
SWEEP_SIDE = int(MAX_SWEEP_PIXELS**0.5)
SWEEP_SCENE = {
    "description": f"a scene of a sphere, with no shader and no maps, of at most {MAX_SWEEP_PIXELS} pixels "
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


class TradeoffRequest(Body):
    """A sweep of a scene's quality knobs, each setting timed and measured (docs/tradeoff.md)."""

    NOT_AN_OBJECT = "a tradeoff request is a JSON object"

    scene: SceneFields = Field(description=SWEEP_SCENE["description"])  # documented as SWEEP_SCENE
    knobs: Knobs = absent("left out: msaa, supersample, tessellation, shading and precision "
                                                 "(msaa, tessellation and environment for a glossy environment)")
    repeats: Int = Field(3, ge=1, le=MAX_REPEATS, description="renders timed per point (the median is reported)")
    _plan: dict = PrivateAttr()

    @model_validator(mode="wrap")
    @classmethod
    def _planned(cls, data: Any, handler, info: ValidationInfo) -> TradeoffRequest:
        """The body's fields checked, then the sweep planned from the body as sent (the knobs in
        its order, which is the points'): the analytic sphere's conditions, the product of the
        knobs' values, and each point's scene."""
        if isinstance(data, dict) and "knobs" in data and data["knobs"] is None:
            data = {k: v for k, v in data.items() if k != "knobs"}  # knobs null: the default knobs
        body = handler(data)
        limits, assets = _context(info)
        return cls._planned_from(body, data, lambda d, prefix=(): parse_scene(d, limits, prefix=prefix, assets=assets))

    def _planned_from(self, data: dict, parse_point: Callable) -> TradeoffRequest:
        self._plan = plan_sweep(data, parse_point)
        return self

    @property
    def plan(self) -> dict:
        """The checked plan measure() runs: the scene, each point's settings and scene, repeats."""
        return self._plan


# Every JSON request body the document describes (server/api/openapi.py registers them).
JSON_BODIES = (GradeRequest, CompareRequest, BatchRequest, BakeRequest, TradeoffRequest)
# What the document says of a field where its model's own schema says less: (model, field) -> schema.
FIELD_SCHEMAS = {("TradeoffRequest", "scene"): SWEEP_SCENE}
