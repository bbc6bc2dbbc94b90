"""The model transform M = T · Rz · Ry · Rx · S, composed from axis-angle rotations.

Written apart from server/geometry/transforms.py on purpose (Rodrigues' formula instead of
hand-written matrices), so that a sign error in either one shows up in the tests.
"""

from __future__ import annotations

import math

import numpy as np


def _axis_angle(axis: int, deg: float) -> np.ndarray:
    k = np.zeros(3)
    k[axis] = 1.0
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    a = math.radians(deg)
    return np.eye(3) + math.sin(a) * kx + (1 - math.cos(a)) * (kx @ kx)


def linear_part(model) -> np.ndarray:
    rx, ry, rz = model.rotate_deg
    rotation = _axis_angle(2, rz) @ _axis_angle(1, ry) @ _axis_angle(0, rx)
    return rotation * np.asarray(model.scale, dtype=np.float64)[None, :]


def to_world(model, points: np.ndarray) -> np.ndarray:
    return points @ linear_part(model).T + np.asarray(model.translate, dtype=np.float64)


def normals_to_world(model, normals: np.ndarray, rule: str = "inverse_transpose") -> np.ndarray:
    """Unit world normals.  ``rule="model"`` (the wrong way, kept for tests) uses M itself."""
    a = linear_part(model)
    m = np.linalg.inv(a).T if rule == "inverse_transpose" else a
    n = normals @ m.T
    return n / np.linalg.norm(n, axis=-1, keepdims=True)
