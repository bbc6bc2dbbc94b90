"""Image-based lighting's precomputed parts (docs/models.md, "Image-based lighting"), each
made once and kept:

* the **DFG table** (A, B)(N·V, roughness) of the split sum, specular ≈ prefiltered ·
  (f0·A + B), computed once per process in float64 (``dfg_table``) with the BRDF of the
  direct lights (GGX D, height-correlated Smith V, Schlick F with F_c = (1 − V·H)⁵):
  A = E[(1 − F_c)·w], B = E[F_c·w], w = V·4(N·L)(V·H)/(N·H) over half vectors drawn from
  D(h)(N·H) (Karis 2013; Filament's DFG with its V), by a product quadrature;
* the **prefiltered radiance** of a cubemap at PREFILTER_LEVELS roughnesses r_l = l/(L − 1):
  level 0 is the cubemap itself (a mirror), each other level a cube of its own, as large as
  its lobe needs, rendered on the GPU by shaders/ibl_prefilter.frag (GGX importance sampling
  with N = V = R, filtered from the source's mipmaps); kept per (cubemap, size);
* the **irradiance** as order-2 spherical harmonics of the cubemap's texels (Ramamoorthi &
  Hanrahan 2001: E(n) = Σ Â_l L_lm Y_lm(n), Â = π, 2π/3, π/4), per cubemap, in float64.

moderngl 5.13 cannot write a cube's mip levels, hence one cube per level and two of them
bound at once, the CPU giving the weight between the two levels around the material's
roughness (``prefilter_levels``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import moderngl
import numpy as np

from server.gpu.memory import GpuCache, texture_bytes
from server.shading.features import PrefilterKey

DFG_SIZE = 64
DFG_NODES, DFG_TURNS = 64, 17
PREFILTER_LEVELS = 9
# The prefiltered cubes are at most this large (the levels above 0 are blurred by at least
# roughness 1/8, 1.8°, over two texels of a 128² face).
PREFILTER_MAX_SIZE = 128
PREFILTER_MIN_SIZE = 8
PREFILTER_SAMPLES = 128
# Filtered importance sampling's bias: Colbert & Křivánek add 1 level (GPU Gems 3, eq. 13); measured
# against the reference, 0 is closer at every roughness (0.41 vs 0.53/255 RMS at 0.125, N·V > 0.87).
PREFILTER_LOD_BIAS = 0.0
MIN_ROUGHNESS = 0.045  # the material's floor, as for the direct lights (server/gpu/uniforms.py)


def level_roughness(level: int) -> float:
    return level / (PREFILTER_LEVELS - 1)


def prefilter_levels(roughness: float) -> tuple[int, int, float]:
    """(lower level, upper level, weight of the upper) around a perceptual roughness."""
    x = min(max(roughness, 0.0), 1.0) * (PREFILTER_LEVELS - 1)
    lo = min(int(math.floor(x)), PREFILTER_LEVELS - 2)
    return lo, lo + 1, x - lo


def level_size(level: int, base: int) -> int:
    """A level's face size: about 8 texels per radian of the lobe's α, a power of two within
    limits (128 for roughness ≤ 0.25, 8 at roughness 1)."""
    alpha = level_roughness(level) ** 2
    want = 2 ** math.ceil(math.log2(8.0 / alpha)) if alpha > 0 else base
    return int(min(base, max(PREFILTER_MIN_SIZE, want)))


@lru_cache(maxsize=2)
def dfg_table(size: int = DFG_SIZE, nodes: int = DFG_NODES, turns: int = DFG_TURNS) -> np.ndarray:
    """(size, size, 2) float64: row = perceptual roughness j/(size − 1) (floored at 0.045),
    column = N·V i/(size − 1) (at least 1e-4, as in the shaders); (A, B) in the last axis.

    A product rule over the half vector drawn from D(h)(N·H), h = h(u, φ): Gauss–Legendre in
    u (``nodes``), the trapezoid rule in φ over [0, π] (the integrand is even in φ; ``turns``
    points).  Measured against energy.py's quadrature, A + B is within 0.4/255 everywhere."""
    n_dot_v = np.maximum(np.linspace(0.0, 1.0, size), 1e-4)[None, :, None]
    alpha = (np.maximum(np.linspace(0.0, 1.0, size), MIN_ROUGHNESS) ** 2)[:, None, None]
    x, wx = np.polynomial.legendre.leggauss(nodes)
    phi_w = np.full(turns, 1.0 / (turns - 1))
    phi_w[[0, -1]] *= 0.5
    u = np.repeat(0.5 * (x + 1.0), turns)[None, None, :]
    weight = np.outer(0.5 * wx, phi_w).ravel()[None, None, :]
    cos_phi = np.tile(np.cos(np.linspace(0.0, math.pi, turns)), nodes)[None, None, :]
    a2 = alpha * alpha
    cos_h = np.sqrt((1.0 - u) / (1.0 + (a2 - 1.0) * u))
    sin_h = np.sqrt(np.maximum(1.0 - cos_h * cos_h, 0.0))
    # V = (sin θv, 0, cos θv), N = +z; H at (θh, φ).
    sin_v = np.sqrt(1.0 - n_dot_v * n_dot_v)
    v_dot_h = sin_v * sin_h * cos_phi + n_dot_v * cos_h
    n_dot_l = 2.0 * v_dot_h * cos_h - n_dot_v
    ok = (n_dot_l > 0) & (v_dot_h > 0)
    nl = np.maximum(n_dot_l, 0.0)
    vis = 0.5 / (nl * np.sqrt(n_dot_v * n_dot_v * (1 - a2) + a2) + n_dot_v * np.sqrt(nl * nl * (1 - a2) + a2))
    w = np.where(ok, vis * 4.0 * nl * np.maximum(v_dot_h, 0.0) / cos_h, 0.0) * weight
    fc = (1.0 - np.clip(v_dot_h, 0.0, 1.0)) ** 5
    return np.stack([np.sum((1.0 - fc) * w, axis=-1), np.sum(fc * w, axis=-1)], axis=-1)


def _texel_solid_angles(size: int, rows: slice = slice(None)) -> np.ndarray:
    """(rows, size) exact solid angle of each texel of a cube face (all rows by default)."""
    edges = np.linspace(-1.0, 1.0, size + 1)

    def area(x, y):
        return np.arctan2(x * y, np.sqrt(x * x + y * y + 1.0))

    r = range(size)[rows]
    x0, x1 = edges[None, :-1], edges[None, 1:]
    y0, y1 = edges[r.start:r.stop][:, None], edges[r.start + 1:r.stop + 1][:, None]
    return area(x1, y1) - area(x0, y1) - area(x1, y0) + area(x0, y0)


def _face_rows(face: int, rows: slice, size: int) -> np.ndarray:
    """(rows, size, 3) unit directions through those texel centres of one face: the rows
    of server/assets/builtin.py's ``face_directions``, without making all six faces."""
    c = (np.arange(size) + 0.5) / size * 2 - 1
    t, s = np.meshgrid(c[rows], c, indexing="ij")
    one = np.ones_like(s)
    d = [
        (one, -t, -s), (-one, -t, s), (s, one, t), (s, -one, -t), (s, -t, one), (-s, -t, -one),
    ][face]
    d = np.stack(d, -1)
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


# Texels per block of the irradiance's sum: its float64 temporaries stay near 40 MB for a
# 4096² cubemap (all at once they were about 12 GB).
SH_BLOCK_TEXELS = 1 << 18
# Larger faces are box-filtered to about this size first: order-2 harmonics are far
# smoother than its texels (measured against the full sum over the 1024² sky and 512² and
# 1024² noise cubes: E/π within 0.0011/255), and a 4096² cubemap's sum took 33 s unfiltered.
SH_MAX_SIZE = 256


def _sh_box(size: int) -> int:
    """The box width that brings a face to about SH_MAX_SIZE (1: the face as it is)."""
    want = -(-size // SH_MAX_SIZE)
    for k in range(want, 2 * want + 1):
        if size % k == 0:
            return k
    return 1  # a size with no divisor near: summed at full resolution, in blocks


def _box_filtered(faces: np.ndarray, k: int) -> np.ndarray:
    """(6, n, n, 3) float64 means of k × k texels, in 0–255, one face at a time."""
    n = faces.shape[1] // k
    out = np.empty((6, n, n, 3))
    for face in range(6):
        out[face] = faces[face].reshape(n, k, n, k, 3).sum(axis=(1, 3), dtype=np.uint32) / (k * k)
    return out


# Y_lm's constants for 1, y, z, x, xy, yz, 3z² − 1, xz, x² − y², and each band's Â_l.
_SH_CONSTANTS = np.array([
    0.5 / math.sqrt(math.pi), *[math.sqrt(3 / (4 * math.pi))] * 3, *[math.sqrt(15 / (4 * math.pi))] * 2,
    math.sqrt(5 / (16 * math.pi)), math.sqrt(15 / (4 * math.pi)), math.sqrt(15 / (16 * math.pi)),
])
_SH_BAND = np.array([0, 1, 1, 1, 2, 2, 2, 2, 2])
_A_HAT = np.array([math.pi, 2.0 * math.pi / 3.0, math.pi / 4.0])


def _sh_basis(d: np.ndarray) -> np.ndarray:
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([np.ones_like(x), y, z, x, x * y, y * z, 3 * z * z - 1, x * z, x * x - y * y], axis=-1)


def irradiance_sh(faces: np.ndarray) -> np.ndarray:
    """(9, 3) coefficients c_i with E(n)/π = Σ c_i·basis_i(n) for the cubemap's texels
    (uint8 /255), the basis 1, y, z, x, xy, yz, 3z² − 1, xz, x² − y²; summed in blocks of
    rows, so that memory does not grow with the cubemap's size; a face over SH_MAX_SIZE is
    box-filtered to about that first."""
    k = _sh_box(faces.shape[1])
    if k > 1:
        faces = _box_filtered(faces, k)
    size = faces.shape[1]
    step = max(1, SH_BLOCK_TEXELS // size)
    l_lm = np.zeros((9, 3))  # ∫ L Y_lm dω
    for face in range(6):
        for r0 in range(0, size, step):
            rows = slice(r0, min(r0 + step, size))
            radiance = faces[face, rows].reshape(-1, 3).astype(np.float64) / 255.0
            y = _sh_basis(_face_rows(face, rows, size).reshape(-1, 3)) * _SH_CONSTANTS  # Y_lm(ω)
            l_lm += (y * _texel_solid_angles(size, rows).reshape(-1, 1)).T @ radiance
    return l_lm * (_A_HAT[_SH_BAND] * _SH_CONSTANTS / math.pi)[:, None]


def irradiance_from_sh(coefficients: np.ndarray, n: np.ndarray) -> np.ndarray:
    """E(n)/π (..., 3) from ``irradiance_sh``'s coefficients, as the shader evaluates it."""
    return np.maximum(_sh_basis(n) @ coefficients, 0.0)


@dataclass
class Environment:
    """A cubemap's image-based lighting: the cubes of levels 1 … L − 1 (level 0 is the
    cubemap itself) and its irradiance's coefficients."""

    levels: list[moderngl.TextureCube]
    sh: np.ndarray
    size: int

    @property
    def nbytes(self) -> int:
        return sum(texture_bytes(t, faces=6) for t in self.levels)

    def release(self) -> None:
        for t in self.levels:
            t.release()


KIND = "environment"


class IBLCache:
    """Per render process: the DFG table's texture, and each cubemap's Environment (entries
    of the byte-bounded GPU cache, server/gpu/memory.py).  Prefiltering draws, so it starts
    and ends in the known GL state (server/gpu/state.py) and restores nothing."""

    def __init__(self, ctx: moderngl.Context, programs, cache: GpuCache, state) -> None:
        self.ctx = ctx
        self.programs = programs
        self.cache = cache
        self.state = state
        self._dfg: moderngl.Texture | None = None
        self.prefilter_ms: dict[tuple, float] = {}

    def __len__(self) -> int:
        return self.cache.count(KIND) + (self._dfg is not None)

    def dfg(self) -> moderngl.Texture:
        if self._dfg is None:
            table = np.ascontiguousarray(dfg_table(), dtype="f4")
            tex = self.ctx.texture((DFG_SIZE, DFG_SIZE), 2, table.tobytes(), dtype="f4")
            tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            tex.repeat_x = tex.repeat_y = False
            self._dfg = tex
        return self._dfg

    def environment(self, asset_id: str, source: moderngl.TextureCube, faces) -> Environment:
        """``faces()``: the cubemap's (6, n, n, 3) uint8 texels, read only to make one."""
        size = min(source.size[0], PREFILTER_MAX_SIZE)
        return self.cache.get_or_make(
            KIND, (asset_id, size), lambda: self._make(source, faces(), size), lambda e: e.nbytes, Environment.release
        )

    def _make(self, source: moderngl.TextureCube, faces: np.ndarray, base: int) -> Environment:
        import time

        t0 = time.perf_counter()
        program, _ = self.programs.get(PrefilterKey())
        self.state.reset()  # no depth test, culling or blending; our framebuffer bound
        source.use(location=0)
        program["u_source"].value = 0
        program["u_source_texel_solid_angle"].value = 4.0 * math.pi / (6.0 * source.size[0] ** 2)
        program["u_lod_bias"].value = PREFILTER_LOD_BIAS
        program["u_samples"].value = PREFILTER_SAMPLES
        vao = self.ctx.vertex_array(program, [])
        levels = []
        for level in range(1, PREFILTER_LEVELS):
            size = level_size(level, base)
            program["u_size"].value = float(size)
            program["u_alpha"].value = max(level_roughness(level), MIN_ROUGHNESS) ** 2
            color = self.ctx.renderbuffer((size, size), components=4, dtype="f4")
            fbo = self.ctx.framebuffer(color_attachments=[color])
            fbo.use()
            self.ctx.viewport = (0, 0, size, size)
            faces_out = []
            for face in range(6):
                program["u_face"].value = face
                vao.render(moderngl.TRIANGLES, vertices=3)
                rgba = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype="f4").reshape(size, size, 4)
                faces_out.append(np.ascontiguousarray(rgba[..., :3]))
            fbo.release()
            color.release()
            cube = self.ctx.texture_cube((size, size), 3, None, dtype="f4")
            for face, data in enumerate(faces_out):
                cube.write(face, data.tobytes())
            cube.filter = (moderngl.LINEAR, moderngl.LINEAR)
            levels.append(cube)
        vao.release()
        self.state.reset()  # its framebuffers are gone: bind ours, never a previous one
        self.prefilter_ms[base] = (time.perf_counter() - t0) * 1e3
        return Environment(levels, irradiance_sh(faces), base)
