"""POST /v1/render: a scene in, a PNG out."""

from __future__ import annotations

import time

from fastapi import APIRouter, Request, Response

from server.api.deps import PoolDep, SettingsDep
from server.scene.parse import loads, parse_scene

router = APIRouter(tags=["render"])

SCENE_BODY = {
    "requestBody": {
        "required": True,
        "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Scene"}}},
    }
}

TIMING_PHASES = ("validate", "queue", "compile", "draw", "readback", "encode")


def server_timing(timings: dict[str, float]) -> str:
    return ", ".join(f"{name};dur={timings[name]:.3f}" for name in TIMING_PHASES if name in timings)


@router.post(
    "/v1/render",
    openapi_extra=SCENE_BODY,
    response_class=Response,
    responses={200: {"content": {"image/png": {}}, "description": "the rendered image"}},
)
async def render(request: Request, pool: PoolDep, settings: SettingsDep) -> Response:
    t0 = time.perf_counter()
    scene = parse_scene(loads(await request.body()), settings)
    timings = {"validate": (time.perf_counter() - t0) * 1e3}
    out = await pool.render(scene.model_dump(mode="json"))
    timings["queue"] = out.queue_ms
    timings.update(out.meta["timings_ms"])
    headers = {
        "Server-Timing": server_timing(timings),
        "X-Shadeplay-Samples": str(out.meta["samples"]),
        "X-Shadeplay-Program": "compiled" if out.meta["compiled"] else "cached",
    }
    return Response(out.png, media_type="image/png", headers=headers)
