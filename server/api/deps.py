"""Named dependencies, so routes say what they need and not where it lives."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from server.config import Settings
from server.worker.pool import WorkerPool


def get_pool(request: Request) -> WorkerPool:
    return request.app.state.pool


def get_app_settings(request: Request) -> Settings:
    return request.app.state.settings


PoolDep = Annotated[WorkerPool, Depends(get_pool)]
SettingsDep = Annotated[Settings, Depends(get_app_settings)]
