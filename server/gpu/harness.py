"""The GLSL unit-test harness: the shading chunks run over arrays of inputs.

Each case is one pixel of a float32 render target; its inputs are texels of float32
textures.  The program is composed from the same chunk files as a scene's, so a test of
``reflect_direct`` tests the code every render runs (tests/gpu/test_glsl_units.py).
"""

from __future__ import annotations

import math

import moderngl
import numpy as np

from server.gpu.uniforms import material_uniforms, write_uniforms
from server.shading.features import harness_key

__all__ = ["Harness", "material_uniforms", "spot_uniforms"]


class Harness:
    """Runs one chunk function over (N, 4) float32 input arrays on a renderer's context."""

    def __init__(self, renderer) -> None:
        self.renderer = renderer
        self.ctx: moderngl.Context = renderer.ctx

    def run(self, lighting: str, function: str, a: np.ndarray, b=None, c=None, uniforms: dict | None = None) -> np.ndarray:
        cases = len(a)
        width = min(cases, 256)
        height = -(-cases // width)

        def texture(values) -> moderngl.Texture:
            data = np.zeros((width * height, 4), dtype=np.float32)
            if values is not None:
                v = np.asarray(values, dtype=np.float32)
                data[: len(v), : v.shape[1]] = v
            tex = self.ctx.texture((width, height), 4, data.tobytes(), dtype="f4")
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            return tex

        with self.renderer.gpu.job():
            program, _ = self.renderer.programs.get(harness_key(lighting, function))
            write_uniforms(program, uniforms or {})
            textures = [texture(v) for v in (a, b, c)]
            for unit, (name, tex) in enumerate(zip(("u_case_a", "u_case_b", "u_case_c"), textures)):
                if name in program:
                    tex.use(location=unit)
                    program[name].value = unit
            target = self.ctx.renderbuffer((width, height), 4, dtype="f4")
            fbo = self.ctx.framebuffer(color_attachments=[target])
            vao = self.ctx.vertex_array(program, [])
            try:
                fbo.use()
                self.ctx.viewport = (0, 0, width, height)
                self.ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
                vao.render(moderngl.TRIANGLES, vertices=3)
                out = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype=np.float32)
            finally:
                for obj in (vao, fbo, target, *textures):
                    obj.release()
        return out.reshape(-1, 4)[:cases].astype(np.float64)


def spot_uniforms(direction, cutoff_deg: float, exponent: float) -> dict:
    d = np.asarray(direction, dtype=np.float64)
    return {
        "u_spot[0].direction": d / np.linalg.norm(d),
        "u_spot[0].cos_cutoff": math.cos(math.radians(cutoff_deg)),
        "u_spot[0].sin_cutoff": math.sin(math.radians(cutoff_deg)),
        "u_spot[0].exponent": exponent,
    }
