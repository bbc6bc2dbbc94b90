"""POST /v1/tradeoff: a scene's speed–accuracy trade, its reference and each setting a job of its own."""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

from server.admission import Speed, admit_tradeoff
from server.api.body import read_json
from server.api.deps import AssetsDep, BudgetDep, PoolDep, SettingsDep
from server.api.models import TradeoffResult
from server.api.openapi import BODY, RENDERS, errors, json_body
from server.api.requests import TradeoffRequest, parse
from server.scene.parse import parse_scene

router = APIRouter(tags=["quality"])


@router.post("/v1/tradeoff", operation_id="measureTradeoff", openapi_extra=json_body(TradeoffRequest),
             response_model=TradeoffResult, responses=errors(*BODY, *RENDERS))
async def tradeoff(request: Request, pool: PoolDep, settings: SettingsDep, assets: AssetsDep,
                   _: BudgetDep) -> JSONResponse:
    plan = parse(TradeoffRequest, await read_json(request, settings.max_body_bytes), settings, assets).plan
    # Admitted when its sum fits SHADEPLAY_TRADEOFF_TIMEOUT_S; each of its jobs runs within it too.
    parse_point = lambda d, prefix=(): parse_scene(d, settings, prefix=prefix, assets=assets)
    admit_tradeoff(plan, parse_point, settings, Speed.of(pool), assets)
    answer = await pool.tradeoff(plan, settings.tradeoff_timeout_s)
    for point in answer["points"]:  # a baked setting's map, stored by the render process, is the caller's
        if point["settings"].get("bake"):
            await asyncio.to_thread(assets.claim, point["scene"]["material"]["diffuse_map"])
    return JSONResponse(answer)
