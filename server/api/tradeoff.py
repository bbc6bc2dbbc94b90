"""POST /v1/tradeoff: a scene's speed–accuracy trade, measured on one render process."""

from __future__ import annotations

from fastapi import APIRouter, Request

from server.api.body import read_json
from server.api.deps import AssetsDep, PoolDep, SettingsDep
from server.api.openapi import SCENE_REF, body, object_of
from server.quality.tradeoff import KNOBS, MAX_POINTS, MAX_REPEATS, check_request
from server.scene.parse import parse_scene

router = APIRouter(tags=["quality"])

TRADEOFF_BODY = body(
    object_of(
        {
            "scene": SCENE_REF,
            "knobs": {
                "type": "object",
                "description": f"knob -> values to sweep ({', '.join(KNOBS)}); the product is at most {MAX_POINTS} settings",
                "additionalProperties": {"type": "array", "minItems": 1, "maxItems": 16},
            },
            "repeats": {"type": "integer", "minimum": 1, "maximum": MAX_REPEATS, "default": 3},
        },
        [],
    )
)


@router.post("/v1/tradeoff", openapi_extra=TRADEOFF_BODY)
async def tradeoff(request: Request, pool: PoolDep, settings: SettingsDep, assets: AssetsDep) -> dict:
    data = await read_json(request, settings.max_body_bytes)
    plan = check_request(data, lambda d, prefix=(): parse_scene(d, settings, prefix=prefix, assets=assets))
    return await pool.tradeoff(plan, settings.tradeoff_timeout_s)
