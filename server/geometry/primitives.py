"""The built-in meshes, as float64 arrays (no GL here: the reference uses them too).

Each primitive carries its exact smooth normals: the sphere's are its positions, the
cube's are per face (its 24 vertices are split at the edges), the torus's come from its
parametrisation.  Triangles wind counter-clockwise seen from outside.

Every primitive has UVs, laid so that the tangent ∂P/∂u, the bitangent ∂P/∂v and the
normal form a right-handed frame (handedness +1): sphere u = 0.5 + atan2(x, z)/2π,
v = 0.5 + asin(y)/π (vertices split along the seam at −z; texels crowd at the poles);
cube [0, 1]² per face; plane u = (x + 1)/2, v = (1 − z)/2; torus u, v along the major and
minor circles (seam vertices duplicated).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from server.scene.schema import AssetMesh, CubeMesh, PlaneMesh, SphereMesh, TorusMesh


@dataclass(frozen=True)
class TriangleMesh:
    positions: np.ndarray  # (V, 3) float64
    normals: np.ndarray  # (V, 3) float64, unit length
    indices: np.ndarray  # (F, 3) uint32
    uvs: np.ndarray | None = None  # (V, 2) float64

    @property
    def has_uvs(self) -> bool:
        return self.uvs is not None

    @property
    def face_count(self) -> int:
        return int(self.indices.shape[0])

    def face_normals(self) -> np.ndarray:
        """Unit geometric normals of the triangles (object space)."""
        p = self.positions[self.indices]
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    def face_centers(self) -> np.ndarray:
        return self.positions[self.indices].mean(axis=1)


def sphere_uv(p: np.ndarray) -> np.ndarray:
    """The equirectangular UV of unit-sphere points (also the reference's)."""
    u = 0.5 + np.arctan2(p[..., 0], p[..., 2]) / (2 * np.pi)
    v = 0.5 + np.arcsin(np.clip(p[..., 1], -1, 1)) / np.pi
    return np.stack([u, v], axis=-1)


def icosphere(subdivisions: int) -> TriangleMesh:
    ico = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    v = np.asarray(ico.vertices, dtype=np.float64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    faces = np.asarray(ico.faces, dtype=np.int64)
    uv = sphere_uv(v)
    # Triangles across the seam (u jumps from ~1 to ~0): give their small-u corners a
    # copy of the vertex at u + 1, so the interpolation runs the short way round.
    fu = uv[faces, 0]
    wraps = (fu.max(axis=1) - fu.min(axis=1)) > 0.5
    positions, normals, uvs = [v], [v], [uv]
    next_index = len(v)
    faces = faces.copy()
    for f in np.where(wraps)[0]:
        for k in range(3):
            if fu[f, k] < 0.5:
                old = faces[f, k]
                positions.append(v[old][None])
                normals.append(v[old][None])
                uvs.append(np.array([[uv[old, 0] + 1.0, uv[old, 1]]]))
                faces[f, k] = next_index
                next_index += 1
    return TriangleMesh(np.concatenate(positions), np.concatenate(normals), faces.astype(np.uint32), np.concatenate(uvs))


def cube() -> TriangleMesh:
    positions, normals, indices, uvs = [], [], [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            # Two axes spanning the face, ordered so that u × v = n (counter-clockwise).
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1.0
            v = np.cross(n, u)
            base = len(positions)
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                positions.append(n + a * u + b * v)
                normals.append(n)
                uvs.append(((a + 1) / 2, (b + 1) / 2))
            indices += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return TriangleMesh(np.array(positions), np.array(normals), np.array(indices, dtype=np.uint32), np.array(uvs, dtype=float))


def plane(segments: int) -> TriangleMesh:
    t = np.linspace(-1.0, 1.0, segments + 1)
    x, z = np.meshgrid(t, t, indexing="xy")
    positions = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1)
    normals = np.tile([0.0, 1.0, 0.0], (positions.shape[0], 1))
    i = np.arange(segments)
    row, col = np.meshgrid(i, i, indexing="ij")
    a = (row * (segments + 1) + col).ravel()
    b, c, d = a + 1, a + segments + 2, a + segments + 1
    # Counter-clockwise seen from +y: (a, d, c) and (a, c, b) on the x-right, z-down grid.
    indices = np.concatenate([np.stack([a, d, c], 1), np.stack([a, c, b], 1)]).astype(np.uint32)
    uvs = np.stack([(positions[:, 0] + 1) / 2, (1 - positions[:, 2]) / 2], axis=1)
    return TriangleMesh(positions, normals, indices, uvs)


def torus(major: float, minor: float, major_sections: int, minor_sections: int) -> TriangleMesh:
    """A torus around the y axis, normals from the parametrisation.  The grid has one
    more row and column than sections: the seam's vertices are doubled for the UVs."""
    u = np.linspace(0.0, 1.0, major_sections + 1)
    v = np.linspace(0.0, 1.0, minor_sections + 1)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    # Angles run so that ∂P/∂u × ∂P/∂v points outwards (handedness +1).
    a_major, a_minor = -2 * np.pi * uu, 2 * np.pi * vv
    normals = np.stack([np.cos(a_minor) * np.cos(a_major), np.sin(a_minor), np.cos(a_minor) * np.sin(a_major)], -1)
    centre = np.stack([np.cos(a_major), np.zeros_like(a_major), np.sin(a_major)], -1) * major
    positions = (centre + minor * normals).reshape(-1, 3)
    normals = normals.reshape(-1, 3)
    uvs = np.stack([uu, vv], -1).reshape(-1, 2)
    cols = minor_sections + 1
    i, j = np.meshgrid(np.arange(major_sections), np.arange(minor_sections), indexing="ij")
    a = (i * cols + j).ravel()
    b = ((i + 1) * cols + j).ravel()
    c = ((i + 1) * cols + j + 1).ravel()
    d = (i * cols + j + 1).ravel()
    indices = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]).astype(np.uint32)
    mesh = TriangleMesh(positions, normals, indices, uvs)
    # Fix the winding once, by the sign of a face normal against its smooth normal.
    fn = mesh.face_normals()
    if np.dot(fn[0], normals[indices[0, 0]]) < 0:
        mesh = TriangleMesh(positions, normals, indices[:, ::-1].copy(), uvs)
    return mesh


def build(mesh, assets=None) -> TriangleMesh:
    if isinstance(mesh, AssetMesh):
        if assets is None:
            raise ValueError("an asset mesh needs the asset library")
        return assets.mesh(mesh.asset)
    if isinstance(mesh, SphereMesh):
        return icosphere(mesh.subdivisions)
    if isinstance(mesh, CubeMesh):
        return cube()
    if isinstance(mesh, PlaneMesh):
        return plane(mesh.segments)
    if isinstance(mesh, TorusMesh):
        return torus(mesh.major_radius, mesh.minor_radius, mesh.major_sections, mesh.minor_sections)
    raise TypeError(f"no geometry for {type(mesh).__name__}")
