"""POST /v1/assets (multipart upload) and GET /v1/assets/{id} (metadata)."""

from __future__ import annotations

import logging

from typing import Annotated

from fastapi import APIRouter, Path, Request
from fastapi.responses import JSONResponse
from starlette.datastructures import UploadFile

from server.api.body import read_body
from server.api.deps import AssetsDep, SettingsDep
from server.api.models import Asset, AssetList
from server.api.openapi import BODY, errors, form_body
from server.api.requests import AssetUpload
from server.assets import builtin
from server.assets.ingest import CUBE_FACES, IMAGE_FORMATS, MESH_FORMATS, extension, read_cubemap_faces, read_image, read_mesh, split_cross
from server.assets.store import cubemap_asset, image_asset
from server.errors import ShadeplayError, invalid

router = APIRouter(tags=["assets"])
log = logging.getLogger("shadeplay.assets")


# The stored asset's metadata is at GET /v1/assets/{id} (an OpenAPI link, for clients and schemathesis).
ASSET_LINK = {"getAsset": {"operationId": "getAsset", "parameters": {"asset_id": "$response.body#/id"}}}
AssetId = Annotated[str, Path(description='"sha256:<64 hex>" of an upload, or "builtin:<name>"',
                              examples=["builtin:checker", "builtin:sky", "builtin:teapot"])]


async def _form(request: Request, limit: int):
    """The multipart form, read with the upload limit enforced while reading."""
    try:
        body = await read_body(request, limit)
    except ShadeplayError as exc:
        exc.message = f"the upload is over the limit of {limit} bytes (SHADEPLAY_MAX_UPLOAD_BYTES)"
        raise

    async def receive():
        return {"type": "http.request", "body": body, "more_body": False}

    try:
        return await Request(request.scope, receive).form(max_files=len(CUBE_FACES) + 1, max_fields=4)
    except Exception:  # malformed multipart: the client's; the parser's text is logged, not sent
        log.info("an upload's multipart body did not parse", exc_info=True)
        raise ShadeplayError("invalid_upload", "the body is not a readable multipart form: send a 'file' field or the six "
                             f"faces {', '.join(CUBE_FACES)} (at most {len(CUBE_FACES) + 1} files and 4 fields), "
                             "each part with a name and a boundary") from None


@router.post(
    "/v1/assets",
    operation_id="uploadAsset",
    openapi_extra=form_body(AssetUpload),
    status_code=201,
    response_model=None,
    responses={
        201: {"model": Asset, "description": "stored: its metadata, and what ingest repaired", "links": ASSET_LINK},
        200: {"model": Asset, "description": "already stored (the same content): its metadata, and this file's repairs",
              "links": ASSET_LINK},
        **errors(*BODY),
    },
)
async def upload(request: Request, assets: AssetsDep, settings: SettingsDep) -> JSONResponse:
    if not request.headers.get("content-type", "").startswith("multipart/form-data"):
        raise ShadeplayError("invalid_upload", "upload assets as multipart/form-data (a 'file' field, or six cube faces)")
    form = await _form(request, settings.max_upload_bytes)
    try:
        kind, arrays, meta = await _decode(form, settings)
    finally:
        await form.close()  # the parts' spooled temporary files
    asset_id, created = assets.put(kind, arrays, meta)
    # Stored content keeps its first upload's report; the answer reports this file's repairs.
    return JSONResponse(dict(assets.meta(asset_id), **meta), status_code=201 if created else 200)


async def _decode(form, settings) -> tuple[str, dict, dict]:
    """The form's asset: (kind, arrays, metadata), or the 4xx naming what is wrong."""
    files = {k: v for k, v in form.multi_items() if isinstance(v, UploadFile)}
    kind = form.get("kind")
    if kind is not None and kind not in ("mesh", "image", "cubemap"):
        raise invalid(["kind"], "one of mesh, image, cubemap")
    side = settings.max_texture_side
    unexpected = sorted(set(files) - set(CUBE_FACES) - {"file"})
    if unexpected:
        raise invalid([unexpected[0]], f"unexpected file field; send 'file' or the faces {', '.join(CUBE_FACES)}")
    faces = {k: v for k, v in files.items() if k in CUBE_FACES}
    if faces and "file" in files:
        raise invalid(["file"], "send either one file or six cube faces, not both")
    if faces:
        data = {k: await v.read() for k, v in faces.items()}
        arrays, meta = cubemap_asset(read_cubemap_faces(data, side))
        kind = "cubemap"
    elif "file" in files:
        upload_file = files["file"]
        data = await upload_file.read()
        ext = extension(upload_file.filename)
        kind = kind or ("mesh" if ext in MESH_FORMATS else "image" if ext in IMAGE_FORMATS else None)
        if kind is None:
            what = f"a .{ext[:16]} file" if ext else "a file without an extension"
            raise invalid(["file"], f"cannot tell the kind of {what}; name it .obj/.ply/.stl/.glb/.png/.jpg or send kind")
        if kind == "mesh":
            arrays, meta = read_mesh(data, ext, settings.max_mesh_faces)
        else:
            pixels = read_image(data, "file", side)
            arrays, meta = image_asset(pixels) if kind == "image" else cubemap_asset(split_cross(pixels))
    else:
        raise ShadeplayError("validation_error", "send a 'file' field, or six cube faces px nx py ny pz nz", loc=["file"])
    return kind, arrays, meta


@router.get("/v1/assets", operation_id="listAssets", response_model=None, responses={200: {"model": AssetList}})
async def list_assets(assets: AssetsDep) -> dict:
    names = sorted(list(builtin.IMAGES) + list(builtin.CUBEMAPS) + list(builtin.MESHES))
    return {"builtin": [assets.meta(builtin.BUILTIN + n) for n in names], "uploaded": assets.ids()}


@router.get("/v1/assets/{asset_id}", operation_id="getAsset", response_model=None,
            responses={200: {"model": Asset}, **errors(404)})
async def asset_meta(asset_id: AssetId, assets: AssetsDep) -> dict:
    return assets.meta(asset_id)
