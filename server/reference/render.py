"""The reference image of a scene: one float64 colour per pixel centre."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from server.geometry.primitives import build
from server.reference.camera import primary_rays
from server.reference.lighting import shade
from server.reference.raycast import sphere_hits, triangle_hits
from server.reference.transform import normals_to_world, to_world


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


def _analytic(scene, normal_rule: str) -> ReferenceImage:
    if scene.mesh.primitive != "sphere":
        raise ValueError("the analytic reference knows the sphere; use geometry='mesh'")
    origin, dirs = primary_rays(scene.camera, scene.width, scene.height)
    hit, world, obj = sphere_hits(scene.model, origin, dirs)
    normals = normals_to_world(scene.model, obj, normal_rule)
    color = shade(scene, world, normals)
    bg = np.minimum(np.asarray(scene.background, dtype=np.float64), 1.0)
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


def reference_image(scene, *, geometry: str = "analytic", normal_rule: str = "inverse_transpose") -> ReferenceImage:
    """``geometry="analytic"``: per-pixel lighting on the exact sphere (the truth that
    Phong shading approximates).  ``geometry="mesh"``: the scene's own triangles, lit the
    way its ``shading`` says (flat per face, Gouraud per vertex, Phong per pixel)."""
    if geometry == "analytic":
        return _analytic(scene, normal_rule)
    if geometry == "mesh":
        return _mesh(scene, normal_rule)
    raise ValueError(f"unknown geometry {geometry!r}")
