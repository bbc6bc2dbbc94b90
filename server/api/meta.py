"""What a client can ask about the contract: the JSON Schema and the named materials."""

from __future__ import annotations

from fastapi import APIRouter

from server.api.models import Materials, SceneSchema

from server.scene.presets import MATERIAL_PRESETS
from server.scene.schema import Scene

router = APIRouter(tags=["meta"])


def scene_json_schema() -> dict:
    return Scene.model_json_schema()


@router.get("/v1/schema", operation_id="getSceneSchema", response_model=None, responses={200: {"model": SceneSchema}})
async def schema() -> dict:
    return scene_json_schema()


@router.get("/v1/materials", operation_id="listMaterials", response_model=None, responses={200: {"model": Materials}})
async def materials() -> dict:
    return {
        "materials": [
            {"name": name, **{k: v for k, v in preset.items()}} for name, preset in sorted(MATERIAL_PRESETS.items())
        ]
    }
