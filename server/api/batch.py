"""POST /v1/render/batch: up to SHADEPLAY_MAX_BATCH scenes -> one ZIP of PNGs + manifest.json.

Each scene stands alone: an invalid or failed scene gets its error in the manifest and the
others are still rendered, in parallel, where the job backend renders (this replica's
render processes, or the Redis queue's workers: server/jobs/).

The ZIP is streamed: each PNG is written to the answer as its scene finishes (in any
order; the manifest, written last, names each scene's file), so the web process holds at
most one PNG per scene in flight, never the whole archive.  A batch whose PNGs could
exceed SHADEPLAY_MAX_OUTPUT_BYTES (estimated from pixels × bytes per pixel, before
anything renders) is refused with 413; if the real bytes still pass the cap, the scenes
after it are not rendered and say so in the manifest.  The status line is sent before the
renders end, so failures are counted in the manifest alone (docs/api.md): there is no
X-Shadeplay-Failed header.
"""

from __future__ import annotations

import asyncio
import json
import logging
import zipfile

from fastapi import APIRouter, Request
from fastapi.responses import StreamingResponse

from server.admission import admit_many, speed_of
from server.api.body import read_json
from server.api.deps import AssetsDep, BudgetDep, JobsDep, SettingsDep
from server.api.openapi import BODY, binary, errors, header, json_body
from server.api.requests import BatchRequest, parse
from server.errors import RenderFailed, ShadeplayError
from server.scene.parse import parse_scene

router = APIRouter(tags=["render"])
log = logging.getLogger("shadeplay.api")

# A scene whose render process died on every try (SHADEPLAY_CRASH_RETRIES) is the
# service's failure, not the scene's: 503, to be sent again (docs/reliability.md).
INFRASTRUCTURE = 503


def output_bound(scene) -> int:
    """The most bytes the scene's PNG can take: its raw pixels (RGB, 1 or 2 bytes a channel),
    a filter byte a row, and deflate's stored-block overhead."""
    bits = getattr(getattr(scene, "quality", None), "png_bits", 8) or 8
    raw = scene.height * (1 + scene.width * 3 * (2 if bits == 16 else 1))
    return raw + raw // 16000 + 1024


class _Sink:
    """What the ZipFile writes to: not seekable (so zipfile writes data descriptors), and
    emptied into the answer after each member."""

    def __init__(self) -> None:
        self.parts: list[bytes] = []

    def write(self, data) -> int:
        self.parts.append(bytes(data))
        return len(data)

    def flush(self) -> None:
        pass

    def take(self) -> bytes:
        out, self.parts = b"".join(self.parts), []
        return out


@router.post(
    "/v1/render/batch",
    operation_id="renderBatch",
    openapi_extra=json_body(BatchRequest),
    response_class=StreamingResponse,
    responses={
        200: binary("a ZIP, streamed as scenes finish: NNN.png per rendered scene (in the order they finish) and "
                    "manifest.json last (the BatchManifest schema), which gives each scene's status, attempts and, "
                    "for a failed one, its error; the failures are counted there (the status line is sent before "
                    "the renders end)",
                    "application/zip",
                    headers={"Content-Disposition": header('attachment; filename="renders.zip"', required=True)}),
        **errors(*BODY, 429),  # 429: the caller's render budget (server/api/deps.py: within_budget)
    },
)
async def render_batch(request: Request, jobs: JobsDep, settings: SettingsDep, assets: AssetsDep,
                       _: BudgetDep) -> StreamingResponse:
    scenes = parse(BatchRequest, await read_json(request, settings.max_body_bytes), settings).scenes
    entries: list[dict] = []
    valid: list[tuple[int, object]] = []
    for index, data in enumerate(scenes):
        try:
            valid.append((index, parse_scene(data, settings, prefix=("scenes", index), assets=assets)))
            entries.append({"index": index})
        except ShadeplayError as exc:
            entries.append({"index": index, "status": exc.status, "error": exc.to_dict(), "attempts": 0})
    admit_many([(("scenes", i), scene) for i, scene in valid], settings, speed_of(request), assets)  # admission by cost
    estimate = sum(output_bound(scene) for _, scene in valid)
    if estimate > settings.max_output_bytes:
        raise ShadeplayError(
            "too_large",
            f"scenes: the batch's PNGs could take {estimate} bytes (width × height × 3 or 6 bytes a pixel for 8- or "
            f"16-bit PNGs), over the limit of {settings.max_output_bytes} bytes per answer "
            "(SHADEPLAY_MAX_OUTPUT_BYTES); split the batch or make the images smaller",
            status=413, loc=["scenes"])
    return StreamingResponse(_stream(entries, valid, jobs, settings), media_type="application/zip",
                             headers={"Content-Disposition": 'attachment; filename="renders.zip"'})


def _entry(index: int, out) -> dict:
    """A scene's manifest entry from what rendering it gave (a Rendered or an exception)."""
    if isinstance(out, ShadeplayError):
        return {"status": out.status, "error": out.to_dict(), "attempts": getattr(out, "attempts", 1)}
    if isinstance(out, RenderFailed):
        attempts = getattr(out, "attempts", 1)
        return {"status": INFRASTRUCTURE, "attempts": attempts, "error": {
            "type": "infrastructure_error",
            "message": f"the render process died on each of {attempts} tries; this is the service's failure, "
                       "not the scene's: send the scene again"}}
    if isinstance(out, BaseException):  # a bug: logged, the rest of the batch still answered
        log.error("a batch scene failed on an internal error", exc_info=out)
        return {"status": 500, "error": {"type": "internal_error", "message": "an internal error; it has been logged"}}
    entry = {"status": 200, "file": f"{index:03d}.png", "attempts": (getattr(out, "meta", None) or {}).get("attempts", 1)}
    if getattr(out, "etag", None):
        entry["etag"] = out.etag
    return entry


async def _stream(entries: list[dict], valid: list, jobs, settings):
    """The ZIP's bytes, a member at a time.  At most one render per render process is in
    flight, and each PNG is dropped once written."""
    sink = _Sink()
    zf = zipfile.ZipFile(sink, "w", compression=zipfile.ZIP_STORED)  # PNGs are compressed already
    limit, written, full = settings.max_output_bytes, 0, False
    todo = iter(valid)
    pending: dict[asyncio.Task, int] = {}

    def launch() -> None:
        while len(pending) < max(1, settings.workers):
            nxt = next(todo, None)
            if nxt is None:
                return
            index, scene = nxt
            pending[asyncio.ensure_future(_render_one(jobs, scene))] = index

    try:
        launch()
        while pending:
            done, _ = await asyncio.wait(pending, return_when=asyncio.FIRST_COMPLETED)
            for task in done:
                index = pending.pop(task)
                out = task.result()
                entry = _entry(index, out)
                png = getattr(out, "png", None) if entry["status"] == 200 else None
                if png is not None and (full or written + len(png) > limit):
                    # Past the cap: this scene and every later one end with the limit's error.
                    entry, png, full = {"status": 413, "attempts": entry["attempts"], "error": _over(limit)}, None, True
                entries[index] |= entry
                if png is not None:
                    written += len(png)
                    # The member's CRC of up to ~100 MB is computed off the loop.
                    await asyncio.to_thread(zf.writestr, entry["file"], png)
                    del png, out
                    yield sink.take()
            if full:  # no room for another PNG: the rest are not rendered
                for index, _ in todo:
                    entries[index] |= {"status": 413, "attempts": 0, "error": _over(limit)}
            launch()
        manifest = {
            "count": len(entries),
            "ok": sum(e["status"] == 200 for e in entries),
            "failed": sum(e["status"] not in (200, INFRASTRUCTURE) for e in entries),
            "infrastructure_errors": sum(e["status"] == INFRASTRUCTURE for e in entries),
            "results": entries,
        }
        zf.writestr("manifest.json", json.dumps(manifest, indent=1))
        zf.close()
        yield sink.take()
    finally:
        # A client gone mid-answer: renders already handed out finish on their processes
        # (cancelling one mid-job would lose the process's place); nothing new starts.
        for task in pending:
            task.add_done_callback(lambda t: t.cancelled() or t.exception())


def _over(limit: int) -> dict:
    return {"type": "too_large", "loc": ["scenes"],
            "message": f"not rendered: the batch's PNGs reached the limit of {limit} bytes per answer "
                       "(SHADEPLAY_MAX_OUTPUT_BYTES); send this scene in another batch"}


async def _render_one(jobs, scene):
    """One scene rendered where the job backend renders: its Rendered, or what it failed with."""
    try:
        return (await jobs.render_many([scene]))[0]
    except Exception as exc:  # the backends return errors; anything raised is a bug, reported per scene
        return exc
