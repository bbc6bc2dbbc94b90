"""POST /v1/bake: a static scene's lighting into a texture of its mesh's UVs (docs/bake.md).

The map is stored as an image asset (content-addressed, like an upload, and the baker's),
and the answer says its id and the scene that shows it: unlit, the map as diffuse map.
"""

from __future__ import annotations

from fastapi import APIRouter, Request, Response
from fastapi.responses import JSONResponse

from server.api.body import read_json
from server.api.deps import AssetsDep, BudgetDep, CpuDep, PoolDep, SettingsDep
from server.api.models import BakeResult
from server.api.openapi import BINARY, BODY, RENDERS, errors, header, json_body
from server.api.requests import BakeRequest, parse
from server.disk import require_free
from server.protocol import StoreImage
from server.scene.baked import baked_scene

router = APIRouter(tags=["render"])

# With Accept: image/png the answer is the map itself, its asset id in a header.
AS_PNG = {"content": {"image/png": {"schema": BINARY}}, "headers": {"X-Shadeplay-Asset": header("the map's asset id (with Accept: image/png)")}}


@router.post(
    "/v1/bake",
    operation_id="bake",
    openapi_extra=json_body(BakeRequest),
    status_code=201,
    response_model=BakeResult,
    responses={
        201: {**AS_PNG,
              "description": "the map is stored: its asset, the scene that shows it, coverage and timings; "
                             "with Accept: image/png, the map itself"},
        200: {"model": BakeResult, **AS_PNG, "description": "the same map was baked before (the stored asset is reused)"},
        **errors(*BODY, *RENDERS, 507),
    },
)
async def bake(request: Request, pool: PoolDep, cpu: CpuDep, settings: SettingsDep, assets: AssetsDep,
               _: BudgetDep) -> Response:
    root = assets.root
    require_free(root, settings.min_free_mb, "the bake")
    body = parse(BakeRequest, await read_json(request, settings.max_body_bytes), settings, assets)
    scene = body.scene
    pixels, meta = await pool.bake(scene, body.size)
    # Hashing, compressing and writing the map (and its PNG) run in a CPU worker, not on the loop.
    as_png = "image/png" in request.headers.get("accept", "")
    asset_id, created, asset, png = await cpu.run(StoreImage(root, pixels, as_png, owner=assets.identity.name))
    del pixels
    status = 201 if created else 200
    if as_png:
        return Response(png, status_code=status, media_type="image/png", headers={"X-Shadeplay-Asset": asset_id})
    return JSONResponse(
        {
            "asset": asset,
            "scene": baked_scene(scene, asset_id),
            "coverage": round(meta["coverage"], 6),
            "uv_area": round(meta["uv_area"], 6),
            "timings_ms": {k: round(v, 3) for k, v in meta["timings_ms"].items()},
        },
        status_code=status,
    )
