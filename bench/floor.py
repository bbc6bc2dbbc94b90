"""The floor: the least a program must do for this image with moderngl.

Same mesh, same composed GLSL as the service's program for the scene, one context, one
draw, resolve, readback and PNG encode; no caches, no scene model, no worker.
"""

from __future__ import annotations

import time

import moderngl
import numpy as np

from server.encode import encode_png
from server.geometry.primitives import build
from server.gpu.uniforms import scene_uniforms, write_uniforms
from server.shading.compose import program_source
from server.shading.features import FeatureKey


def run_floor(scene, repeats: int) -> dict[str, list[float]]:
    ctx = moderngl.create_standalone_context(backend="egl")
    vertex, fragment = program_source(FeatureKey.of(scene))
    prog = ctx.program(vertex_shader=vertex.source, fragment_shader=fragment.source)
    mesh = build(scene.mesh)
    vbo_p = ctx.buffer(mesh.positions.astype("f4").tobytes())
    vbo_n = ctx.buffer(mesh.normals.astype("f4").tobytes())
    ibo = ctx.buffer(mesh.indices.astype("u4").tobytes())
    vao = ctx.vertex_array(prog, [(vbo_p, "3f", "a_position"), (vbo_n, "3f", "a_normal")], index_buffer=ibo)
    size, samples = (scene.width, scene.height), min(scene.msaa, ctx.max_samples)
    fbo = ctx.framebuffer([ctx.renderbuffer(size, 4, samples=samples)], ctx.depth_renderbuffer(size, samples=samples))
    out = ctx.framebuffer([ctx.renderbuffer(size, 4)]) if samples else fbo
    write_uniforms(prog, scene_uniforms(scene))
    ctx.enable(moderngl.DEPTH_TEST)
    times: dict[str, list[float]] = {"draw": [], "readback": [], "encode": [], "total": []}
    for _ in range(repeats + 1):
        t0 = time.perf_counter()
        fbo.use()
        fbo.clear(0.1, 0.1, 0.1, 0.0)
        vao.render()
        if samples:
            ctx.copy_framebuffer(out, fbo)
        ctx.finish()
        t1 = time.perf_counter()
        px = np.frombuffer(out.read(components=3, alignment=1), np.uint8).reshape(scene.height, scene.width, 3)[::-1]
        t2 = time.perf_counter()
        encode_png(np.ascontiguousarray(px))
        t3 = time.perf_counter()
        for k, v in (("draw", t1 - t0), ("readback", t2 - t1), ("encode", t3 - t2), ("total", t3 - t0)):
            times[k].append(v * 1e3)
    return {k: v[1:] for k, v in times.items()}  # the first run includes llvmpipe's JIT
