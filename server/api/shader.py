"""POST /v1/shader: the exact GLSL a scene would run, composed here without any GL."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

from server.api.deps import AssetsDep, SettingsDep
from server.api.models import ShaderProgram
from server.api.openapi import BODY, errors
from server.api.render import SCENE_BODY
from server.api.body import read_json
from server.scene.parse import parse_scene
from server.shading.compose import program_source
from server.shading.features import FeatureKey

router = APIRouter(tags=["shading"])


@router.post("/v1/shader", operation_id="composeShader", openapi_extra=SCENE_BODY, response_model=ShaderProgram,
             responses=errors(*BODY))
async def shader(request: Request, settings: SettingsDep, assets: AssetsDep) -> JSONResponse:
    scene = parse_scene(await read_json(request, settings.max_body_bytes), settings, assets=assets)
    key = FeatureKey.of(scene)
    vertex, fragment = program_source(key)
    return JSONResponse({
        "key": key.to_dict(),
        "vertex": vertex.source,
        "fragment": fragment.source,
        # GLSL source-string number -> file, to read compile errors "N:LINE" by.
        "sources": {"vertex": vertex.sources, "fragment": fragment.sources},
    })
