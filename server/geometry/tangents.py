"""Per-vertex tangents from UVs, on the CPU (Lengyel's method).

For each triangle, the tangent T and bitangent B solve
    e1 = Δu1·T + Δv1·B,  e2 = Δu2·T + Δv2·B
(the directions in which u and v grow).  They are summed per vertex, T is made
perpendicular to the vertex normal (Gram–Schmidt) and normalised, and the handedness
w = sign((N × T) · B) is stored, so that the shader rebuilds B = w · (N × T).  Mirrored
UVs give w = −1.
"""

from __future__ import annotations

import numpy as np

from server.geometry.primitives import TriangleMesh


def vertex_tangents(mesh: TriangleMesh) -> np.ndarray:
    """(V, 4) float64: unit tangent xyz and handedness w = ±1."""
    if mesh.uvs is None:
        raise ValueError("tangents need UVs")
    p, uv, f = mesh.positions, mesh.uvs, mesh.indices.astype(np.int64)
    e1, e2 = p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]]
    d1, d2 = uv[f[:, 1]] - uv[f[:, 0]], uv[f[:, 2]] - uv[f[:, 0]]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    ok = np.abs(det) > 1e-20  # triangles with degenerate UVs add nothing
    r = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)[:, None]
    t = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * r
    b = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * r
    tan = np.zeros_like(p)
    bit = np.zeros_like(p)
    for k in range(3):
        np.add.at(tan, f[:, k], t)
        np.add.at(bit, f[:, k], b)
    n = mesh.normals
    tan -= n * np.sum(n * tan, axis=1, keepdims=True)
    length = np.linalg.norm(tan, axis=1, keepdims=True)
    # A vertex no UV gradient reaches gets any tangent perpendicular to its normal.
    helper = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    fallback = np.cross(n, helper)
    fallback /= np.maximum(np.linalg.norm(fallback, axis=1, keepdims=True), 1e-300)
    tan = np.where(length > 1e-12, tan / np.maximum(length, 1e-300), fallback)
    w = np.where(np.sum(np.cross(n, tan) * bit, axis=1) < 0.0, -1.0, 1.0)
    return np.concatenate([tan, w[:, None]], axis=1)
