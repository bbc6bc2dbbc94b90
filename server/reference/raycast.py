"""Ray intersections in float64: the analytic sphere under M, and triangle meshes."""

from __future__ import annotations

import numpy as np

from server.reference.transform import linear_part


def sphere_hits(model, origin: np.ndarray, dirs: np.ndarray):
    """The unit sphere transformed by M.  Returns (hit mask, world points, object points)."""
    a = linear_part(model)
    a_inv = np.linalg.inv(a)
    o = a_inv @ (origin - np.asarray(model.translate, dtype=np.float64))
    d = dirs @ a_inv.T
    qa = np.sum(d * d, axis=-1)
    qb = d @ o
    qc = o @ o - 1.0
    disc = qb * qb - qa * qc
    hit = disc >= 0.0
    root = np.sqrt(np.where(hit, disc, 0.0))
    s_near = (-qb - root) / qa
    s_far = (-qb + root) / qa
    s = np.where(s_near > 0.0, s_near, s_far)  # from inside the sphere, the far side
    hit &= s > 0.0
    obj = o + s[..., None] * d
    world = origin + s[..., None] * dirs
    return hit, world, obj


def triangle_hits(triangles: np.ndarray, origin: np.ndarray, dirs: np.ndarray, chunk: int = 1024):
    """Nearest hit of each ray with world triangles (T, 3, 3), Möller–Trumbore.

    Returns (face index or -1, barycentrics (..., 3) for the triangle's corners, distance).
    """
    shape = dirs.shape[:-1]
    flat_dirs = dirs.reshape(-1, 3)
    p0, p1, p2 = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    e1, e2 = p1 - p0, p2 - p0
    s = origin - p0  # (T, 3)
    q = np.cross(s, e1)  # (T, 3)
    faces = np.full(flat_dirs.shape[0], -1, dtype=np.int64)
    bary = np.zeros((flat_dirs.shape[0], 3))
    dist = np.full(flat_dirs.shape[0], np.inf)
    for start in range(0, flat_dirs.shape[0], chunk):
        d = flat_dirs[start : start + chunk]  # (R, 3)
        pvec = np.cross(d[:, None, :], e2[None, :, :])  # (R, T, 3)
        det = np.einsum("rtk,tk->rt", pvec, e1)
        ok = np.abs(det) > 1e-300
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        u = np.einsum("rtk,tk->rt", pvec, s) * inv
        v = (d @ q.T) * inv
        t = np.einsum("tk,tk->t", e2, q)[None, :] * inv
        valid = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
        t = np.where(valid, t, np.inf)
        best = np.argmin(t, axis=1)
        rows = np.arange(d.shape[0])
        tb = t[rows, best]
        got = np.isfinite(tb)
        sl = slice(start, start + d.shape[0])
        faces[sl] = np.where(got, best, -1)
        ub, vb = u[rows, best], v[rows, best]
        bary[sl] = np.where(got[:, None], np.stack([1 - ub - vb, ub, vb], axis=1), 0.0)
        dist[sl] = tb
    return faces.reshape(shape), bary.reshape(shape + (3,)), dist.reshape(shape)
