"""Request bodies read with the size limit enforced while reading, not after."""

from __future__ import annotations

from typing import Any

from fastapi import Request

from server.errors import ShadeplayError
from server.scene.parse import loads


def _too_large(limit: int) -> ShadeplayError:
    return ShadeplayError(
        "body_too_large",
        f"the request body is over the limit of {limit} bytes (SHADEPLAY_MAX_BODY_BYTES)",
        status=413,
    )


async def read_body(request: Request, limit: int) -> bytes:
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        raise _too_large(limit)  # refused before a byte is read
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise _too_large(limit)
        chunks.append(chunk)
    return b"".join(chunks)


async def read_json(request: Request, limit: int) -> Any:
    return loads(await read_body(request, limit))
