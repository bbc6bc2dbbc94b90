"""GET /livez (the web process answers), /healthz (and which GL the render processes got),
/readyz, /metrics."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Request, Response
from fastapi.responses import JSONResponse

from server.api.deps import JobsDep, MetricsDep, PoolDep
from server.api.models import Health, Liveness, Readiness
from server.api.openapi import ADMIN, RENDERS, errors
from server.auth.http import require_admin
from server.errors import ShadeplayError

router = APIRouter(tags=["health"])


@router.get("/livez", operation_id="getLiveness", response_model=Liveness)
async def livez(request: Request, jobs: JobsDep) -> JSONResponse:
    """Liveness, for a container's HEALTHCHECK: answered by the web process itself, with no
    job sent to a render process, so it never waits behind renders.  How many render
    processes are alive is read from the process table, not asked of them."""
    pool = getattr(request.app.state, "pool", None)  # None while starting: still alive
    return JSONResponse({"status": "alive", "render_processes": pool.alive if pool is not None else 0, "jobs": jobs.name})


# /healthz and /metrics say how the service runs (pids, GL, traffic): admins only, unless auth is off.
ADMIN_ONLY = [Depends(require_admin)]


@router.get("/healthz", operation_id="getHealth", response_model=Health, dependencies=ADMIN_ONLY,
            responses=errors(*ADMIN, *RENDERS))
async def healthz(pool: PoolDep) -> JSONResponse:
    # Asked of a live worker, so a service whose render processes cannot answer is not "ok".
    info = await pool.info()
    return JSONResponse({"status": "ok", "workers": pool.size, "worker_pids": pool.pids, "restarts": pool.restarts, "gl": info,
                         "fair_share": pool.fair_share.snapshot() if pool.fair_share is not None else {}})


@router.get("/readyz", operation_id="getReadiness", response_model=Readiness, responses=errors(503))
async def readyz(pool: PoolDep, jobs: JobsDep) -> JSONResponse:
    """Ready once a render process has rendered (each one renders a warm-up scene first), and
    while the job runner runs: without it, queued jobs would wait forever."""
    if pool.rendered < 1:
        raise ShadeplayError("not_ready", "no render process has rendered yet", status=503, headers={"Retry-After": "1"})
    if getattr(jobs, "runner_stopped", False):
        raise ShadeplayError("jobs_runner_stopped", "the job runner has stopped: queued grading jobs would not run; "
                                                    "restart the service (its log says why)", status=503)
    return JSONResponse({"status": "ready", "rendered": pool.rendered})


@router.get("/metrics", operation_id="getMetrics", response_class=Response, dependencies=ADMIN_ONLY,
            responses={200: {"description": "Prometheus' text format", "content": {"text/plain": {"schema": {"type": "string"}}}},
                       **errors(*ADMIN)})
async def metrics(m: MetricsDep) -> Response:
    return Response(m.render(), media_type=m.content_type)
