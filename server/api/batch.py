"""POST /v1/render/batch: up to SHADEPLAY_MAX_BATCH scenes -> one ZIP of PNGs + manifest.json.

Each scene stands alone: an invalid or failed scene gets its error in the manifest and the
others are still rendered, in parallel, where the job backend renders (this replica's
render processes, or the Redis queue's workers: server/jobs/).
"""

from __future__ import annotations

import io
import json
import zipfile

from fastapi import APIRouter, Request, Response

from server.api.body import read_json
from server.api.deps import AssetsDep, JobsDep, SettingsDep
from server.api.errors import render_failed_message
from server.api.openapi import BODY, binary, errors, header, json_body
from server.api.requests import BatchRequest
from server.errors import RenderFailed, ShadeplayError
from server.scene.parse import parse_scene

router = APIRouter(tags=["render"])

@router.post(
    "/v1/render/batch",
    operation_id="renderBatch",
    openapi_extra=json_body(BatchRequest),
    response_class=Response,
    responses={
        200: binary("a ZIP: NNN.png per rendered scene and manifest.json (the BatchManifest schema), which "
                    "gives each scene's status and, for a failed one, its error",
                    "application/zip",
                    headers={"X-Shadeplay-Failed": header("how many scenes failed", required=True),
                             "Content-Disposition": header('attachment; filename="renders.zip"', required=True)}),
        **errors(*BODY),
    },
)
async def render_batch(request: Request, jobs: JobsDep, settings: SettingsDep, assets: AssetsDep) -> Response:
    body = await read_json(request, settings.max_body_bytes)
    if not isinstance(body, dict) or set(body) != {"scenes"} or not isinstance(body["scenes"], list):
        raise ShadeplayError("validation_error", 'a batch is {"scenes": [scene, ...]}', loc=["scenes"])
    scenes = body["scenes"]
    if not scenes:
        raise ShadeplayError("validation_error", "scenes: a batch needs at least one scene", loc=["scenes"])
    if len(scenes) > settings.max_batch:
        raise ShadeplayError(
            "validation_error",
            f"scenes: {len(scenes)} scenes is over the limit of {settings.max_batch} (SHADEPLAY_MAX_BATCH)",
            loc=["scenes"],
        )

    entries: list[dict] = []
    valid: list[tuple[int, object]] = []
    for index, data in enumerate(scenes):
        try:
            valid.append((index, parse_scene(data, settings, prefix=("scenes", index), assets=assets)))
            entries.append({"index": index})
        except ShadeplayError as exc:
            entries.append({"index": index, "status": exc.status, "error": exc.to_dict()})
    # Rendered where the job backend renders: this replica's render processes, or the queue.
    outcomes = await jobs.render_many([scene for _, scene in valid]) if valid else []
    for (index, _), out in zip(valid, outcomes):
        if isinstance(out, ShadeplayError):
            entries[index] |= {"status": out.status, "error": out.to_dict()}
        elif isinstance(out, RenderFailed):
            entries[index] |= {"status": 502, "error": {"type": "render_failed", "message": render_failed_message(out)}}
        else:
            entries[index] |= {"status": 200, "file": f"{index:03d}.png", "png": out.png}
            if out.etag:
                entries[index]["etag"] = out.etag
    return _zip(entries)


def _zip(results: list[dict]) -> Response:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_STORED) as zf:  # PNGs are compressed already
        for r in results:
            if "png" in r:
                zf.writestr(r["file"], r.pop("png"))
        manifest = {
            "count": len(results),
            "ok": sum(r["status"] == 200 for r in results),
            "failed": sum(r["status"] != 200 for r in results),
            "results": results,
        }
        zf.writestr("manifest.json", json.dumps(manifest, indent=1))
    return Response(
        buf.getvalue(),
        media_type="application/zip",
        headers={"Content-Disposition": 'attachment; filename="renders.zip"', "X-Shadeplay-Failed": str(manifest["failed"])},
    )
