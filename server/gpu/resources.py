"""The GL objects of one render process's context, in one object.

Decision: :class:`GPUResources` owns the context and everything made on it that outlives
a request: the program cache (server/gpu/programs.py), meshes, textures, image-based
lighting's prefiltered cubes, vertex arrays, render targets, cel colour tables, the 1×1
stand-in textures and the skybox's vertex array, with the eviction links between them (an
evicted program or mesh takes its vertex arrays along).  It draws nothing: the render's
passes (server/gpu/passes.py) and the bake (server/gpu/bake.py) both ask it for what they
draw with, through the public methods below, and the uniform and texture binding
(server/gpu/binding.py) reads textures through it.  Every cache is bounded: textures,
cubemaps, image-based lighting's levels, meshes and render targets together by bytes, in
one GPU cache (server/gpu/memory.py, SHADEPLAY_GPU_CACHE_MB); programs, vertex arrays and
cel tables, small objects, by count.

A job (a render, a bake, an adopted map) runs inside :meth:`GPUResources.job`: the
context made current, the GL state reset (server/gpu/state.py), and what it uses pinned in
the cache until it ends.  A render target is checked against the GL's limits and the
render memory before it is allocated (server/gpu/limits.py).

It holds the renderer's :class:`~server.assets.library.Assets` to read what it uploads and
never writes to the store: a map made in this process (a bake) is handed over by the
caller that stored it, with :meth:`GPUResources.adopt_image`.
"""

from __future__ import annotations

import contextlib
from typing import Iterator

import moderngl
import numpy as np

from server.gpu.context import gl_info
from server.gpu.depth import FloatDepthFramebuffer
from server.gpu.ibl import Environment, IBLCache
from server.gpu.limits import TargetSpec, check_target, gl_limits, not_allocated
from server.gpu.memory import GpuCache
from server.gpu.meshes import GpuMesh, MeshCache
from server.gpu.programs import ProgramCache
from server.gpu.readback import probe
from server.gpu.state import GLState
from server.gpu.textures import TextureCache
from server.lru import LRU, release
from server.shading.features import ProgramKey

MiB = 1024 * 1024
# Render-target formats by quality.precision (moderngl dtypes).
TARGET_DTYPES = {"rgba8": "f1", "rgba16f": "f2", "rgba32f": "f4"}


def _settings_limits() -> tuple[int, int]:
    """(GPU cache bytes, render memory bytes) from the settings, for a renderer told neither."""
    from server.config import Settings

    settings = Settings()
    return settings.gpu_cache_limit_mb() * MiB, settings.render_memory_limit_mb() * MiB


def release_targets(targets: "Targets") -> None:
    targets.release()


class Targets:
    """A colour + depth target of one size, sample count, colour format and depth format,
    with its resolve target."""

    def __init__(self, ctx: moderngl.Context, width: int, height: int, samples: int, dtype: str, float_depth: bool) -> None:
        self.color = self.depth = self._float_depth = self.fbo = self.resolved = self.resolved_color = None
        try:
            self._make(ctx, (width, height), samples, dtype, float_depth)
        except BaseException:
            self.release()  # what was made before the driver refused the rest
            raise

    def _make(self, ctx: moderngl.Context, size: tuple[int, int], samples: int, dtype: str, float_depth: bool) -> None:
        width, height = size
        self.color = ctx.renderbuffer(size, components=4, samples=samples, dtype=dtype)
        if float_depth:
            self._float_depth = FloatDepthFramebuffer(ctx, self.color, width, height, samples)
            self.fbo = self._float_depth.fbo
        else:
            self.depth = ctx.depth_renderbuffer(size, samples=samples)
            self.fbo = ctx.framebuffer(color_attachments=[self.color], depth_attachment=self.depth)
        if samples:
            self.resolved_color = ctx.renderbuffer(size, components=4, dtype=dtype)
            self.resolved = ctx.framebuffer(color_attachments=[self.resolved_color])

    def release(self) -> None:
        if self._float_depth is not None:
            self._float_depth.release()  # its framebuffer is ours, not moderngl's
        for obj in (None if self._float_depth else self.fbo, self.depth, self.color, self.resolved, self.resolved_color):
            if obj is not None:
                obj.release()


class GPUResources:
    def __init__(self, ctx: moderngl.Context, assets=None, cache_bytes: int | None = None,
                 memory_bytes: int | None = None) -> None:
        if cache_bytes is None or memory_bytes is None:
            default_cache, default_memory = _settings_limits()
            cache_bytes = default_cache if cache_bytes is None else cache_bytes
            memory_bytes = default_memory if memory_bytes is None else memory_bytes
        self.ctx = ctx
        self.memory_bytes = memory_bytes
        self._dummies: dict[str, moderngl.Texture | moderngl.TextureCube] = {}
        self.limits = gl_limits(ctx)
        self._info = dict(gl_info(ctx), limits=self.limits, render_memory_bytes=memory_bytes)
        self.assets = assets
        # A playground alternates between two or three target sizes: a few are kept.
        self.cache = GpuCache(cache_bytes, max_entries={"target": 4})
        # Filter across cube faces (the lecture's GL_TEXTURE_CUBE_MAP_SEAMLESS): set by every reset.
        self.state = GLState(ctx)
        self.programs = ProgramCache(ctx)
        self.programs.on_evict = self._forget_program
        self.meshes = MeshCache(ctx, self.cache, assets)
        self.meshes.on_evict = self._forget_mesh
        self.textures = TextureCache(ctx, self.cache)
        self.ibl = IBLCache(ctx, self.programs, self.cache, self.state)
        self._skybox_vao: moderngl.VertexArray | None = None
        self._coverage_vao: moderngl.VertexArray | None = None
        self._vaos: LRU[moderngl.VertexArray] = LRU(64, release)
        self._toon_luts: LRU[moderngl.Texture] = LRU(16, release)
        # Whether this GL reads a target's rows top-first (server/gpu/readback.py).
        self.invert_rows = probe(ctx)
        self.state.reset()

    @property
    def info(self) -> dict:
        """The GL, its limits, and the GPU cache now (what /healthz's ``gl`` shows)."""
        cache = {"bytes": self.cache.total, "limit_bytes": self.cache.limit, "evicted": self.cache.evicted,
                 "not_kept": self.cache.not_kept}
        return dict(self._info, gpu_cache=cache)

    @contextlib.contextmanager
    def job(self) -> Iterator[None]:
        """One render, bake or adoption: the context current, the known GL state, and what
        the job uses kept in the cache until it ends."""
        with self.ctx, self.cache.job():
            self.state.reset()
            yield

    def counts(self) -> dict[str, int]:
        """The GL objects held, by kind (each cache is bounded)."""
        return {
            "programs": len(self.programs),
            "vertex_arrays": len(self._vaos) + (self._skybox_vao is not None),
            "meshes": len(self.meshes),
            "textures": len(self.textures) + len(self._toon_luts),
            "framebuffers": self.cache.count("target"),
        }

    def _forget_program(self, key) -> None:
        self._forget_vertex_arrays(0, key)

    def _forget_mesh(self, mesh_key) -> None:
        self._forget_vertex_arrays(1, mesh_key)

    def _forget_vertex_arrays(self, part: int, key) -> None:
        """An evicted program or mesh takes its vertex arrays, keyed (program, mesh), along."""
        for stale in [k for k in self._vaos if k[part] == key]:
            self._vaos.pop(stale).release()

    # What a draw is made of.

    def program(self, key: ProgramKey) -> tuple[moderngl.Program, bool]:
        """The linked program of a FeatureKey (or any key the program cache knows), and
        whether it was compiled just now."""
        return self.programs.get(key)

    def mesh(self, spec, flat: bool, uv: bool = False, tangents: bool = False) -> tuple[tuple, GpuMesh]:
        """The scene's mesh uploaded with the buffers asked for: (its cache key, the mesh)."""
        return self.meshes.get(spec, flat=flat, uv=uv, tangents=tangents)

    def vertex_array(self, key, program, mesh_key, gpu_mesh, attributes: dict[str, str] | None = None) -> moderngl.VertexArray:
        """``attributes``: a student program's attribute -> mesh buffer (by name or location)."""

        def make() -> moderngl.VertexArray:
            if attributes is None:
                content = [(buf, fmt, name) for name, (buf, fmt) in gpu_mesh.buffers.items() if name in program]
            else:
                content = [(*gpu_mesh.buffers[buffer], name) for name, buffer in attributes.items()]
            return self.ctx.vertex_array(program, content, index_buffer=gpu_mesh.index_buffer, index_element_size=4)

        return self._vaos.get_or_make((key, mesh_key), make)

    def skybox_vertex_array(self, program) -> moderngl.VertexArray:
        """The skybox's attribute-less vertex array: one, following the program (there is
        one skybox program per output transform)."""
        if self._skybox_vao is None or self._skybox_vao.program is not program:
            if self._skybox_vao is not None:
                self._skybox_vao.release()
            self._skybox_vao = self.ctx.vertex_array(program, [])
        return self._skybox_vao

    def coverage_vertex_array(self, program) -> moderngl.VertexArray:
        """The coverage pass's attribute-less vertex array (its program is one, kept)."""
        if self._coverage_vao is None:
            self._coverage_vao = self.ctx.vertex_array(program, [])
        return self._coverage_vao

    def targets(self, spec: TargetSpec) -> Targets:
        """The render target of a spec, checked against the GL's limits and the render
        memory first; one the driver still refuses is the same 422 (server/gpu/limits.py)."""
        check_target(self.limits, spec, self.memory_bytes)
        dtype, float_depth = TARGET_DTYPES[spec.precision], spec.depth == "reversed_float"

        def make() -> Targets:
            try:
                return Targets(self.ctx, spec.width, spec.height, spec.samples, dtype, float_depth)
            except (moderngl.Error, RuntimeError) as exc:
                raise not_allocated(spec, exc) from None

        key = (spec.width, spec.height, spec.samples, dtype, float_depth)
        return self.cache.get_or_make("target", key, make, lambda _t: spec.target_bytes, release_targets)

    # Textures: the assets', and those made here.

    def image(self, asset_id: str) -> moderngl.Texture:
        return self.textures.image(self.assets, asset_id)

    def bump_normals(self, asset_id: str, strength: float) -> moderngl.Texture:
        return self.textures.bump_normals(self.assets, asset_id, strength)

    def cubemap(self, asset_id: str) -> moderngl.TextureCube:
        return self.textures.cubemap(self.assets, asset_id)

    def constant(self, rgb) -> moderngl.Texture:
        return self.textures.constant(rgb)

    def adopt_image(self, asset_id: str, pixels: np.ndarray) -> None:
        """An image made in this process (a baked map), already stored by the caller under
        ``asset_id``, as that asset's texture: a scene naming it reads no store here (unless
        the map is larger than the GPU cache, or evicted: then it is read as any asset)."""
        with self.job():
            self.textures.adopt(asset_id, pixels)

    def image_based(self, asset_id: str) -> Environment:
        """A cubemap's prefiltered levels and irradiance (made on the GPU the first time)."""
        return self.ibl.environment(asset_id, self.cubemap(asset_id), lambda: self.assets.cubemap(asset_id))

    def dfg(self) -> moderngl.Texture:
        return self.ibl.dfg()

    def toon_lut(self, table) -> moderngl.Texture:
        """The cel colour table as an N×1 float texture, nearest and clamped (made once per table)."""
        key = tuple(tuple(c) for c in table)

        def make() -> moderngl.Texture:
            tex = self.ctx.texture((len(key), 1), 3, np.asarray(key, dtype="f4").tobytes(), dtype="f4")
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            tex.repeat_x = tex.repeat_y = False  # clamp to edge
            return tex

        return self._toon_luts.get_or_make(key, make)

    def dummy(self, kind: str) -> moderngl.Texture | moderngl.TextureCube:
        """A 1×1 stand-in texture of a kind ("2d" or "cube") for a sampler with no map."""
        if kind not in self._dummies:
            texel = bytes([128, 128, 255])
            self._dummies[kind] = (
                self.ctx.texture((1, 1), 3, texel) if kind == "2d" else self.ctx.texture_cube((1, 1), 3, texel * 6)
            )
        return self._dummies[kind]
