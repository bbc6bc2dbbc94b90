"""Named dependencies, so routes say what they need and not where it lives."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from server.assets.library import Assets
from server.auth.http import identify, require_admin
from server.auth.identity import Identity
from server.config import Settings
from server.errors import ShadeplayError
from server.jobs import Jobs
from server.metrics import Metrics
from server.render_service import RenderService
from server.worker.cpu import CpuPool
from server.worker.pool import WorkerPool


async def get_pool(request: Request) -> WorkerPool:
    pool = getattr(request.app.state, "pool", None)
    if pool is None:
        raise ShadeplayError("not_ready", "no render process is running yet", status=503, headers={"Retry-After": "1"})
    return pool


async def get_renderer(request: Request) -> RenderService:
    await get_pool(request)
    return request.app.state.render_service


async def get_cpu(request: Request) -> CpuPool:
    """The CPU pool for work that is not rendering (uploads, storing bakes)."""
    cpu = getattr(request.app.state, "cpu", None)
    if cpu is None:
        raise ShadeplayError("not_ready", "the service is starting or stopping", status=503, headers={"Retry-After": "1"})
    return cpu


async def get_app_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_metrics(request: Request) -> Metrics:
    return request.app.state.metrics


async def get_assets(request: Request, identity: Annotated[Identity, Depends(identify)]) -> Assets:
    """The assets the caller may see (server/assets/library.py: Visible): a scene naming
    another's upload is refused as an unknown id, by every route that parses one."""
    return request.app.state.assets.visible_to(identity)


async def within_budget(request: Request, identity: Annotated[Identity, Depends(identify)]) -> Identity:
    """The caller, unless a student (or the anonymous identity) whose jobs took more than
    SHADEPLAY_RENDER_SECONDS_PER_MINUTE of render processes' time in the last minute: then
    429 rate_limited with the seconds until they are within it (server/worker/fair_share.py).
    Instructors and admins are not budgeted; their jobs still take turns."""
    pool = getattr(request.app.state, "pool", None)
    if pool is not None and identity.role == "student":
        pool.check_budget(identity.name)
    return identity


async def get_jobs(request: Request) -> Jobs:
    """The job backend create_app chose (SQLite, or Redis with SHADEPLAY_REDIS_URL)."""
    return request.app.state.jobs


AssetsDep = Annotated[Assets, Depends(get_assets)]
PoolDep = Annotated[WorkerPool, Depends(get_pool)]
RenderDep = Annotated[RenderService, Depends(get_renderer)]
SettingsDep = Annotated[Settings, Depends(get_app_settings)]
MetricsDep = Annotated[Metrics, Depends(get_metrics)]
JobsDep = Annotated[Jobs, Depends(get_jobs)]
CpuDep = Annotated[CpuPool, Depends(get_cpu)]
# Who is asking (server/auth/http.py): any identity, or an admin's.
IdentityDep = Annotated[Identity, Depends(identify)]
AdminDep = Annotated[Identity, Depends(require_admin)]
# A route that renders: the caller, within their render budget.
BudgetDep = Annotated[Identity, Depends(within_budget)]
