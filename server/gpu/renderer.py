"""One scene -> pixels, in the render process that owns the GL context.

Per request: look up (or compile) the program, look up (or upload) the mesh, write the
uniforms, draw into a multisampled target, resolve, read back.  Programs, meshes,
vertex arrays and framebuffers are kept for the next request.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import moderngl
import numpy as np

from server.gpu.context import create_context, gl_info
from server.gpu.meshes import MeshCache
from server.gpu.textures import TextureCache
from server.gpu.uniforms import scene_uniforms, write_uniforms
from server.lru import LRU, release
from server.scene.schema import Scene
from server.shading.cache import ProgramCache
from server.shading.features import FeatureKey, OutlineKey, SkyboxKey

GL_TEXTURE_CUBE_MAP_SEAMLESS = 0x884F
# Texture units, one per sampler a program may have; only the scene's own are bound.
TOON_LUT_UNIT, DIFFUSE_UNIT, NORMAL_UNIT, ENVIRONMENT_UNIT = 0, 1, 2, 3


@dataclass
class RenderResult:
    pixels: np.ndarray  # (H, W, 3) uint8, row 0 at the top
    coverage: np.ndarray  # (H, W) float in [0, 1]: how much of each pixel the mesh covers
    timings_ms: dict[str, float] = field(default_factory=dict)
    compiled: bool = False
    key: FeatureKey | None = None
    samples: int = 0
    face_count: int = 0


class _Targets:
    """A colour + depth target of one size and sample count, with its resolve target."""

    def __init__(self, ctx: moderngl.Context, width: int, height: int, samples: int) -> None:
        size = (width, height)
        self.color = ctx.renderbuffer(size, components=4, samples=samples)
        self.depth = ctx.depth_renderbuffer(size, samples=samples)
        self.fbo = ctx.framebuffer(color_attachments=[self.color], depth_attachment=self.depth)
        self.resolved = None
        if samples:
            self.resolved_color = ctx.renderbuffer(size, components=4)
            self.resolved = ctx.framebuffer(color_attachments=[self.resolved_color])

    def release(self) -> None:
        for obj in (self.fbo, self.color, self.depth):
            obj.release()
        if self.resolved is not None:
            self.resolved.release()
            self.resolved_color.release()


class Renderer:
    def __init__(self, ctx: moderngl.Context | None = None, assets=None) -> None:
        self.ctx = ctx or create_context()
        self.info = gl_info(self.ctx)
        self.assets = assets
        self.programs = ProgramCache(self.ctx)
        self.programs.on_evict = self._forget_program
        self.meshes = MeshCache(self.ctx, assets)
        self.meshes.on_evict = self._forget_mesh
        self.textures = TextureCache(self.ctx)
        # Filter across cube faces (the lecture's GL_TEXTURE_CUBE_MAP_SEAMLESS).
        self.ctx.enable_direct(GL_TEXTURE_CUBE_MAP_SEAMLESS)
        self._skybox_vao: moderngl.VertexArray | None = None
        self._vaos: LRU[moderngl.VertexArray] = LRU(64, release)
        # Keep a few target sizes: a playground alternates between two or three.
        self._targets: LRU[_Targets] = LRU(4, release)
        self._toon_luts: LRU[moderngl.Texture] = LRU(16, release)

    def resources(self) -> dict[str, int]:
        """The GL objects this renderer holds, by kind (each cache is bounded)."""
        return {
            "programs": len(self.programs),
            "vertex_arrays": len(self._vaos) + (self._skybox_vao is not None),
            "meshes": len(self.meshes),
            "textures": len(self.textures) + len(self._toon_luts),
            "framebuffers": len(self._targets),
        }

    def _forget_program(self, key) -> None:
        for stale in [k for k in self._vaos if k[0] == key]:
            self._vaos.pop(stale).release()

    def _forget_mesh(self, mesh_key) -> None:
        """A mesh evicted from the mesh cache takes its vertex arrays with it."""
        for stale in [k for k in self._vaos if k[1] == mesh_key]:
            self._vaos.pop(stale).release()

    def _bind_textures(self, scene: Scene, key: FeatureKey, program) -> None:
        """Bind only the samplers the linked program really reads: the GLSL compiler drops
        one whose result cannot reach a pixel (a texture on a mesh with no lights, say)."""
        m = scene.material

        def bind(uniform: str, unit: int, texture) -> None:
            if uniform in program:
                texture().use(location=unit)
                program[uniform].value = unit

        if scene.lighting == "cel":
            bind("u_toon_lut", TOON_LUT_UNIT, lambda: self._toon_lut(scene.cel.table))
        if key.diffuse_map:
            bind("u_diffuse_map", DIFFUSE_UNIT, lambda: self.textures.image(self.assets, m.diffuse_map))
        if key.normal_map:
            bind("u_normal_map", NORMAL_UNIT, lambda: (
                self.textures.image(self.assets, m.normal_map.texture)
                if m.normal_map is not None
                else self.textures.bump_normals(self.assets, m.bump_map.texture, m.bump_map.strength)
            ))
        if key.environment:
            bind("u_environment", ENVIRONMENT_UNIT, lambda: self.textures.cubemap(self.assets, scene.environment.cubemap))

    def _toon_lut(self, table) -> moderngl.Texture:
        """The cel colour table as an N×1 float texture, nearest and clamped (made once per table)."""
        key = tuple(tuple(c) for c in table)

        def make() -> moderngl.Texture:
            tex = self.ctx.texture((len(key), 1), 3, np.asarray(key, dtype="f4").tobytes(), dtype="f4")
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            tex.repeat_x = tex.repeat_y = False  # clamp to edge
            return tex

        return self._toon_luts.get_or_make(key, make)

    def _vertex_array(self, key, program, mesh_key, gpu_mesh) -> moderngl.VertexArray:
        def make() -> moderngl.VertexArray:
            content = [(buf, fmt, name) for name, (buf, fmt) in gpu_mesh.buffers.items() if name in program]
            return self.ctx.vertex_array(program, content, index_buffer=gpu_mesh.index_buffer, index_element_size=4)

        return self._vaos.get_or_make((key, mesh_key), make)

    def _targets_for(self, width: int, height: int, samples: int) -> _Targets:
        return self._targets.get_or_make((width, height, samples), lambda: _Targets(self.ctx, width, height, samples))

    def render(self, scene: Scene) -> RenderResult:
        # Make this context current: a process may hold several (the tests do), and GL
        # calls go to whichever was made current last.
        with self.ctx:
            return self._render(scene)

    def _render(self, scene: Scene) -> RenderResult:
        ctx = self.ctx
        timings: dict[str, float] = {}
        t0 = time.perf_counter()
        key = FeatureKey.of(scene)
        program, compiled = self.programs.get(key)

        outline = skybox = None
        if key.outline:
            outline, outline_compiled = self.programs.get(OutlineKey())
            compiled = compiled or outline_compiled
        if key.skybox:
            skybox, skybox_compiled = self.programs.get(SkyboxKey())
            compiled = compiled or skybox_compiled
        t1 = time.perf_counter()
        timings["compile"] = (t1 - t0) * 1e3

        mesh_key, gpu_mesh = self.meshes.get(
            scene.mesh, flat=scene.shading == "flat", uv=key.uv, tangents=key.normal_map == "tangent"
        )
        vao = self._vertex_array(key, program, mesh_key, gpu_mesh)
        uniforms = scene_uniforms(scene)
        write_uniforms(program, uniforms)
        self._bind_textures(scene, key, program)

        # llvmpipe offers 4 samples at most; a request for more gets the most there is.
        samples = min(scene.msaa, self.info["max_samples"])
        targets = self._targets_for(scene.width, scene.height, samples)
        targets.fbo.use()
        ctx.viewport = (0, 0, scene.width, scene.height)
        ctx.enable_only(moderngl.DEPTH_TEST)
        r, g, b = (min(c, 1.0) for c in scene.background)
        targets.fbo.clear(r, g, b, 0.0, depth=1.0)
        if outline is not None:
            # The inverted hull first: back faces only, pushed out; the lit mesh then covers
            # all of it but the rim beyond the silhouette.
            hull_key, hull_mesh = self.meshes.get(scene.mesh, flat=False)
            write_uniforms(outline, uniforms)
            ctx.enable(moderngl.CULL_FACE)
            # A mirroring model matrix (negative determinant) turns the winding around.
            mirrored = np.linalg.det(np.asarray(uniforms["u_model"])[:3, :3]) < 0
            ctx.front_face = "cw" if mirrored else "ccw"
            ctx.cull_face = "front"
            self._vertex_array(OutlineKey(), outline, hull_key, hull_mesh).render(
                moderngl.TRIANGLES, vertices=hull_mesh.vertex_count
            )
            ctx.disable(moderngl.CULL_FACE)
        vao.render(moderngl.TRIANGLES, vertices=gpu_mesh.vertex_count)
        if skybox is not None:
            # After the mesh, where the depth buffer still holds the far plane.
            write_uniforms(skybox, uniforms)
            self.textures.cubemap(self.assets, scene.environment.cubemap).use(location=ENVIRONMENT_UNIT)
            skybox["u_environment"].value = ENVIRONMENT_UNIT  # the skybox always samples it
            ctx.depth_func = "<="
            if self._skybox_vao is None:
                self._skybox_vao = ctx.vertex_array(skybox, [])
            self._skybox_vao.render(moderngl.TRIANGLES, vertices=3)
            ctx.depth_func = "<"
        if targets.resolved is not None:
            ctx.copy_framebuffer(targets.resolved, targets.fbo)
        ctx.finish()
        t2 = time.perf_counter()
        timings["draw"] = (t2 - t1) * 1e3

        source = targets.resolved if targets.resolved is not None else targets.fbo
        raw = source.read(components=4, alignment=1)
        rgba = np.frombuffer(raw, dtype=np.uint8).reshape(scene.height, scene.width, 4)[::-1]
        t3 = time.perf_counter()
        timings["readback"] = (t3 - t2) * 1e3
        return RenderResult(
            pixels=np.ascontiguousarray(rgba[..., :3]),
            coverage=rgba[..., 3].astype(np.float64) / 255.0,
            timings_ms=timings,
            compiled=compiled,
            key=key,
            samples=samples,
            face_count=gpu_mesh.face_count,
        )
