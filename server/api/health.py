"""GET /healthz (alive, and which GL the render processes got), /readyz, /metrics."""

from __future__ import annotations

from fastapi import APIRouter, Response

from server.api.deps import MetricsDep, PoolDep
from server.errors import ShadeplayError

router = APIRouter(tags=["health"])


@router.get("/healthz")
async def healthz(pool: PoolDep) -> dict:
    # Asked of a live worker, so a service whose render processes cannot answer is not "ok".
    info = await pool.info()
    return {"status": "ok", "workers": pool.size, "worker_pids": pool.pids, "restarts": pool.restarts, "gl": info}


@router.get("/readyz")
async def readyz(pool: PoolDep) -> dict:
    """Ready once a render process has rendered (each one renders a warm-up scene first)."""
    if pool.rendered < 1:
        raise ShadeplayError("not_ready", "no render process has rendered yet", status=503, headers={"Retry-After": "1"})
    return {"status": "ready", "rendered": pool.rendered}


@router.get("/metrics", response_class=Response, responses={200: {"content": {"text/plain": {}}}})
async def metrics(m: MetricsDep) -> Response:
    return Response(m.render(), media_type=m.content_type)
