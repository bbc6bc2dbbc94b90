"""A render as named passes over the GPU resources (server/gpu/resources.py).

Decision: :meth:`server.gpu.renderer.Renderer.render` is this sequence, each
step a function of its own:

1. :func:`programs_for`: the mesh's program (the scene's composed one, or the uber-shader),
   and the outline's and the skybox's where the scene has them (timed as "compile");
2. :func:`mesh_setup`: a student program checked against the interface, the mesh uploaded
   with the buffers the program reads, its vertex array, the uniforms and textures written
   (before the frame: prefiltering a cubemap the first time draws into targets of its own);
3. :func:`begin_frame`: the target of the size, samples and formats the scene asks for
   (a 422 naming the field where the GL or the render memory cannot hold it), cleared to
   the background and the far plane, the depth test (reversed Z or not);
4. :func:`outline_pass` (cel's inverted hull), :func:`mesh_pass`, :func:`skybox_pass`,
   and after a student's fragment stage :func:`coverage_pass`, inside the frame's clip
   convention (:meth:`Frame.clip`);
5. :func:`end_frame`: the multisampled target resolved; :func:`read_back`: its pixels, the
   coverage and the float image, averaged down from a supersampled target, each read in the
   image's row order straight into its own array (server/gpu/readback.py).

The passes measure (covered pixels: the alpha, which the built-in programs write 1 wherever
they draw, and the coverage pass makes the depth test's after a student's fragment stage);
what a measure means to a user (a warning) is the caller's to say (server/render/warnings.py).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import moderngl
import numpy as np

from server.gpu import interface
from server.gpu.binding import ENVIRONMENT_UNIT, write_scene, write_student
from server.gpu.depth import reversed_z_clip
from server.gpu.limits import TargetSpec
from server.gpu.meshes import GpuMesh
from server.gpu.readback import read_image
from server.gpu.resources import GPUResources, Targets
from server.gpu.uniforms import scene_uniforms, write_uniforms
from server.scene.schema import Scene
from server.shading.features import CoverageKey, FeatureKey, OutlineKey, ProgramKey, skybox_key
from server.shading.uber import UBER


@dataclass
class Programs:
    """The programs one render draws with."""

    key: ProgramKey  # the mesh program's cache key: the scene's FeatureKey, or UBER
    mesh: moderngl.Program
    outline: moderngl.Program | None
    skybox: moderngl.Program | None
    coverage: moderngl.Program | None  # after a student's fragment stage, whose alpha is its own
    compiled: bool  # any of them compiled for this render
    student: bool  # the mesh program runs a student's stage
    uber: bool  # the mesh program is the uber-shader: every buffer, switch and sampler


def programs_for(gpu: GPUResources, scene: Scene, key: FeatureKey, uber: bool = False) -> Programs:
    program_key = UBER if uber else key
    student = key.custom and not uber  # the uber-shader refuses student stages itself
    if student:
        interface.check_stages(key)
    program, compiled = gpu.program(program_key)
    outline = skybox = coverage = None
    if student and key.custom_fragment is not None:
        coverage, coverage_compiled = gpu.program(CoverageKey())
        compiled = compiled or coverage_compiled
    if key.outline:
        outline, outline_compiled = gpu.program(OutlineKey())
        compiled = compiled or outline_compiled
    if key.skybox:
        skybox, skybox_compiled = gpu.program(skybox_key(scene))
        compiled = compiled or skybox_compiled
    return Programs(program_key, program, outline, skybox, coverage, compiled, bool(student), uber)


@dataclass
class MeshDraw:
    vao: moderngl.VertexArray
    mesh: GpuMesh
    uniforms: dict[str, object]  # the scene's, for the outline and skybox passes
    # A mirroring model matrix (negative determinant) turns the triangles' winding around.
    mirrored: bool


def mesh_setup(gpu: GPUResources, scene: Scene, key: FeatureKey, programs: Programs) -> MeshDraw:
    program, uber = programs.mesh, programs.uber
    # A student's program is checked against the interface before anything is drawn.
    plan = interface.plan(program, key, scene) if programs.student else None
    needs = plan.buffers if plan is not None else set()
    mesh_key, gpu_mesh = gpu.mesh(
        scene.mesh, flat=scene.shading == "flat", uv=key.uv or uber or "a_uv" in needs,
        tangents=key.normal_map == "tangent" or uber or "a_tangent" in needs,
    )
    if plan is not None:
        interface.check_buffers(plan, gpu_mesh.buffers)
    vao = gpu.vertex_array(programs.key, program, mesh_key, gpu_mesh, plan.attributes if plan else None)
    if plan is not None and plan.own_uniforms_only:
        uniforms = scene_uniforms(scene)  # for the passes; the program gets its dialect's
        write_student(gpu, plan, program)
    else:
        uniforms = write_scene(gpu, scene, key, program, uber)
        if plan is not None:
            write_student(gpu, plan, program)
    mirrored = bool(np.linalg.det(np.asarray(uniforms["u_model"])[:3, :3]) < 0)
    return MeshDraw(vao, gpu_mesh, uniforms, mirrored)


@dataclass
class Frame:
    targets: Targets
    width: int  # of the target: the output's times the supersampling
    height: int
    supersample: int
    precision: str
    reversed_z: bool
    invert_rows: bool  # the GL reads rows top-first (server/gpu/readback.py)

    def clip(self):
        """The clip-space depth convention the passes draw in (reversed Z: [0, 1])."""
        return reversed_z_clip() if self.reversed_z else contextlib.nullcontext()


def begin_frame(gpu: GPUResources, scene: Scene, samples: int, mirrored: bool = False) -> Frame:
    """``mirrored``: the model mirrors, so its outside winds clockwise on screen; the frame's
    front face follows (the outline culls by it, a student's gl_FrontFacing reads it)."""
    ctx, q = gpu.ctx, scene.quality
    spec = TargetSpec.of(scene, samples)
    width, height, ss = spec.width, spec.height, spec.supersample
    reversed_z = q.depth == "reversed_float"
    targets = gpu.targets(spec)  # checked against the GL's limits and the render memory first
    targets.fbo.use()
    ctx.viewport = (0, 0, width, height)
    ctx.enable_only(moderngl.DEPTH_TEST)
    ctx.front_face = "cw" if mirrored else "ccw"
    r, g, b = (min(c, 1.0) for c in scene.background)
    # Reversed Z: the far plane is depth 0, and nearer means greater.
    far_depth, nearer = (0.0, ">") if reversed_z else (1.0, "<")
    targets.fbo.clear(r, g, b, 0.0, depth=far_depth)
    ctx.depth_func = nearer
    return Frame(targets, width, height, ss, q.precision, reversed_z, gpu.invert_rows)


def outline_pass(gpu: GPUResources, scene: Scene, frame: Frame, program, uniforms: dict) -> None:
    """The inverted hull, before the mesh: back faces only, pushed out; the lit mesh then
    covers all of it but the rim beyond the silhouette."""
    ctx, ss = gpu.ctx, frame.supersample
    if ss > 1:
        # The outline's width is in output pixels: s of them in the supersampled target.
        uniforms = dict(uniforms, u_viewport=(frame.width, frame.height), u_outline_width_px=scene.cel.outline.width_px * ss)
    hull_key, hull_mesh = gpu.mesh(scene.mesh, flat=False)
    write_uniforms(program, uniforms)
    ctx.enable(moderngl.CULL_FACE)
    ctx.cull_face = "front"  # front as begin_frame set it, for a mirrored model too
    gpu.vertex_array(OutlineKey(), program, hull_key, hull_mesh).render(moderngl.TRIANGLES, vertices=hull_mesh.vertex_count)
    ctx.disable(moderngl.CULL_FACE)


def mesh_pass(draw: MeshDraw) -> None:
    draw.vao.render(moderngl.TRIANGLES, vertices=draw.mesh.vertex_count)


def skybox_pass(gpu: GPUResources, scene: Scene, frame: Frame, program, uniforms: dict) -> None:
    """After the mesh, where the depth buffer still holds the far plane."""
    write_uniforms(program, uniforms)
    gpu.cubemap(scene.environment.cubemap).use(location=ENVIRONMENT_UNIT)
    program["u_environment"].value = ENVIRONMENT_UNIT  # the skybox always samples it
    gpu.ctx.depth_func = ">=" if frame.reversed_z else "<="
    gpu.skybox_vertex_array(program).render(moderngl.TRIANGLES, vertices=3)


def coverage_pass(gpu: GPUResources, frame: Frame, program) -> None:
    """Alpha 1 on every sample something was drawn on (its depth nearer than the far plane),
    the colour untouched: the coverage is the depth test's, not the alpha a student's
    fragment stage wrote (its 0 was read as an empty image)."""
    ctx, fbo = gpu.ctx, frame.targets.fbo
    program["u_far_ndc_z"].value = 0.0 if frame.reversed_z else 1.0
    ctx.depth_func = "!="
    fbo.color_mask, fbo.depth_mask = (False, False, False, True), False
    try:
        fbo.use()  # moderngl applies a framebuffer's masks when it is bound
        gpu.coverage_vertex_array(program).render(moderngl.TRIANGLES, vertices=3)
    finally:
        # The masks are the cached target's, which every later render would draw with.
        fbo.color_mask, fbo.depth_mask = (True, True, True, True), True
        fbo.use()


def end_frame(gpu: GPUResources, frame: Frame) -> None:
    """The depth test back to GL's default, the samples resolved, the drawing finished."""
    gpu.ctx.depth_func = "<"
    if frame.targets.resolved is not None:
        gpu.ctx.copy_framebuffer(frame.targets.resolved, frame.targets.fbo)
    gpu.ctx.finish()


@dataclass
class Image:
    pixels: np.ndarray  # (H, W, 3) uint8, row 0 at the top
    alpha: np.ndarray  # uint8 from an 8-bit target, float32 in [0, 1] otherwise
    linear: np.ndarray | None  # (H, W, 3) float32, for a float target or supersampling
    covered: float  # covered pixels: the coverage summed


def read_back(frame: Frame) -> Image:
    targets, ss = frame.targets, frame.supersample
    source = targets.resolved if targets.resolved is not None else targets.fbo
    eight_bit = frame.precision == "rgba8"
    rgb, alpha = read_image(source, frame.invert_rows, frame.height, frame.width, np.uint8 if eight_bit else np.float32)
    if eight_bit and ss == 1:
        return Image(rgb, alpha, None, float(alpha.sum(dtype=np.uint64)) / 255.0)
    if eight_bit:
        rgb, alpha = rgb.astype(np.float32) / 255.0, alpha.astype(np.float32) / 255.0
    # The shaders clamp, but blending of MSAA samples and the background may not.
    linear = np.clip(box_average(rgb, ss), 0.0, 1.0)
    alpha = np.clip(box_average(alpha[..., None], ss)[..., 0], 0.0, 1.0)
    pixels = np.round(linear * 255.0).astype(np.uint8)
    return Image(pixels, alpha, linear, float(alpha.sum(dtype=np.float64)))


def box_average(image: np.ndarray, s: int) -> np.ndarray:
    """Average s×s blocks: the supersampled target down to the output size.

    The s² slices summed in float64, 7× numpy's mean over the block axes at 1024²: the same
    float32, since the sum of s² 8-bit or half-float values is exact in float64 in any order."""
    if s == 1:
        return image
    h, w, c = image.shape
    blocks = image.reshape(h // s, s, w // s, s, c)
    total = blocks[:, 0, :, 0].astype(np.float64)
    for i, j in ((i, j) for i in range(s) for j in range(s) if i or j):
        total += blocks[:, i, :, j]
    total /= s * s
    return total.astype(np.float32)
