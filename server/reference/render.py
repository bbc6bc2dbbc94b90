"""The reference image of a scene: one float64 colour per pixel centre."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from server.geometry.primitives import build
from server.reference.camera import primary_rays
from server.reference.lighting import shade
from server.reference.raycast import sphere_hits, triangle_hits
from server.reference.transform import linear_part, normals_to_world, to_world
from server.shading.glossy import lobe_exponent

# The glossy lobe's quadrature: 48² stratified directions per point (docs/tradeoff.md).
GLOSSY_STRATA = 48


@dataclass
class ReferenceImage:
    color: np.ndarray  # (H, W, 3) float64 in [0, 1]; the background where nothing is hit
    mask: np.ndarray  # (H, W) bool: the ray through the pixel centre hits the surface
    face: np.ndarray | None = None  # (H, W) triangle index, -1 for none (mesh geometry)
    bary: np.ndarray | None = None  # (H, W, 3) barycentrics in that triangle
    points: np.ndarray | None = None  # (H, W, 3) world position of the hit
    normals: np.ndarray | None = None  # (H, W, 3) unit world normal there (analytic geometry)

    def quantized(self) -> np.ndarray:
        """8-bit output as SCENE.md defines it: round(255 · c)."""
        return np.round(self.color * 255.0)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-300)


def sphere_uv_frame(obj: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """UV of unit-sphere points (u = 0.5 + atan2(x, z)/2π, v = 0.5 + asin(y)/π) and the
    analytic directions ∂P/∂u, ∂P/∂v there (object space)."""
    phi = np.arctan2(obj[..., 0], obj[..., 2])
    lat = np.arcsin(np.clip(obj[..., 1], -1, 1))
    uv = np.stack([0.5 + phi / (2 * np.pi), 0.5 + lat / np.pi], axis=-1)
    dpdu = np.stack([np.cos(phi), np.zeros_like(phi), -np.sin(phi)], axis=-1)
    dpdv = np.stack([-np.sin(lat) * np.sin(phi), np.cos(lat), -np.sin(lat) * np.cos(phi)], axis=-1)
    return uv, dpdu, dpdv


def _surface_detail(scene, obj, normals, textures):
    """k_d per point and the perturbed normal, from the scene's maps evaluated as the
    functions ``textures`` gives for their ids (uv -> rgb in [0, 1])."""
    m = scene.material
    albedo = None
    if m.diffuse_map is None and m.normal_map is None and m.bump_map is None:
        return albedo, normals
    uv, dpdu, _ = sphere_uv_frame(obj)
    if m.diffuse_map is not None:
        albedo = np.asarray(m.diffuse, dtype=np.float64) * textures[m.diffuse_map](uv)
    if m.normal_map is not None:
        n_map = textures[m.normal_map.texture](uv) * 255.0 / 127.0 - 128.0 / 127.0  # the shaders' decoding
        a = linear_part(scene.model)
        if m.normal_map.space == "tangent":
            t = dpdu @ a.T  # a surface direction moves with M
            t = _unit(t - normals * np.sum(normals * t, axis=-1, keepdims=True))
            b = np.cross(normals, t)
            s = m.normal_map.strength
            normals = _unit(t * (s * n_map[..., 0:1]) + b * (s * n_map[..., 1:2]) + normals * n_map[..., 2:3])
        else:
            mapped = _unit(n_map @ np.linalg.inv(a))  # (M⁻¹)ᵀ n, row-vector form
            normals = _unit(normals + m.normal_map.strength * (mapped - normals))
    return albedo, normals


def lobe_directions(exponent: float, strata: int = GLOSSY_STRATA) -> tuple[np.ndarray, np.ndarray]:
    """A stratified quadrature of the lobe (s+1)/(2π)·cos^s θ: (strata², 3) directions around
    +z, each carrying the same weight, by the lobe's inverse CDF at the strata's centres."""
    u = (np.arange(strata) + 0.5) / strata
    u1, u2 = np.meshgrid(u, u, indexing="ij")
    cos_t = u1.ravel() ** (1.0 / (exponent + 1.0))
    sin_t = np.sqrt(np.maximum(1.0 - cos_t * cos_t, 0.0))
    phi = 2.0 * np.pi * u2.ravel()
    return np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t], axis=-1), np.full(cos_t.shape, 1.0 / cos_t.size)


def glossy_environment(radiance, r: np.ndarray, exponent: float, strata: int = GLOSSY_STRATA) -> np.ndarray:
    """∫ lobe(ω; r) · env(ω) dω for unit directions r (N, 3), in float64."""
    local, weight = lobe_directions(exponent, strata)
    helper = np.where(np.abs(r[:, 2:3]) < 0.999, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    t = _unit(np.cross(helper, r))
    b = np.cross(r, t)
    out = np.empty(r.shape)
    for start in range(0, len(r), 256):  # bounded memory: 256 points × strata² directions
        sl = slice(start, start + 256)
        w = t[sl, None] * local[None, :, 0:1] + b[sl, None] * local[None, :, 1:2] + r[sl, None] * local[None, :, 2:3]
        out[sl] = np.einsum("k,nkc->nc", weight, radiance(w))
    return out


def _environment(scene, color, world, normals, environments, hit=None):
    env = scene.environment
    if env is None or env.reflect is None:
        return color
    eye = np.asarray(scene.camera.eye, dtype=np.float64)
    incident = _unit(world - eye)
    r = incident - 2.0 * np.sum(normals * incident, axis=-1, keepdims=True) * normals
    radiance = environments[env.cubemap]
    if env.reflect.roughness > 0.0:
        # Only where the ray hits: each point costs strata² lookups.
        where = np.ones(r.shape[:-1], bool) if hit is None else hit
        seen = np.zeros(r.shape)
        seen[where] = glossy_environment(radiance, _unit(r[where]), lobe_exponent(env.reflect.roughness))
    else:
        seen = radiance(r)
    mirrored = np.asarray(env.reflect.tint) * seen
    return np.clip(color + env.reflect.strength * (mirrored - color), 0.0, 1.0)


def _analytic(scene, normal_rule: str, textures=None, environments=None) -> ReferenceImage:
    if scene.mesh.primitive != "sphere":
        raise ValueError("the analytic reference knows the sphere; use geometry='mesh'")
    origin, dirs = primary_rays(scene.camera, scene.width, scene.height)
    hit, world, obj = sphere_hits(scene.model, origin, dirs)
    normals = normals_to_world(scene.model, obj, normal_rule)
    albedo, normals = _surface_detail(scene, obj, normals, textures or {})
    color = shade(scene, world, normals, albedo)
    color = _environment(scene, color, world, normals, environments or {}, hit)
    bg = np.minimum(np.asarray(scene.background, dtype=np.float64), 1.0)
    env = scene.environment
    if env is not None and env.skybox and environments and env.cubemap in environments:
        bg = environments[env.cubemap](dirs)  # the skybox: the environment behind each ray
    return ReferenceImage(np.where(hit[..., None], color, bg), hit, points=world, normals=normals)


def _mesh(scene, normal_rule: str) -> ReferenceImage:
    mesh = build(scene.mesh)
    world_vertices = to_world(scene.model, mesh.positions)
    triangles = world_vertices[mesh.indices]
    origin, dirs = primary_rays(scene.camera, scene.width, scene.height)
    face, bary, _ = triangle_hits(triangles, origin, dirs)
    hit = face >= 0
    fi = np.where(hit, face, 0)
    corners = mesh.indices[fi]  # (H, W, 3) vertex ids
    if scene.shading == "flat":
        # Lit once per triangle, at its centre, with the world triangle's own normal.
        e1 = triangles[:, 1] - triangles[:, 0]
        e2 = triangles[:, 2] - triangles[:, 0]
        fn = np.cross(e1, e2)
        fn /= np.linalg.norm(fn, axis=1, keepdims=True)
        face_color = shade(scene, triangles.mean(axis=1), fn)
        color = face_color[fi]
    elif scene.shading == "gouraud":
        vertex_color = shade(scene, world_vertices, normals_to_world(scene.model, mesh.normals, normal_rule))
        color = np.einsum("hwk,hwkc->hwc", bary, vertex_color[corners])
    else:
        vn = normals_to_world(scene.model, mesh.normals, normal_rule)
        n = np.einsum("hwk,hwkc->hwc", bary, vn[corners])
        n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-300)
        p = np.einsum("hwk,hwkc->hwc", bary, world_vertices[corners])
        color = shade(scene, p, n)
    p = np.einsum("hwk,hwkc->hwc", bary, world_vertices[corners])
    bg = np.minimum(np.asarray(scene.background, dtype=np.float64), 1.0)
    return ReferenceImage(np.where(hit[..., None], color, bg), hit, np.where(hit, face, -1), bary, p)


def reference_image(
    scene, *, geometry: str = "analytic", normal_rule: str = "inverse_transpose", textures=None, environments=None
) -> ReferenceImage:
    """``geometry="analytic"``: per-pixel lighting on the exact sphere (the truth that
    Phong shading approximates).  ``geometry="mesh"``: the scene's own triangles, lit the
    way its ``shading`` says (flat per face, Gouraud per vertex, Phong per pixel).

    ``textures`` maps a texture id to the function it samples, uv (..., 2) -> rgb in [0, 1];
    ``environments`` maps a cubemap id to direction (..., 3) -> rgb (analytic sphere only)."""
    if geometry == "analytic":
        return _analytic(scene, normal_rule, textures, environments)
    if geometry == "mesh":
        return _mesh(scene, normal_rule)
    raise ValueError(f"unknown geometry {geometry!r}")
