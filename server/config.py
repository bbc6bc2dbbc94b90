"""Service settings, read from the environment (prefix ``SHADEPLAY_``)."""

from __future__ import annotations

import os
from functools import lru_cache

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="SHADEPLAY_", extra="ignore")

    host: str = "127.0.0.1"
    port: int = Field(8000, ge=1, le=65535)
    # Render processes, each with its own EGL context.  Default: one per CPU.
    workers: int = Field(default_factory=lambda: os.cpu_count() or 1, ge=1, le=64)
    # A render still running after this is killed together with its process.
    render_timeout_s: float = Field(10.0, gt=0)

    # Limits on what a scene may ask for.  Over a limit -> 422 naming it.
    max_width: int = Field(4096, ge=1)
    max_height: int = Field(4096, ge=1)
    max_lights: int = Field(8, ge=0, le=8)


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    return Settings()
