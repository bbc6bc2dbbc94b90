"""The render process's one long-lived headless EGL context."""

from __future__ import annotations

import moderngl


def create_context() -> moderngl.Context:
    # EGL needs no display: Mesa's llvmpipe on a CPU machine, the GPU driver where there is one.
    return moderngl.create_standalone_context(backend="egl", require=410)


def gl_info(ctx: moderngl.Context) -> dict:
    info = ctx.info
    return {
        "renderer": info.get("GL_RENDERER"),
        "version": info.get("GL_VERSION"),
        "vendor": info.get("GL_VENDOR"),
        "max_samples": int(ctx.max_samples),
    }
