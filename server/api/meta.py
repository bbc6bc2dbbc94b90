"""What a client can ask about the contract: the JSON Schema (with the server's defaults) and
the named materials."""

from __future__ import annotations

from fastapi import APIRouter

from server.api.models import Materials, SceneSchema

from server.scene.presets import MATERIAL_PRESETS
from server.scene.schema import DEFAULT_CONVENTIONS, INVERSE_SQUARE, PHYSICAL_MODELS, Scene

router = APIRouter(tags=["meta"])


def scene_json_schema() -> dict:
    return Scene.model_json_schema()


def server_defaults() -> dict:
    """What the server owns that a client would otherwise hard-code: the physical models,
    their 1/d² default attenuation and the conventions' defaults, read from the models."""
    return {
        "physical_models": list(PHYSICAL_MODELS),
        "physical_default_attenuation": INVERSE_SQUARE.model_dump(),
        "conventions": DEFAULT_CONVENTIONS.model_dump(),
    }


@router.get("/v1/schema", operation_id="getSceneSchema", response_model=None, responses={200: {"model": SceneSchema}})
async def schema() -> dict:
    # An "x-" keyword: JSON Schema validators ignore it, so the rest stays the contract.
    return {**scene_json_schema(), "x-shadeplay": server_defaults()}


@router.get("/v1/materials", operation_id="listMaterials", response_model=None, responses={200: {"model": Materials}})
async def materials() -> dict:
    return {
        "materials": [
            {"name": name, **{k: v for k, v in preset.items()}} for name, preset in sorted(MATERIAL_PRESETS.items())
        ]
    }
