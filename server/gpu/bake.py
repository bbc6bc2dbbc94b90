"""Baking (/v1/bake): a static scene's lighting rendered into a texture in the mesh's UV
space, the lecture's "pre-calculate lighting and save it as diffuse map".

The mesh is drawn with each vertex at its UV coordinates (chunks/shading_bake_vertex.glsl),
so each texel is one fragment of mesh.frag's per-fragment path: the scene's lighting
equation at the surface point that maps to the texel's centre, seen from the scene's
camera (a baked highlight stays where that eye saw it; docs/bake.md).  Texels no triangle
covers take the colour of the nearest covered one (a gutter), so that bilinear filtering
and mipmaps at the UV seams do not bleed the background in.  A render of the baked scene
(lighting "unlit", the map as diffuse map) is then one texture lookup per pixel.

Decision: the bake draws on the renderer's GPU resources (server/gpu/
resources.py: programs, meshes, vertex arrays) and binds the scene as the render does
(server/gpu/binding.py), through their public methods.  It returns the pixels and stores
nothing: the caller stores the map as an asset (the API, server/api/bake.py; the trade-off
sweep, server/quality/tradeoff.py) and hands it to the resources by its id.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import moderngl
import numpy as np
from scipy.ndimage import distance_transform_edt

from server.errors import invalid
from server.gpu.binding import write_scene
from server.gpu.resources import GPUResources
from server.scene.schema import Scene
from server.shading.features import bake_key

# UV tiles one bake may draw (instances); meshes whose UVs span more are refused.
MAX_UV_TILES = 16
# UVs overlap when the triangles' UV area exceeds the texels they cover by this factor:
# two surface points would share a texel, and the map could hold only one of them.
MAX_UV_OVERLAP = 1.1
# Texels of the map's far side considered across each edge when filling the gutter.
GUTTER_WRAP = 32


@dataclass
class BakeResult:
    pixels: np.ndarray  # (size, size, 3) uint8, row 0 at the top (v = 1), as image assets
    coverage: float  # the share of texels a triangle covers (the rest is gutter)
    uv_area: float  # the triangles' total area in UV space (> coverage: overlapping UVs)
    timings_ms: dict[str, float] = field(default_factory=dict)


def _bad_mesh(message: str):
    return invalid(["scene", "mesh"], message)


def bake(renderer, scene: Scene, size: int) -> BakeResult:
    """The scene's lighting as a size × size texture of its mesh's UV space."""
    if scene.shader is not None:
        raise invalid(["scene", "shader"], "baking runs the built-in shading; leave the shader out")
    if scene.lighting == "unlit":
        raise invalid(["scene", "lighting"], 'an "unlit" scene has no light to bake')
    gpu = renderer.gpu
    with gpu.job():  # from the known GL state; the bake's own framebuffer is released after
        return _bake(gpu, scene, size)


def _bake(gpu: GPUResources, scene: Scene, size: int) -> BakeResult:
    ctx = gpu.ctx
    t0 = time.perf_counter()
    key = bake_key(scene)
    program, _ = gpu.program(key)
    mesh_key, mesh = gpu.mesh(scene.mesh, flat=False, uv=True, tangents=key.normal_map == "tangent")
    if mesh.uv_bounds is None:
        raise _bad_mesh("this mesh has no UV coordinates to bake into")
    (u0, v0), (u1, v1) = mesh.uv_bounds
    origin = (math.floor(u0), math.floor(v0))
    tiles_x = max(math.ceil(u1) - origin[0], 1)
    tiles_y = max(math.ceil(v1) - origin[1], 1)
    if tiles_x * tiles_y > MAX_UV_TILES:
        raise _bad_mesh(f"its UVs span {tiles_x} × {tiles_y} tiles; a bake wraps at most {MAX_UV_TILES}")
    write_scene(gpu, scene, key, program)
    program["u_uv_origin"].value = origin
    program["u_uv_tiles_x"].value = tiles_x
    vao = gpu.vertex_array(key, program, mesh_key, mesh)
    color = ctx.renderbuffer((size, size), components=4)
    fbo = ctx.framebuffer(color_attachments=[color])
    try:
        fbo.use()
        ctx.viewport = (0, 0, size, size)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)  # UV islands do not overlap in depth
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        vao.render(moderngl.TRIANGLES, vertices=mesh.vertex_count, instances=tiles_x * tiles_y)
        ctx.finish()
        t1 = time.perf_counter()
        rgba = np.frombuffer(fbo.read(components=4, alignment=1), np.uint8).reshape(size, size, 4)[::-1]
    finally:
        fbo.release()
        color.release()
    covered = rgba[..., 3] > 0
    coverage = float(covered.mean())
    if coverage == 0.0:
        raise _bad_mesh(f"its UV triangles cover no texel of a {size}² map (are all its UVs on one point or line?)")
    if mesh.uv_area > MAX_UV_OVERLAP * coverage + 8.0 / size:
        raise _bad_mesh(
            f"its UV triangles cover {mesh.uv_area:.2f} tiles of area but only {coverage:.2f} of the map: "
            "they overlap (a cube's faces all share one square, say), so one texel would hold two surface points"
        )
    pixels = fill_gutter(rgba[..., :3], covered)
    t2 = time.perf_counter()
    return BakeResult(
        pixels=np.ascontiguousarray(pixels),
        coverage=coverage,
        uv_area=mesh.uv_area,
        timings_ms={"draw": (t1 - t0) * 1e3, "gutter": (t2 - t1) * 1e3},
    )


def fill_gutter(rgb: np.ndarray, covered: np.ndarray, wrap: int = GUTTER_WRAP) -> np.ndarray:
    """Each uncovered texel takes the colour of the nearest covered one (a lightmapper's
    edge padding), by scipy's Euclidean distance transform.  The map is padded by ``wrap``
    texels of itself first, so that near an edge the nearest texel may lie across it, as
    the repeating texture reads it."""
    if covered.all() or not covered.any():
        return rgb
    m = min(wrap, *covered.shape)
    padded_rgb = np.pad(rgb, ((m, m), (m, m), (0, 0)), mode="wrap")
    padded = np.pad(covered, m, mode="wrap")
    iy, ix = distance_transform_edt(~padded, return_distances=False, return_indices=True)
    return padded_rgb[iy, ix][m:-m, m:-m]
