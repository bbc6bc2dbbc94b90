"""The GL state every job starts from, set in one place.

Decision: a render process runs renders, bakes, image-based lighting's
prefiltering and the GLSL harness one after another on one context, and each changes
context state (the bound framebuffer, viewport, depth test, culling, clip control, texture
units).  A job that trusted what the one before left, or restored a binding it had not
made, inherited the other's objects: a bake released the framebuffer it had bound, and
prefiltering then "restored" that released framebuffer (a 502 for the next GGX render with
``environment.reflect``).  So no code restores a binding it did not own; instead
:meth:`GLState.reset` puts the context in one known state, at the start of every job
(server/gpu/resources.py, ``GPUResources.job``) and around prefiltering.

The known state: our own 1×1 framebuffer bound (a headless context has no default one)
with its viewport, no scissor, depth test, blending and culling off, GL's default depth,
blend, winding and cull functions, fill mode, no polygon offset, clip control back to
[−1, 1], seamless cube filtering on, and on every texture unit a job may use a blank 1×1
2D and cube texture (no job samples another's texture).  The program is bound by each
draw (moderngl binds it per render call), so it has no state to reset.
"""

from __future__ import annotations

import moderngl

from server.gpu.depth import GL_LOWER_LEFT, GL_NEGATIVE_ONE_TO_ONE, gl

GL_TEXTURE_CUBE_MAP_SEAMLESS = 0x884F
# Units 0–15: the scene's samplers, a dialect's from 4 on, image-based lighting's 13–15.
TEXTURE_UNITS = 16


class GLState:
    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self._color = ctx.renderbuffer((1, 1), components=4)
        self.home = ctx.framebuffer(color_attachments=[self._color])
        self._blank_2d = ctx.texture((1, 1), 4, bytes(4))
        self._blank_cube = ctx.texture_cube((1, 1), 4, bytes(4 * 6))
        self.resets = 0

    def reset(self) -> None:
        ctx = self.ctx
        self.home.use()
        ctx.viewport = (0, 0, 1, 1)
        ctx.scissor = None
        ctx.enable_only(moderngl.NOTHING)
        ctx.depth_func = "<"
        ctx.blend_func = moderngl.DEFAULT_BLENDING
        ctx.blend_equation = moderngl.FUNC_ADD
        ctx.front_face = "ccw"
        ctx.cull_face = "back"
        ctx.wireframe = False
        ctx.polygon_offset = (0.0, 0.0)
        gl().clip_control(GL_LOWER_LEFT, GL_NEGATIVE_ONE_TO_ONE)
        ctx.enable_direct(GL_TEXTURE_CUBE_MAP_SEAMLESS)
        for unit in range(TEXTURE_UNITS):
            self._blank_2d.use(location=unit)
            self._blank_cube.use(location=unit)
        _ = ctx.error  # reading it clears a GL error that a job before left
        self.resets += 1

    def release(self) -> None:
        for obj in (self.home, self._color, self._blank_2d, self._blank_cube):
            obj.release()
