"""SCENE.md's lighting equation, vectorised over points, in float64.

I = Σ_i [ k_a⊙I_a,i + f_spot,i · f_a,i · ( k_d⊙I_d,i · diffuse_i + k_s⊙I_s,i · spec_i ) ]

with a scene's ``conventions`` and spots' ``inner_cutoff_deg`` (docs/conventions.md) taken
from their definitions, not from the shaders.
"""

from __future__ import annotations

import math

import numpy as np

from server.reference.brdf import blinn_lobe, cel_color, ggx_material, ggx_specular, normalization, phong_lobe
from server.scene.schema import conventions_of


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1)


def distance_factor(c1: float, c2: float, c3: float, d: np.ndarray, clamp: bool = True) -> np.ndarray:
    """The lecture's distance factor f_a = min(1 / (c1 + c2 d + c3 d²), 1); without ``clamp`` 1 / (c1 + c2 d + c3 d²)."""
    with np.errstate(divide="ignore"):
        f = 1.0 / (c1 + c2 * d + c3 * d * d)
    return np.minimum(f, 1.0) if clamp else f


def distance_falloff(light, d: np.ndarray, clamp: bool = True) -> np.ndarray:
    """f(d) of a point or spot light, by its ``falloff`` form (docs/models.md):

    * lecture (none given): the light's attenuation, min(1 / (c1 + c2 d + c3 d²), 1);
    * windowed (Filament): clamp(1 − (d/r)⁴, 0, 1)² / max(d², 10⁻⁴);
    * decay (three.js): 1 / max(d^decay, 0.01), times clamp(1 − (d/distance)⁴, 0, 1)² when
      distance > 0 (0^0 = 1)."""
    d = np.asarray(d, dtype=np.float64)
    form = getattr(getattr(light, "falloff", None), "form", "lecture")
    if form == "lecture":
        a = light.attenuation
        return distance_factor(a.constant, a.linear, a.quadratic, d, clamp)
    reach = light.falloff.range if form == "windowed" else light.falloff.distance
    window = np.clip(1.0 - (d / reach) ** 4, 0.0, 1.0) ** 2 if reach > 0 else np.ones_like(d)
    if form == "windowed":
        return window / np.maximum(d * d, 1e-4)
    return window / np.maximum(np.power(d, light.falloff.decay), 0.01)


def spot_factor(minus_l_dot_d: np.ndarray, cutoff_deg: float, exponent: float, inner_cutoff_deg=None) -> np.ndarray:
    """max(−L·D, 0)^exponent inside the cone (angle ≤ cutoff), else 0; 0^0 = 1.  With an inner
    cutoff, times the soft edge clamp((cos θ − cos cutoff) / (cos inner − cos cutoff), 0, 1)."""
    cos_cutoff = math.cos(math.radians(cutoff_deg))
    inside = minus_l_dot_d >= cos_cutoff
    f = np.where(inside, np.power(np.maximum(minus_l_dot_d, 0.0), exponent), 0.0)
    if inner_cutoff_deg is not None:
        cos_inner = math.cos(math.radians(inner_cutoff_deg))
        f = f * np.clip((minus_l_dot_d - cos_cutoff) / (cos_inner - cos_cutoff), 0.0, 1.0)
    return f


def specular(lighting: str, n: np.ndarray, l: np.ndarray, v: np.ndarray, shininess: float, gate: bool = True) -> np.ndarray:
    """The lecture's highlight, nothing where N·L ≤ 0 unless ``gate`` is false (L = −V: −N
    stands in for H, as in the shaders: no highlight)."""
    n_dot_l = _dot(n, l)
    if lighting == "lambert":
        return np.zeros(n_dot_l.shape)
    lobes = {"phong": phong_lobe, "blinn_phong": blinn_lobe}
    if lighting not in lobes:
        raise ValueError(f"no reference for lighting {lighting!r}")
    lobe = lobes[lighting](n, l, v, shininess)
    return np.where(n_dot_l > 0.0, lobe, 0.0) if gate else lobe


def direct(scene, n, l, v, idif, ispec, albedo=None) -> np.ndarray:
    """One light's reflected colour before f_a·f_spot, per the scene's lighting model.
    ``albedo``: k_d per point (a diffuse texture's texels times k_d), else k_d."""
    mat = scene.material
    kd = np.asarray(mat.diffuse, dtype=np.float64) if albedo is None else albedo
    ks = np.asarray(mat.specular, dtype=np.float64)
    n_dot_l = _dot(n, l)
    cos = np.maximum(n_dot_l, 0.0)[..., None]
    model = scene.lighting
    if model in ("lambert", "phong", "blinn_phong"):
        spec = specular(model, n, l, v, mat.shininess, conventions_of(scene).specular_gate)
        return kd * idif * cos + ks * ispec * spec[..., None]
    if model in ("normalized_phong", "normalized_blinn_phong"):
        lobe = (phong_lobe if model == "normalized_phong" else blinn_lobe)(n, l, v, mat.shininess)
        c = normalization(model, mat.shininess)
        return (kd / math.pi * idif + ks * ispec * (c * lobe)[..., None]) * cos
    if model == "ggx":
        diffuse_color, f0, alpha = ggx_material(mat, kd)
        spec = ggx_specular(n, l, v, alpha, f0)
        return np.where(cos > 0, (diffuse_color / math.pi * idif + spec * ispec) * cos, 0.0)
    if model == "cel":
        tc = np.power(np.maximum(n_dot_l, 0.0), scene.cel.exponent)
        return cel_color(np.asarray(scene.cel.table, dtype=np.float64), tc, scene.cel.gradient) * idif
    raise ValueError(f"no reference for lighting {model!r}")


def shade(scene, p: np.ndarray, n: np.ndarray, albedo: np.ndarray | None = None, clamp: bool = True) -> np.ndarray:
    """Colour (..., 3), clamped to [0, 1], at world points ``p`` with unit normals ``n``;
    without ``clamp`` the radiance itself (for a scene's output transform)."""
    mat = scene.material
    if scene.lighting == "unlit":
        kd = np.asarray(mat.diffuse, dtype=np.float64) if albedo is None else albedo
        return np.clip(np.broadcast_to(kd, p.shape).copy(), 0.0, 1.0)
    ka = np.asarray(mat.ambient, dtype=np.float64)
    conv = conventions_of(scene)
    v = _unit(np.asarray(scene.camera.eye, dtype=np.float64) - p)
    total = np.zeros(p.shape[:-1] + (3,))
    for light in scene.lights:
        ia, idif, ispec = (np.asarray(c, dtype=np.float64) for c in (light.ambient, light.diffuse, light.specular))
        if light.type == "directional":
            l = np.broadcast_to(-_unit(np.asarray(light.direction, dtype=np.float64)), p.shape)
            factor = np.ones(p.shape[:-1])
        else:
            to_light = np.asarray(light.position, dtype=np.float64) - p
            d = np.linalg.norm(to_light, axis=-1)
            safe = np.where(d > 0, d, 1.0)[..., None]
            l = np.where(d[..., None] > 0, to_light / safe, n)
            factor = distance_falloff(light, d, conv.clamp_attenuation)
            if light.type == "spot":
                axis = _unit(np.asarray(light.direction, dtype=np.float64))
                factor = factor * spot_factor(_dot(-l, axis), light.cutoff_deg, light.exponent, light.inner_cutoff_deg)
        ambient = ka * ia * (factor[..., None] if conv.attenuate_ambient else 1.0)
        total += ambient + factor[..., None] * direct(scene, n, l, v, idif, ispec, albedo)
    return np.clip(total, 0.0, 1.0) if clamp else total
