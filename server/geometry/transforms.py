"""Model, view and projection matrices in float64 (OpenGL conventions, column vectors)."""

from __future__ import annotations

import math

import numpy as np


def translation(t) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = t
    return m


def scaling(s) -> np.ndarray:
    return np.diag([s[0], s[1], s[2], 1.0])


def rotation_x(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rotation_y(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])


def rotation_z(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def model_matrix(model) -> np.ndarray:
    """M = T · Rz · Ry · Rx · S (SCENE.md)."""
    rx, ry, rz = model.rotate_deg
    return translation(model.translate) @ rotation_z(rz) @ rotation_y(ry) @ rotation_x(rx) @ scaling(model.scale)


def look_at(eye, target, up) -> np.ndarray:
    """gluLookAt: world -> eye space, camera at the origin looking down -z."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """gluPerspective."""
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def perspective_reversed_z(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """gluPerspective's x and y, with depth = A + B/w in [0, 1]: 1 at the near plane, 0 at
    the far one (for glClipControl's GL_ZERO_TO_ONE), w = −z_eye."""
    m = perspective(fov_y_deg, aspect, near, far)
    m[2, 2] = near / (far - near)
    m[2, 3] = far * near / (far - near)
    return m


def normal_matrix(m4: np.ndarray) -> np.ndarray:
    """The inverse transpose of the upper 3×3: what keeps normals perpendicular to surfaces."""
    return np.linalg.inv(m4[:3, :3]).T
