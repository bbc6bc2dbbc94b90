"""POST /v1/render: a scene in, an image out (ETag, 304, Server-Timing, Accept).

``Accept`` chooses the format: ``image/png`` (the default, lossless, 8 or 16 bits as the
scene asks), ``image/webp`` (lossless, or lossy with ``?quality=1..100``) or
``image/jpeg`` (``?quality=``, default 90) for previews; both are 8-bit.  The most
preferred (highest q) of those wins, PNG on a tie or when nothing listed is offered.
``?png=fast`` chooses a faster PNG encoder that costs bytes (the same pixels;
server/encode.py, docs/api.md); WebP and JPEG ignore it.
"""

from __future__ import annotations

import logging
import time

from fastapi import APIRouter, Request, Response

from server.admission import admit_scene, speed_of
from server.api.body import read_json
from server.api.deps import AssetsDep, BudgetDep, RenderDep, SettingsDep
from server.api.openapi import BODY, RENDERS, SCENE_REF, binary, body, errors, header
from server.config import Settings
from server.encode import DEFAULT_JPEG_QUALITY, MEDIA_TYPES, PNG_ENCODERS
from server.errors import ShadeplayError, invalid
from server.scene.parse import parse_scene

router = APIRouter(tags=["render"])

SCENE_BODY = body(SCENE_REF)  # also the shader route's
RENDER_BODY = dict(SCENE_BODY, parameters=[{
    "name": "quality", "in": "query", "required": False,
    "schema": {"type": "integer", "minimum": 1, "maximum": 100},
    "description": "lossy quality for Accept: image/webp (absent: lossless) and image/jpeg (absent: 90); PNG ignores it",
}, {
    "name": "png", "in": "query", "required": False,
    "schema": {"type": "string", "enum": list(PNG_ENCODERS), "default": "default"},
    "description": "the PNG encoder: default (the smaller PNG) or fast (about 5x faster to encode at 8 bits, up to "
                   "1.5x the bytes; the same pixels); each has its own ETag; WebP and JPEG ignore it",
}])

# validate: body read and scene validated; etag: canonical JSON and its hash; ipc: the
# hand-off to the render process and back, less the job's own time; total: the handler.
TIMING_PHASES = ("validate", "etag", "queue", "compile", "draw", "readback", "encode", "ipc", "total")
# Offered formats in the server's order of preference (a tie in q goes to the first).
OFFERED = ("png", "webp", "jpeg")
_BY_MEDIA = {media: name for name, media in MEDIA_TYPES.items()}


def server_timing(timings: dict[str, float], cache_hit: bool = False) -> str:
    parts = [f"{name};dur={timings[name]:.3f}" for name in TIMING_PHASES if name in timings]
    if cache_hit:
        parts.append('cache;desc="hit"')
    return ", ".join(parts)


def negotiate(accept: str | None) -> str:
    """The offered format the Accept header prefers most (RFC 9110 §12.5.1; q=0 refuses)."""
    if not accept:
        return "png"
    q = {name: 0.0 for name in OFFERED}
    specific: set[str] = set()
    for part in accept.split(","):
        fields = part.strip().split(";")
        media = fields[0].strip().lower()
        weight = 1.0
        for param in fields[1:]:
            key, _, value = param.strip().partition("=")
            if key.strip().lower() == "q":
                try:
                    weight = min(1.0, max(0.0, float(value)))
                except ValueError:
                    weight = 0.0
        if media in _BY_MEDIA:
            q[_BY_MEDIA[media]] = weight
            specific.add(_BY_MEDIA[media])
        elif media in ("*/*", "image/*"):
            for name in OFFERED:
                if name not in specific:
                    q[name] = max(q[name], weight)
    best = max(OFFERED, key=lambda name: q[name])  # max keeps the first of equals: PNG
    return best if q[best] > 0 else "png"


def requested_format(request: Request) -> dict:
    """{"type", "quality"} (server/encode.py: encode_image), and "encoder" for a PNG whose
    encoder is not the default."""
    kind = negotiate(request.headers.get("accept"))
    raw = request.query_params.get("quality")
    quality = None
    if raw is not None:
        if not raw.isdigit() or not 1 <= int(raw) <= 100:
            raise invalid(["quality"], "an integer from 1 to 100")
        quality = int(raw)
    encoder = request.query_params.get("png", "default")
    if encoder not in PNG_ENCODERS:
        raise invalid(["png"], "one of " + ", ".join(PNG_ENCODERS) + " (the PNG encoder)")
    if kind == "png":
        quality = None  # PNG is lossless: the parameter does not apply
        if encoder != "default":  # the default's format stays {"type": "png", "quality": None}
            return {"type": "png", "quality": None, "encoder": encoder}
    elif kind == "jpeg" and quality is None:
        quality = DEFAULT_JPEG_QUALITY
    return {"type": kind, "quality": quality}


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
        # Logged with the request id, so a test can see which replica holds a slow request.
        logging.getLogger("shadeplay.test_hooks").info("test hook: sleep %.3g s", debug["sleep_s"])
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


RENDER_HEADERS = {
    "ETag": header("the image's tag: send it as If-None-Match to get 304 instead of the same image", required=True),
    "Cache-Control": header("no-cache: revalidate with If-None-Match", required=True),
    "Vary": header("Accept", required=True),
    "Server-Timing": header("the phases' times: " + ", ".join(TIMING_PHASES) + ", and cache;desc=\"hit\"", required=True),
    "X-Shadeplay-Cache": header("hit or miss (of the image cache)", required=True),
    "X-Shadeplay-Samples": header("samples per pixel", required=True),
    "X-Shadeplay-Program": header("compiled (this render compiled its program) or cached", required=True),
    "X-Shadeplay-Pixels-Per-Triangle": header("covered pixels per drawn triangle", required=True),
    "X-Shadeplay-Warning": header("the scene's warnings, one per | (sent only when there are some)"),
}


@router.post(
    "/v1/render",
    operation_id="render",
    openapi_extra=RENDER_BODY,
    response_class=Response,
    responses={
        200: binary("the rendered image: PNG (8 or 16 bits, as the scene asks) unless Accept prefers "
                    "image/webp or image/jpeg (8-bit previews, ?quality=)",
                    "image/png", "image/webp", "image/jpeg", headers=RENDER_HEADERS),
        304: {"description": "not modified: If-None-Match named this request's ETag (no render was done)",
              "headers": {k: RENDER_HEADERS[k] for k in ("ETag", "Server-Timing", "Vary")}},
        **errors(*BODY, *RENDERS),
    },
)
async def render(request: Request, renderer: RenderDep, settings: SettingsDep, assets: AssetsDep,
                 _: BudgetDep) -> Response:
    t0 = time.perf_counter()
    fmt = requested_format(request)
    scene = parse_scene(await read_json(request, settings.max_body_bytes), settings, assets=assets)
    t1 = time.perf_counter()
    etag = renderer.etag(scene, fmt)
    t2 = time.perf_counter()
    timings = {"validate": (t1 - t0) * 1e3, "etag": (t2 - t1) * 1e3}
    # The body depends on Accept (and on ?quality= and ?png=, which are in the URL).
    vary = {"Vary": "Accept"}
    if etag_matches(request.headers.get("if-none-match"), etag):
        timings["total"] = (time.perf_counter() - t0) * 1e3
        return Response(status_code=304, headers={"ETag": etag, "Server-Timing": server_timing(timings), **vary})
    # Refused before it is queued when it could not finish within the render timeout here.
    admit_scene(scene, settings, speed_of(request), assets=assets)
    out = await renderer.render(scene, test_hooks(request, settings), etag=etag, fmt=fmt)
    timings.update(out.timings_ms)
    timings["total"] = (time.perf_counter() - t0) * 1e3
    headers = {
        "ETag": out.etag,
        "Cache-Control": "no-cache",  # revalidate with If-None-Match: 304 costs no render
        "Server-Timing": server_timing(timings, out.cache_hit),
        "X-Shadeplay-Cache": "hit" if out.cache_hit else "miss",
        "X-Shadeplay-Samples": str(out.meta["samples"]),
        "X-Shadeplay-Program": "compiled" if out.meta["compiled"] and not out.cache_hit else "cached",
        "X-Shadeplay-Pixels-Per-Triangle": str(out.meta["pixels_per_triangle"]),
        **vary,
    }
    if out.meta["warnings"]:
        # One line per warning; HTTP's own Warning header is deprecated (RFC 9111).
        headers["X-Shadeplay-Warning"] = " | ".join(out.meta["warnings"])
    return Response(out.png, media_type=out.media_type, headers=headers)
