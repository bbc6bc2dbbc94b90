"""The CPU pool's jobs for assets (server/worker/cpu.py): a multipart upload's bytes ->
a stored asset, and a baked map -> a stored image.  They run in a pool process, never on
the event loop: the multipart parse, the decode, the normalising, the hash and the
compressed write all happen here, and only the answer's metadata goes back.

Nothing here imports GL (a test holds it); the store's write is atomic, so a job killed
mid-way leaves nothing behind.
"""

from __future__ import annotations

import asyncio
import os
import tempfile

from server.assets.ingest import (CUBE_FACES, IMAGE_FORMATS, MESH_FORMATS, extension, read_cubemap_faces, read_image,
                                  read_mesh, split_cross)
from server.assets.store import AssetStore, cubemap_asset, image_asset, stored_limit
from server.errors import ShadeplayError, invalid

MAX_FIELDS = 4


def _parse_form(body: bytes, content_type: str, max_bytes: int) -> list[tuple[str, object]]:
    """The multipart form's (name, value) items; a file's value is (filename, bytes)."""
    import logging

    from starlette.datastructures import Headers, UploadFile
    from starlette.formparsers import MultiPartParser

    class InMemory(MultiPartParser):
        spool_max_size = max_bytes + 1  # the body is in memory already: no temporary files

    async def stream():
        yield body

    async def parse():
        parser = InMemory(Headers({"content-type": content_type}), stream(), max_files=len(CUBE_FACES) + 1,
                          max_fields=MAX_FIELDS)
        form = await parser.parse()
        try:
            return [(k, (v.filename, await v.read()) if isinstance(v, UploadFile) else v) for k, v in form.multi_items()]
        finally:
            await form.close()

    try:
        return asyncio.run(parse())
    except Exception:  # malformed multipart: the client's; the parser's text is logged, not sent
        logging.getLogger("shadeplay.assets").info("an upload's multipart body did not parse", exc_info=True)
        raise ShadeplayError("invalid_upload", "the body is not a readable multipart form: send a 'file' field or the six "
                             f"faces {', '.join(CUBE_FACES)} (at most {len(CUBE_FACES) + 1} files and {MAX_FIELDS} fields), "
                             "each part with a name and a boundary") from None


NAME_CHARS = 120  # an upload's name as listed: its file name, cut to this many characters


def display_name(items: list[tuple[str, object]]) -> str | None:
    """The name an upload is listed under: its file's name (a cubemap's: its +x face's)
    without folders or control characters, at most NAME_CHARS; None when it has none."""
    files = dict((k, v) for k, v in items if isinstance(v, tuple))
    filename = (files.get("file") or files.get("px") or (None, None))[0]
    if not filename:
        return None
    base = str(filename).replace("\\", "/").rsplit("/", 1)[-1]
    clean = "".join(c for c in base if c.isprintable()).strip()
    return clean[:NAME_CHARS] or None


def decode(items: list[tuple[str, object]], limits: dict) -> tuple[str, dict, dict]:
    """The form's asset: (kind, arrays, metadata), or the 4xx naming what is wrong."""
    files = {k: v for k, v in items if isinstance(v, tuple)}
    fields = {k: v for k, v in items if isinstance(v, str)}
    kind = fields.get("kind")
    if kind is not None and kind not in ("mesh", "image", "cubemap"):
        raise invalid(["kind"], "one of mesh, image, cubemap")
    side = limits["max_texture_side"]
    unexpected = sorted(set(files) - set(CUBE_FACES) - {"file"})
    if unexpected:
        raise invalid([unexpected[0]], f"unexpected file field; send 'file' or the faces {', '.join(CUBE_FACES)}")
    faces = {k: v for k, v in files.items() if k in CUBE_FACES}
    if faces and "file" in files:
        raise invalid(["file"], "send either one file or six cube faces, not both")
    if faces:
        arrays, meta = cubemap_asset(read_cubemap_faces({k: data for k, (_, data) in faces.items()}, side))
        return "cubemap", arrays, meta
    if "file" not in files:
        raise ShadeplayError("validation_error", "send a 'file' field, or six cube faces px nx py ny pz nz", loc=["file"])
    filename, data = files["file"]
    ext = extension(filename)
    kind = kind or ("mesh" if ext in MESH_FORMATS else "image" if ext in IMAGE_FORMATS else None)
    if kind is None:
        what = f"a .{ext[:16]} file" if ext else "a file without an extension"
        raise invalid(["file"], f"cannot tell the kind of {what}; name it .obj/.ply/.stl/.glb/.png/.jpg or send kind")
    if kind == "mesh":
        return "mesh", *read_mesh(data, ext, limits["max_mesh_faces"])
    pixels = read_image(data, "file", side)
    return (kind, *(image_asset(pixels) if kind == "image" else cubemap_asset(split_cross(pixels))))


SPOOL_PREFIX = ".body-"  # an upload's body on its way to a CPU worker (AssetStore clears stale ones)


def spool(root: str, body: bytes) -> str:
    """The body in a file of the store's directory (on the file system the floor guards), for
    the worker to read; the caller removes it."""
    fd, path = tempfile.mkstemp(prefix=SPOOL_PREFIX, dir=root)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(body)
    except BaseException:
        os.unlink(path)
        raise
    return path


def shared_field(items: list[tuple[str, object]], may_share: bool) -> bool:
    """The form's ``shared`` field ("true" or "false", default false); 403 for a caller
    whose role may not share (a student)."""
    values = [v for k, v in items if k == "shared"]
    if not values:
        return False
    if len(values) > 1 or not isinstance(values[0], str) or values[0].strip().lower() not in ("true", "false"):
        raise invalid(["shared"], "true or false")
    shared = values[0].strip().lower() == "true"
    if shared and not may_share:
        from server.auth.http import forbidden

        raise forbidden("shared: only an instructor or an admin shares an asset with everyone")
    return shared


def ingest_upload(path: str, content_type: str, limits: dict, root: str, owner: str | None = None,
                  may_share: bool = False) -> tuple[bool, dict]:
    """A multipart body (in the file at ``path``) -> (created, the answer: the stored asset's
    metadata and this file's repairs), stored as ``owner``'s (shared if the form asks and
    ``may_share``).  ``limits``: max_upload_bytes, max_texture_side, max_mesh_faces."""
    with open(path, "rb") as f:
        body = f.read()
    items = _parse_form(body, content_type, limits["max_upload_bytes"])
    uploaded = len(body)
    del body  # the parts hold what is needed
    shared = shared_field(items, may_share)  # refused before anything is decoded or stored
    name = display_name(items)
    kind, arrays, meta = decode(items, limits)
    del items
    store = AssetStore(root)
    asset_id, created = store.put(kind, arrays, meta, max_bytes=stored_limit(uploaded), owner=owner, shared=shared,
                                  name=name)
    # Stored content keeps its first upload's report; the answer reports this file's repairs,
    # and the name this caller gave it.
    return created, dict(store.meta(asset_id), **meta, **({"name": name} if name else {}))


def store_image(root: str, pixels, as_png: bool, owner: str | None = None) -> tuple[str, bool, dict, bytes | None]:
    """A map made by the service (a bake) stored as an upload of it would be, ``owner``'s:
    (id, created, its metadata, its PNG when asked for)."""
    store = AssetStore(root)
    asset_id, created = store.put("image", *image_asset(pixels), owner=owner)
    png = None
    if as_png:
        from server.encode import encode_png

        png = encode_png(pixels)
    return asset_id, created, store.meta(asset_id), png
