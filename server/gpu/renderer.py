"""One scene -> pixels, in the render process that owns the GL context.

Decision: the renderer is small.  The GL objects kept from one request to the
next (programs, meshes, textures, vertex arrays, targets) are one
:class:`~server.gpu.resources.GPUResources`; a render is the named passes of
server/gpu/passes.py in order (programs, mesh setup, frame, outline, mesh, skybox, resolve,
read back); the bake (server/gpu/bake.py) draws on the same resources.  A
:class:`RenderResult` carries measures only (covered pixels, triangles, the feature key):
the warnings a user sees are the reporting caller's (server/render/warnings.py).

``programs``, ``meshes``, ``textures`` and ``ibl`` are the resources' caches, read by the
GLSL harness, the benches and the tests.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import moderngl
import numpy as np

from server.encode import encode_png
from server.gpu.context import create_context
from server.gpu.passes import (
    begin_frame, coverage_pass, end_frame, mesh_pass, mesh_setup, outline_pass, programs_for, read_back, skybox_pass,
)
from server.gpu.resources import GPUResources
from server.scene.schema import Scene
from server.shading.features import FeatureKey


@dataclass
class RenderResult:
    pixels: np.ndarray  # (H, W, 3) uint8, row 0 at the top
    # (H, W) alpha: uint8 (255 = covered) from an 8-bit target, float32 in [0, 1] otherwise.
    alpha: np.ndarray
    # (H, W, 3) float32 in [0, 1] before 8-bit rounding, for a float target or supersampling.
    linear: np.ndarray | None = None
    timings_ms: dict[str, float] = field(default_factory=dict)
    compiled: bool = False
    key: FeatureKey | None = None
    samples: int = 0
    face_count: int = 0
    # Covered pixels (coverage summed), and those per triangle of the mesh.
    covered: float = 0.0
    pixels_per_triangle: float = 0.0

    @property
    def coverage(self) -> np.ndarray:
        """(H, W) float64 in [0, 1]: how much of each pixel the mesh covers (made on demand:
        at 2048² the float copy costs more than the draw's readback)."""
        if self.alpha.dtype == np.uint8:
            return self.alpha.astype(np.float64) / 255.0
        return self.alpha.astype(np.float64)

    @property
    def color(self) -> np.ndarray:
        """(H, W, 3) in [0, 1], as exact as the render has it: the float image, else the 8 bits."""
        return self.linear if self.linear is not None else self.pixels / 255.0

    def channels(self, bits: int) -> np.ndarray:
        """The image at 8 or 16 bits per channel: round((2^bits − 1) · c)."""
        if bits == 8:
            return self.pixels
        return np.round(np.clip(self.color, 0.0, 1.0) * 65535.0).astype(np.uint16)

    def png(self, bits: int) -> bytes:
        """The PNG a scene asks for (quality.png_bits: 8 or 16 bits per channel)."""
        return encode_png(self.channels(bits))


def _of_gpu(name: str) -> property:
    """A read-only attribute of the renderer that is its GPU resources'."""
    return property(lambda self: getattr(self.gpu, name), doc=f"the GPU resources' {name}")


class Renderer:
    def __init__(self, ctx: moderngl.Context | None = None, assets=None, uber: bool = False,
                 cache_bytes: int | None = None, memory_bytes: int | None = None) -> None:
        # uber: draw with the one all-features program instead of the scene's composed one,
        # for the comparison in bench/uber.py (server/shading/uber.py); never in the service.
        # cache_bytes, memory_bytes: the GPU cache's bound and the render process's memory
        # limit (default: the settings', SHADEPLAY_GPU_CACHE_MB and SHADEPLAY_RENDER_MEMORY_MB).
        self.uber = uber
        self.gpu = GPUResources(ctx or create_context(), assets, cache_bytes, memory_bytes)

    # The resources' own, for the GLSL harness, the benches and the tests.
    ctx = _of_gpu("ctx")
    info = _of_gpu("info")
    assets = _of_gpu("assets")
    programs = _of_gpu("programs")
    meshes = _of_gpu("meshes")
    textures = _of_gpu("textures")
    ibl = _of_gpu("ibl")
    cache = _of_gpu("cache")

    def resources(self) -> dict[str, int]:
        """The GL objects this renderer holds, by kind (each cache is bounded)."""
        return self.gpu.counts()

    def render(self, scene: Scene) -> RenderResult:
        # A job: this context made current (a process may hold several, the tests do, and GL
        # calls go to whichever was made current last), from the known GL state.
        with self.gpu.job():
            return self._render(scene)

    def _render(self, scene: Scene) -> RenderResult:
        gpu, timings = self.gpu, {}
        t0 = time.perf_counter()
        key = FeatureKey.of(scene)
        programs = programs_for(gpu, scene, key, self.uber)
        t1 = time.perf_counter()
        timings["compile"] = (t1 - t0) * 1e3
        draw = mesh_setup(gpu, scene, key, programs)
        # llvmpipe offers 4 samples at most; a request for more gets the most there is.
        samples = min(scene.msaa, gpu.info["max_samples"])
        frame = begin_frame(gpu, scene, samples, draw.mirrored)
        with frame.clip():
            if programs.outline is not None:
                outline_pass(gpu, scene, frame, programs.outline, draw.uniforms)
            mesh_pass(draw)
            if programs.skybox is not None:
                skybox_pass(gpu, scene, frame, programs.skybox, draw.uniforms)
            if programs.coverage is not None:
                coverage_pass(gpu, frame, programs.coverage)
        end_frame(gpu, frame)
        t2 = time.perf_counter()
        timings["draw"] = (t2 - t1) * 1e3
        image = read_back(frame)
        timings["readback"] = (time.perf_counter() - t2) * 1e3
        faces = draw.mesh.face_count
        return RenderResult(
            pixels=image.pixels, alpha=image.alpha, linear=image.linear, timings_ms=timings,
            compiled=programs.compiled, key=key, samples=samples, face_count=faces,
            covered=image.covered, pixels_per_triangle=image.covered / max(faces, 1),
        )
