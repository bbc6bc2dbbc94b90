"""GL state never leaks from one job to the next (server/gpu/state.py): every render, bake
and prefiltering starts from one known state, and no code restores a binding it did not
own.  The bug it fixed: POST /v1/bake, then a GGX render with ``environment.reflect`` on
the same render process, was a 502 (the bake released the framebuffer it had bound, and
prefiltering "restored" it).  In process, and through a render process of the pool."""

from __future__ import annotations

import asyncio
import os
from pathlib import Path

import moderngl
import numpy as np
import pytest

from server.gpu.bake import bake
from server.gpu.depth import GL_LOWER_LEFT, GL_ZERO_TO_ONE, gl
from server.gpu.renderer import Renderer
from server.worker.pool import WorkerPool
from server.render.dispatch import render_job
from tests.support import scene

BAKED = {"width": 32, "height": 32}
REFLECT = {
    "lighting": "ggx", "lights": [], "width": 32, "height": 32, "msaa": 0,
    "environment": {"cubemap": "builtin:sky", "skybox": False, "reflect": {}},
}


def test_a_bake_then_a_reflecting_ggx_render_is_the_fresh_renderers_image(assets):
    first = Renderer(assets=assets)
    bake(first, scene(**BAKED), 64)
    after_bake = first.render(scene(**REFLECT))  # prefiltering the sky for the first time
    assert np.array_equal(after_bake.pixels, Renderer(assets=assets).render(scene(**REFLECT)).pixels)


def test_a_job_starts_from_the_known_state_whatever_was_left(assets):
    """State left as wrong as a job could leave it (blending, culling, the other winding, a
    scissor, clip control at [0, 1], a released framebuffer bound, foreign textures on the
    units): the next render is still the fresh renderer's image, byte for byte."""
    r = Renderer(assets=assets)
    s = scene(lighting="cel", cel={"outline": {"width_px": 2}}, width=32, height=32,
              environment={"cubemap": "builtin:sky", "skybox": True, "reflect": {"strength": 0.5}})
    clean = r.render(s).pixels
    ctx = r.ctx
    with ctx:
        ctx.enable(moderngl.BLEND | moderngl.CULL_FACE)
        ctx.front_face, ctx.cull_face, ctx.scissor = "cw", "front", (0, 0, 3, 3)
        gl().clip_control(GL_LOWER_LEFT, GL_ZERO_TO_ONE)
        color = ctx.renderbuffer((8, 8))
        stale = ctx.framebuffer(color_attachments=[color])
        stale.use()
        stale.release()
        color.release()
        junk = ctx.texture((1, 1), 4, bytes([255, 0, 255, 255]))
        for unit in range(16):
            junk.use(location=unit)
    assert np.array_equal(r.render(s).pixels, clean)
    assert np.array_equal(Renderer(assets=assets).render(s).pixels, clean)


def test_no_gpu_code_restores_a_framebuffer_it_did_not_bind():
    """The old pattern, ``previous = ctx.fbo ... previous.use()``, is gone for good: nothing in
    server/gpu reads the context's bound framebuffer."""
    gpu = Path(__file__).resolve().parents[2] / "server" / "gpu"
    offenders = [p.name for p in gpu.glob("*.py") if "ctx.fbo" in p.read_text()]
    assert offenders == []


@pytest.fixture(scope="module")
def pool():
    """One render process, as the service runs it."""
    loop = asyncio.new_event_loop()
    workers = WorkerPool(1, 60.0, config={"asset_dir": os.environ["SHADEPLAY_ASSET_DIR"]})
    loop.run_until_complete(workers.start())
    yield workers, loop
    loop.run_until_complete(workers.close())
    loop.close()


def test_through_the_pool_a_bake_then_a_reflecting_ggx_render_is_answered(pool, assets):
    workers, loop = pool
    pixels, _ = loop.run_until_complete(workers.bake(BAKED, 64))
    assert pixels.shape == (64, 64, 3)
    out = loop.run_until_complete(workers.render(REFLECT))
    assert out.png == render_job(Renderer(assets=assets), REFLECT)[0]
