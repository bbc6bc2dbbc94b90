"""POST /v1/assets (multipart upload), GET /v1/assets (the caller's list), GET /v1/assets/{id}
(metadata) and DELETE /v1/assets/{id}; each caller sees the built-ins, its own uploads and
the shared ones (docs/uploads.md, "Who owns an asset")."""

from __future__ import annotations

import asyncio
import logging
import os
from typing import Annotated

from fastapi import APIRouter, Path, Request
from fastapi.responses import JSONResponse, Response

from server.api.body import read_body
from server.api.deps import AssetsDep, CpuDep, JobsDep, SettingsDep
from server.api.models import Asset, AssetList
from server.api.openapi import BODY, errors, form_body
from server.api.requests import AssetUpload
from server.assets import builtin
from server.assets.upload import spool
from server.disk import require_free
from server.errors import ShadeplayError
from server.protocol import IngestUpload

router = APIRouter(tags=["assets"])
log = logging.getLogger("shadeplay.assets")


# The stored asset's metadata is at GET /v1/assets/{id} (an OpenAPI link, for clients and schemathesis).
ASSET_LINK = {"getAsset": {"operationId": "getAsset", "parameters": {"asset_id": "$response.body#/id"}}}
AssetId = Annotated[str, Path(description='"sha256:<64 hex>" of an upload, or "builtin:<name>"',
                              examples=["builtin:checker", "builtin:sky", "builtin:teapot"])]


@router.post(
    "/v1/assets",
    operation_id="uploadAsset",
    openapi_extra=form_body(AssetUpload),
    status_code=201,
    response_model=Asset,
    responses={
        201: {"description": "stored: its metadata, and what ingest repaired", "links": ASSET_LINK},
        200: {"model": Asset, "description": "already stored (the same content): its metadata, and this file's repairs",
              "links": ASSET_LINK},
        **errors(*BODY, 403, 503, 507),  # 403: shared=true from a student
    },
)
async def upload(request: Request, cpu: CpuDep, assets: AssetsDep, settings: SettingsDep) -> JSONResponse:
    if not request.headers.get("content-type", "").startswith("multipart/form-data"):
        raise ShadeplayError("invalid_upload", "upload assets as multipart/form-data (a 'file' field, or six cube faces)")
    root = assets.root
    require_free(root, settings.min_free_mb, "the upload")
    try:
        body = await read_body(request, settings.max_upload_bytes)
    except ShadeplayError as exc:
        exc.message = f"the upload is over the limit of {settings.max_upload_bytes} bytes (SHADEPLAY_MAX_UPLOAD_BYTES)"
        raise
    # The event loop only read the bytes: parsing the form, decoding, normalising, hashing
    # and the compressed write run in a CPU worker process (server/assets/upload.py).
    limits = {"max_upload_bytes": settings.max_upload_bytes, "max_texture_side": settings.max_texture_side,
              "max_mesh_faces": settings.max_mesh_faces}
    # The body crosses to the worker as a file, written by one call on a thread: through the
    # pool's pipe, 32 MiB took ~500 writes, each a GIL hand-over that held the loop.
    path = await asyncio.to_thread(spool, root, body)
    del body
    try:
        identity = assets.identity
        created, answer = await cpu.run(IngestUpload(path, request.headers["content-type"], limits, root,
                                                     owner=identity.name, may_share=identity.at_least("instructor")))
    finally:
        await asyncio.to_thread(os.unlink, path)
    return JSONResponse(answer, status_code=201 if created else 200)


@router.get("/v1/assets", operation_id="listAssets", response_model=AssetList)
async def list_assets(assets: AssetsDep) -> JSONResponse:
    names = sorted(list(builtin.IMAGES) + list(builtin.CUBEMAPS) + list(builtin.MESHES))
    return JSONResponse({"builtin": [assets.meta(builtin.BUILTIN + n) for n in names], "uploaded": assets.ids()})


@router.get("/v1/assets/{asset_id}", operation_id="getAsset", response_model=Asset, responses=errors(404))
async def asset_meta(asset_id: AssetId, assets: AssetsDep) -> JSONResponse:
    # Another's upload is the 404 of an id never stored (server/assets/library.py: Visible).
    return JSONResponse(assets.described(asset_id))


@router.delete("/v1/assets/{asset_id}", operation_id="deleteAsset", status_code=204, response_class=Response,
               responses={204: {"description": "the caller no longer owns it; its file goes with its last owner, "
                                               "once no stored job needs it"}, **errors(403, 404)})
async def delete_asset(asset_id: AssetId, assets: AssetsDep, jobs: JobsDep) -> Response:
    assets.meta(asset_id)  # 404 first, for an upload the caller cannot see
    needed = not asset_id.startswith(builtin.BUILTIN) and await jobs.asset_in_use(asset_id)
    await asyncio.to_thread(assets.delete, asset_id, needed)
    # Uploads deleted earlier while a job named them go once no stored job does (few, and rare).
    kept = await asyncio.to_thread(assets.released)
    done = [i for i in kept if not await jobs.asset_in_use(i)]
    if done:
        await asyncio.to_thread(assets.drop_released, done)
    return Response(status_code=204)
