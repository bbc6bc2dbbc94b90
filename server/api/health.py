"""GET /healthz: alive, and which GL implementation the render processes got."""

from __future__ import annotations

from fastapi import APIRouter

from server.api.deps import PoolDep

router = APIRouter(tags=["health"])


@router.get("/healthz")
async def healthz(pool: PoolDep) -> dict:
    # Asked of a live worker, so a service whose render processes cannot answer is not "ok".
    info = await pool.info()
    return {"status": "ok", "workers": pool.size, "gl": info}
