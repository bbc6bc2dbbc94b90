"""POST /v1/render: a scene in, a PNG out (ETag, 304, Server-Timing)."""

from __future__ import annotations

import time

from fastapi import APIRouter, Request, Response

from server.api.body import read_json
from server.api.deps import AssetsDep, RenderDep, SettingsDep
from server.api.openapi import SCENE_REF, body
from server.config import Settings
from server.errors import ShadeplayError
from server.scene.parse import parse_scene

router = APIRouter(tags=["render"])

SCENE_BODY = body(SCENE_REF)

TIMING_PHASES = ("validate", "queue", "compile", "draw", "readback", "encode")


def server_timing(timings: dict[str, float], cache_hit: bool = False) -> str:
    parts = [f"{name};dur={timings[name]:.3f}" for name in TIMING_PHASES if name in timings]
    if cache_hit:
        parts.append('cache;desc="hit"')
    return ", ".join(parts)


def test_hooks(request: Request, settings: Settings) -> dict | None:
    """X-Shadeplay-Test-Sleep-S / X-Shadeplay-Test-Crash, honoured only with SHADEPLAY_TEST_HOOKS."""
    if not settings.test_hooks:
        return None
    debug = {}
    if "x-shadeplay-test-sleep-s" in request.headers:
        try:
            debug["sleep_s"] = min(float(request.headers["x-shadeplay-test-sleep-s"]), 600.0)
        except ValueError:
            raise ShadeplayError("validation_error", "X-Shadeplay-Test-Sleep-S is not a number") from None
    if request.headers.get("x-shadeplay-test-crash"):
        debug["crash"] = True
    return debug or None


def etag_matches(if_none_match: str | None, etag: str) -> bool:
    if not if_none_match:
        return False
    if if_none_match.strip() == "*":
        return True
    tags = [t.strip().removeprefix("W/") for t in if_none_match.split(",")]
    return etag in tags


@router.post(
    "/v1/render",
    openapi_extra=SCENE_BODY,
    response_class=Response,
    responses={200: {"content": {"image/png": {}}, "description": "the rendered image"}, 304: {"description": "not modified"}},
)
async def render(request: Request, renderer: RenderDep, settings: SettingsDep, assets: AssetsDep) -> Response:
    t0 = time.perf_counter()
    scene = parse_scene(await read_json(request, settings.max_body_bytes), settings, assets=assets)
    validate_ms = (time.perf_counter() - t0) * 1e3
    etag = renderer.etag(scene)
    if etag_matches(request.headers.get("if-none-match"), etag):
        return Response(status_code=304, headers={"ETag": etag, "Server-Timing": server_timing({"validate": validate_ms})})
    out = await renderer.render(scene, test_hooks(request, settings), etag=etag)
    headers = {
        "ETag": out.etag,
        "Cache-Control": "no-cache",  # revalidate with If-None-Match: 304 costs no render
        "Server-Timing": server_timing({"validate": validate_ms, **out.timings_ms}, out.cache_hit),
        "X-Shadeplay-Cache": "hit" if out.cache_hit else "miss",
        "X-Shadeplay-Samples": str(out.meta["samples"]),
        "X-Shadeplay-Program": "compiled" if out.meta["compiled"] and not out.cache_hit else "cached",
        "X-Shadeplay-Pixels-Per-Triangle": str(out.meta["pixels_per_triangle"]),
    }
    if out.meta["warnings"]:
        # One line per warning; HTTP's own Warning header is deprecated (RFC 9111).
        headers["X-Shadeplay-Warning"] = " | ".join(out.meta["warnings"])
    return Response(out.png, media_type="image/png", headers=headers)
