"""The built-in meshes, as float64 arrays (no GL here: the reference uses them too).

Each primitive carries its exact smooth normals: the sphere's are its positions, the
cube's are per face (its 24 vertices are split at the edges), the torus's come from its
parametrisation.  Triangles wind counter-clockwise seen from outside.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from server.scene.schema import CubeMesh, PlaneMesh, SphereMesh, TorusMesh


@dataclass(frozen=True)
class TriangleMesh:
    positions: np.ndarray  # (V, 3) float64
    normals: np.ndarray  # (V, 3) float64, unit length
    indices: np.ndarray  # (F, 3) uint32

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


def icosphere(subdivisions: int) -> TriangleMesh:
    ico = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    v = np.asarray(ico.vertices, dtype=np.float64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return TriangleMesh(v, v.copy(), np.asarray(ico.faces, dtype=np.uint32))


def cube() -> TriangleMesh:
    positions, normals, indices = [], [], []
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
            indices += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return TriangleMesh(np.array(positions), np.array(normals), np.array(indices, dtype=np.uint32))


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
    return TriangleMesh(positions, normals, indices)


def torus(major: float, minor: float, major_sections: int, minor_sections: int) -> TriangleMesh:
    """A torus around the y axis, normals from the parametrisation."""
    u = np.linspace(0.0, 2 * np.pi, major_sections, endpoint=False)
    v = np.linspace(0.0, 2 * np.pi, minor_sections, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    normals = np.stack([np.cos(vv) * np.cos(uu), np.sin(vv), np.cos(vv) * np.sin(uu)], -1).reshape(-1, 3)
    centre = np.stack([np.cos(uu), np.zeros_like(uu), np.sin(uu)], -1).reshape(-1, 3) * major
    positions = centre + minor * normals
    i, j = np.meshgrid(np.arange(major_sections), np.arange(minor_sections), indexing="ij")
    i2, j2 = (i + 1) % major_sections, (j + 1) % minor_sections
    a = (i * minor_sections + j).ravel()
    b = (i2 * minor_sections + j).ravel()
    c = (i2 * minor_sections + j2).ravel()
    d = (i * minor_sections + j2).ravel()
    indices = np.concatenate([np.stack([a, d, c], 1), np.stack([a, c, b], 1)]).astype(np.uint32)
    mesh = TriangleMesh(positions, normals, indices)
    # Fix the winding once, by the sign of a face normal against its smooth normal.
    fn = mesh.face_normals()
    if np.dot(fn[0], normals[indices[0, 0]]) < 0:
        mesh = TriangleMesh(positions, normals, indices[:, ::-1].copy())
    return mesh


def build(mesh) -> TriangleMesh:
    if isinstance(mesh, SphereMesh):
        return icosphere(mesh.subdivisions)
    if isinstance(mesh, CubeMesh):
        return cube()
    if isinstance(mesh, PlaneMesh):
        return plane(mesh.segments)
    if isinstance(mesh, TorusMesh):
        return torus(mesh.major_radius, mesh.minor_radius, mesh.major_sections, mesh.minor_sections)
    raise TypeError(f"no geometry for {type(mesh).__name__}")
