"""The Utah teapot, tessellated from Newell's bicubic Bézier patches (server/assets/data).

Each patch is evaluated on a (segments + 1)² grid of (u, v) ∈ [0, 1]², which are also the
vertex UVs.  Normals come from the patch's partial derivatives (taken a hair inside the
patch where a row of control points collapses to the lid's or bottom's pole).  The data
is z-up; it is turned y-up, centred on its bounding box and scaled into [−1, 1].
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

import numpy as np

from server.geometry.primitives import TriangleMesh

DATA = Path(__file__).resolve().parents[1] / "assets" / "data" / "teapot.json"


def _bernstein(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s = 1 - t
    b = np.stack([s**3, 3 * t * s**2, 3 * t**2 * s, t**3], axis=-1)
    db = np.stack([-3 * s**2, 3 * s**2 - 6 * t * s, 6 * t * s - 3 * t**2, 3 * t**2], axis=-1)
    return b, db


@lru_cache(maxsize=4)
def teapot(segments: int = 10) -> TriangleMesh:
    data = json.loads(DATA.read_text())
    control = np.asarray(data["vertices"], dtype=np.float64)[:, [0, 2, 1]] * [1, 1, -1]  # z-up -> y-up
    t = np.linspace(0.0, 1.0, segments + 1)
    b, _ = _bernstein(t)
    inner = np.clip(t, 1e-4, 1 - 1e-4)  # derivatives away from the collapsed poles
    bi, dbi = _bernstein(inner)
    positions, normals, uvs, faces = [], [], [], []
    grid = np.arange((segments + 1) ** 2).reshape(segments + 1, segments + 1)
    for patch in data["patches"]:
        g = control[np.asarray(patch)].reshape(4, 4, 3)  # rows (u) × columns (v)
        p = np.einsum("ui,vj,ijk->uvk", b, b, g)
        du = np.einsum("ui,vj,ijk->uvk", dbi, bi, g)
        dv = np.einsum("ui,vj,ijk->uvk", bi, dbi, g)
        n = np.cross(dv, du)
        n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-300)
        base = sum(len(x) for x in positions)
        positions.append(p.reshape(-1, 3))
        normals.append(n.reshape(-1, 3))
        uu, vv = np.meshgrid(t, t, indexing="ij")
        uvs.append(np.stack([vv, uu], -1).reshape(-1, 2))
        a, c = grid[:-1, :-1].ravel(), grid[1:, 1:].ravel()
        bq, d = grid[1:, :-1].ravel(), grid[:-1, 1:].ravel()
        faces.append(base + np.concatenate([np.stack([a, bq, c], 1), np.stack([a, c, d], 1)]))
    positions = np.concatenate(positions)
    normals = np.concatenate(normals)
    uvs = np.concatenate(uvs)
    faces = np.concatenate(faces)
    # Drop the zero-area triangles at the poles, and wind the rest with their normals.
    e = np.cross(positions[faces[:, 1]] - positions[faces[:, 0]], positions[faces[:, 2]] - positions[faces[:, 0]])
    area = np.linalg.norm(e, axis=1)
    faces, e = faces[area > 1e-12], e[area > 1e-12]
    flip = np.sum(e * normals[faces].mean(axis=1), axis=1) < 0
    faces[flip] = faces[flip][:, ::-1]
    lo, hi = positions.min(axis=0), positions.max(axis=0)
    positions = (positions - (lo + hi) / 2) / ((hi - lo).max() / 2)
    return TriangleMesh(positions, normals, faces.astype(np.uint32), uvs)
