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

The grade's and the trade-off's models, and :func:`parse` itself, are those of
server/quality/requests.py (the job backend and the command line parse with them too),
named here with the routes' own.

What JSON Schema cannot say (width × height within SHADEPLAY_MAX_PIXELS, the size of a
knob sweep's product) is in the descriptions; the limits a deployment configures are
written into the document when it is built (server/api/openapi.py).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    Field,
    PlainValidator,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic.json_schema import SkipJsonSchema
from pydantic_core import PydanticCustomError

from server.api.models import absent
from server.errors import invalid
from server.quality.requests import (
    REF,
    SWEEP_SCENE,
    Body,
    GradeRequest,
    Tolerance,
    TradeoffRequest,
    context_of,
    over_limit,
    parse,
)
from server.scene.baked import DEFAULT_BAKE_SIDE, MAX_BAKE_SIDE, MIN_BAKE_SIDE
from server.scene.parse import parse_scene
from server.scene.schema import Int, Scene

# The routes' models and parse, the grade's and the trade-off's among them.
__all__ = [
    "FIELD_SCHEMAS", "JSON_BODIES", "REF", "AssetUpload", "BakeRequest", "BatchRequest", "CompareRequest",
    "GradeRequest", "TradeoffRequest", "parse",
]


def _scene(value: Any, info: ValidationInfo) -> Scene:
    limits, assets = context_of(info)
    return parse_scene(value, limits, prefix=(info.field_name,), assets=assets)


# A batch's scenes, parsed one by one so that each scene's error is its own.  Documented as
# the contract's Scene.
AnyScene = Annotated[Any, PlainValidator(lambda value: value, json_schema_input_type=Scene)]
# A scene parsed by the contract's parser when the body is, its loc under the field's name.
ParsedScene = Annotated[Scene, PlainValidator(_scene, json_schema_input_type=Scene)]


# --- grading -----------------------------------------------------------------------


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
        limits, _ = context_of(info)
        if limits is not None and len(scenes) > limits.max_batch:
            raise over_limit(len(scenes), "scenes", limits.max_batch, "SHADEPLAY_MAX_BATCH")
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
        limits, _ = context_of(info)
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
    shared: Literal["true", "false"] | SkipJsonSchema[None] = absent(
        "true: every caller sees and renders with it (instructors and admins only; a student's is 403)")


# Every JSON request body the document describes (server/api/openapi.py registers them).
JSON_BODIES = (GradeRequest, CompareRequest, BatchRequest, BakeRequest, TradeoffRequest)
# What the document says of a field where its model's own schema says less: (model, field) -> schema.
FIELD_SCHEMAS = {("TradeoffRequest", "scene"): SWEEP_SCENE}
