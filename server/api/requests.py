"""The request bodies the routes read themselves, as pydantic models: what /openapi.json
documents for each request body.

The routes do not parse with these models: they read the body with the byte limit
enforced while reading (server/api/body.py) and check it by hand, for errors that name the
field (``loc``) and a message a student can act on, with the configured limits.  These
models describe exactly what that parsing accepts, as far as JSON Schema can say it: the
scenes in them are the contract's own model (server/scene/schema.py), and the limits that
a deployment configures are written into the document when it is built
(server/api/openapi.py).  What JSON Schema cannot say (width × height within
SHADEPLAY_MAX_PIXELS, the size of a knob sweep's product) is in the descriptions.
tests/api/test_openapi_models.py checks that bodies these models accept are accepted by
the routes and that the routes' rejections are rejected here too.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field
from pydantic.json_schema import SkipJsonSchema

from server.api.models import Metric, absent
from server.quality.tradeoff import MAX_POINTS, MAX_REPEATS, MAX_SWEEP_BAKE, MAX_SWEEP_SAMPLES
from server.quality.tradeoff import MAX_PIXELS as MAX_SWEEP_PIXELS
from server.scene.baked import DEFAULT_BAKE_SIDE, MAX_BAKE_SIDE, MIN_BAKE_SIDE
from server.scene.schema import Quality, Scene

REF = "#/components/schemas/{model}"


class Body(BaseModel):
    """Every request body refuses fields it does not know (a 422 naming the field)."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True)


Tolerance = Annotated[int, Field(ge=0, le=255, description="8-bit levels a pixel may differ by and still count as equal")]


# --- grading -----------------------------------------------------------------------


class ReferenceImage(Body):
    image: str = Field(description="an uploaded image asset's id, the reference for every scene")


class ReferenceImages(Body):
    images: list[str] = Field(description="one uploaded image asset's id per scene, in order")


class GradeRequest(Body):
    """A submission graded against a reference over the instructor's scenes (docs/autograding.md)."""

    submission: Scene = Field(description='scene fields laid over each scene (objects merged key by key), usually {"shader": {...}}')
    reference: Scene | ReferenceImage | ReferenceImages = Field(
        description='scene fields laid over each scene (a built-in variant such as {"lighting": "phong"}, or a '
                    'reference shader), or the reference images')
    scenes: list[Scene] = Field([{}], min_length=1, max_length=32,
                                description="the instructor's scenes (at most SHADEPLAY_MAX_GRADE_SCENES)")
    metric: Metric = Field("flip", description="the metric that decides pass or fail; every metric is reported")
    threshold: float | SkipJsonSchema[None] = absent(
        "pass at or below (flip, max_abs) or at or above (psnr, ssim) this; default per metric: "
        "flip 0.01, psnr 50, max_abs 4, ssim 0.995")
    tolerance: Tolerance = 2
    async_: bool = Field(False, alias="async", description="answer 202 with a job to poll instead of waiting")


class CompareRequest(Body):
    """Two scenes of the same width and height, rendered and compared."""

    a: Scene
    b: Scene = Field(description="the same width and height as a")
    tolerance: Tolerance = 2


# --- render ------------------------------------------------------------------------


class BatchRequest(Body):
    scenes: list[Scene] = Field(min_length=1, max_length=64,
                                description="rendered one by one: a scene's error goes to the manifest (at most SHADEPLAY_MAX_BATCH)")


class BakeRequest(Body):
    scene: Scene = Field(description="a static scene whose mesh has UVs (docs/bake.md)")
    size: int = Field(DEFAULT_BAKE_SIDE, ge=MIN_BAKE_SIDE, le=MAX_BAKE_SIDE,
                      description="the map's side in texels (at most SHADEPLAY_MAX_TEXTURE_SIDE)")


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


def _knob() -> Any:
    return absent()


def _values(t: Any) -> Any:
    """A knob's values: 1 to 16 of them."""
    return Annotated[list[t], Field(min_length=1, max_length=16)]


# The values the scene's own fields take (a knob's value is written into its field).
Msaa = Scene.model_fields["msaa"].annotation
Shading = Scene.model_fields["shading"].annotation
Precision = Quality.model_fields["precision"].annotation
SweepSamples = Annotated[int, Field(ge=1, le=MAX_SWEEP_SAMPLES)]
SweepBake = Union[Literal[0], Annotated[int, Field(ge=MIN_BAKE_SIDE, le=MAX_SWEEP_BAKE)]]


class Knobs(Body):
    """Knob -> the values to sweep; every combination is one point."""

    msaa: _values(Msaa) | SkipJsonSchema[None] = _knob()
    supersample: _values(Annotated[int, Field(ge=1, le=4)]) | SkipJsonSchema[None] = _knob()
    tessellation: _values(Annotated[int, Field(ge=0, le=7)]) | SkipJsonSchema[None] = _knob()
    shading: _values(Shading) | SkipJsonSchema[None] = _knob()
    precision: _values(Precision) | SkipJsonSchema[None] = _knob()
    environment: _values(Literal["prefiltered"] | SweepSamples) | SkipJsonSchema[None] = _knob()
    bake: _values(SweepBake) | SkipJsonSchema[None] = _knob()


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

    scene: Scene = Field(description=SWEEP_SCENE["description"])  # documented as SWEEP_SCENE
    knobs: Knobs | SkipJsonSchema[None] = absent("left out: msaa, supersample, tessellation, shading and precision "
                                                 "(msaa, tessellation and environment for a glossy environment)")
    repeats: int = Field(3, ge=1, le=MAX_REPEATS, description="renders timed per point (the median is reported)")


# Every JSON request body the document describes (server/api/openapi.py registers them).
JSON_BODIES = (GradeRequest, CompareRequest, BatchRequest, BakeRequest, TradeoffRequest)
# What the document says of a field where its model's own schema says less: (model, field) -> schema.
FIELD_SCHEMAS = {("TradeoffRequest", "scene"): SWEEP_SCENE}
