"""What this GL can allocate, and a scene's render target checked against it before it is.

Decision: a target the GL cannot make is the scene's problem, a 422 naming the
field, never a 502.  Before allocating, the target's side (width × quality.supersample)
is checked against GL_MAX_RENDERBUFFER_SIZE, GL_MAX_TEXTURE_SIZE and GL_MAX_VIEWPORT_DIMS,
its sample count against what its formats offer (glGetInternalformativ's GL_SAMPLES for
the colour and depth formats, within GL_MAX_SAMPLES and GL_MAX_COLOR_TEXTURE_SAMPLES), and
its bytes (attachments, resolve target and readback) against the render process's memory
limit (SHADEPLAY_RENDER_MEMORY_MB).  A driver can still refuse what no query announces:
llvmpipe completes no multisampled attachment over 512 MiB a sample (a 4096² scene with
msaa 2, supersample 2 and rgba32f: 8192² × 16 bytes), so a framebuffer that cannot be made
is turned into the same 422 (``not_allocated``).
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from functools import lru_cache

import moderngl

from server.errors import ShadeplayError, invalid
from server.gpu.memory import target_bytes

MiB = 1024 * 1024
GL_RENDERBUFFER = 0x8D41
GL_SAMPLES = 0x80A9
GL_NUM_SAMPLE_COUNTS = 0x9380
# The internal formats of quality.precision's targets and of the two depth buffers.
FORMATS = {"rgba8": 0x8058, "rgba16f": 0x881A, "rgba32f": 0x8814}
DEPTH_FORMATS = {"unorm24": 0x81A6, "reversed_float": 0x8CAC}
COLOR_BYTES = {"rgba8": 4, "rgba16f": 8, "rgba32f": 16}
_LIMIT_NAMES = (
    "GL_MAX_RENDERBUFFER_SIZE", "GL_MAX_TEXTURE_SIZE", "GL_MAX_CUBE_MAP_TEXTURE_SIZE", "GL_MAX_VIEWPORT_DIMS",
    "GL_MAX_SAMPLES", "GL_MAX_COLOR_TEXTURE_SAMPLES", "GL_MAX_DEPTH_TEXTURE_SAMPLES", "GL_MAX_INTEGER_SAMPLES",
    "GL_MAX_FRAMEBUFFER_SAMPLES",
)


@lru_cache(maxsize=1)
def _get_internalformativ():
    egl = ctypes.CDLL("libEGL.so.1")
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    pointer = egl.eglGetProcAddress(b"glGetInternalformativ")
    if not pointer:
        return None
    u, i = ctypes.c_uint, ctypes.c_int
    return ctypes.CFUNCTYPE(None, u, u, u, i, ctypes.POINTER(i))(pointer)


def format_samples(internal_format: int) -> int:
    """The most samples a renderbuffer of this format may have (GL 4.2's query), or -1 where
    the GL cannot say (then GL_MAX_SAMPLES is all there is)."""
    query = _get_internalformativ()
    if query is None:
        return -1
    count = ctypes.c_int(0)
    query(GL_RENDERBUFFER, internal_format, GL_NUM_SAMPLE_COUNTS, 1, ctypes.byref(count))
    if count.value <= 0:
        return 0
    counts = (ctypes.c_int * count.value)()
    query(GL_RENDERBUFFER, internal_format, GL_SAMPLES, count.value, counts)
    return max(counts)


def gl_limits(ctx: moderngl.Context) -> dict:
    """The context's limits by GL name (as ints; the viewport's as [w, h]), and the samples
    each target format offers.  The context must be current."""
    out = {}
    for name in _LIMIT_NAMES:
        value = ctx.info.get(name)
        if value is not None:
            out[name] = [int(v) for v in value] if isinstance(value, tuple) else int(value)
    out["samples_by_format"] = {name: format_samples(f) for name, f in {**FORMATS, **DEPTH_FORMATS}.items()}
    return out


@dataclass(frozen=True)
class TargetSpec:
    """The render target a scene asks for."""

    width: int  # of the target: the output's times supersample
    height: int
    samples: int
    precision: str
    depth: str
    supersample: int

    @classmethod
    def of(cls, scene, samples: int) -> "TargetSpec":
        q = scene.quality
        return cls(scene.width * q.supersample, scene.height * q.supersample, samples, q.precision, q.depth, q.supersample)

    @property
    def target_bytes(self) -> int:
        return target_bytes(self.width, self.height, self.samples, COLOR_BYTES[self.precision])

    @property
    def bytes(self) -> int:
        """The target and its readback: the read pixels, and, for a float or supersampled
        read, the float64 average and float32 image of the output's size."""
        read = self.width * self.height * COLOR_BYTES[self.precision]
        averaged = 0 if self.precision == "rgba8" and self.supersample == 1 else 12 * 4 * self.width * self.height // self.supersample**2
        return self.target_bytes + read + averaged

    def describe(self) -> str:
        samples = f" with {self.samples} samples" if self.samples else ""
        return f"the {self.width} × {self.height} {self.precision} target{samples}"


def _side_field(spec: TargetSpec, axis: str) -> list[str]:
    return ["quality", "supersample"] if spec.supersample > 1 else [axis]


def _blame(spec: TargetSpec) -> list[str]:
    """The field whose lowering helps most: supersampling multiplies bytes by s², MSAA by
    its samples, a float target by 2 or 4."""
    if spec.supersample > 1:
        return ["quality", "supersample"]
    if spec.samples:
        return ["msaa"]
    if spec.precision != "rgba8":
        return ["quality", "precision"]
    return ["width"]


def check_target(limits: dict, spec: TargetSpec, memory_bytes: int | None) -> None:
    """Raise the 422 that names the field, before anything is allocated."""
    sides = {
        "GL_MAX_RENDERBUFFER_SIZE": (limits.get("GL_MAX_RENDERBUFFER_SIZE"),) * 2,
        "GL_MAX_TEXTURE_SIZE": (limits.get("GL_MAX_TEXTURE_SIZE"),) * 2,
        "GL_MAX_VIEWPORT_DIMS": tuple(limits.get("GL_MAX_VIEWPORT_DIMS") or (None, None)),
    }
    for name, (most_w, most_h) in sides.items():
        for axis, side, most in (("width", spec.width, most_w), ("height", spec.height, most_h)):
            if most is not None and side > most:
                times = f" × supersample {spec.supersample}" if spec.supersample > 1 else ""
                raise invalid(_side_field(spec, axis), (
                    f"{axis} {side // spec.supersample}{times} = {side} pixels is over this GL's limit of {most} "
                    f"({name}); lower it so that the rendered {axis} is at most {most}"
                ))
    by_format = limits.get("samples_by_format", {})
    for kind, fmt in (("precision", spec.precision), ("depth", spec.depth)):
        most = by_format.get(fmt, -1)
        if spec.samples and most >= 0 and spec.samples > most:
            raise invalid(["msaa"], (
                f"msaa {spec.samples} is over the {most} samples this GL offers for a quality.{kind} "
                f'"{fmt}" target (GL_SAMPLES of the format; GL_MAX_SAMPLES is {limits.get("GL_MAX_SAMPLES")})'
            ))
    if memory_bytes is not None and spec.bytes > memory_bytes:
        raise memory_exceeded(spec, f"over the render process's memory limit of {memory_bytes // MiB} MiB (SHADEPLAY_RENDER_MEMORY_MB)")


def memory_exceeded(spec: TargetSpec, why: str) -> ShadeplayError:
    path = ".".join(_blame(spec))
    return ShadeplayError(
        "render_memory_exceeded",
        f"{path}: {spec.describe()} needs {spec.bytes / MiB:.0f} MiB with its depth, resolve and readback, {why}; "
        "lower quality.supersample, msaa, quality.precision or the size",
        loc=_blame(spec),
    )


def not_allocated(spec: TargetSpec, exc: Exception) -> ShadeplayError:
    """A framebuffer the driver would not make, though every limit the GL announces allowed it."""
    reason = str(exc).strip().splitlines()[-1] if str(exc).strip() else "the driver refused it"
    reason = reason.replace("the framebuffer is not complete", "the framebuffer was incomplete")
    return memory_exceeded(spec, f"more than this GL would allocate ({reason})")
