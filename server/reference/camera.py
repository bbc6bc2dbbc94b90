"""Primary rays through pixel centres, from the camera's fields (no 4×4 matrices)."""

from __future__ import annotations

import math

import numpy as np


def primary_rays(camera, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Origin (3,) and unit directions (H, W, 3), row 0 at the top of the picture."""
    eye = np.asarray(camera.eye, dtype=np.float64)
    forward = np.asarray(camera.target, dtype=np.float64) - eye
    forward /= np.linalg.norm(forward)
    side = np.cross(forward, np.asarray(camera.up, dtype=np.float64))
    side /= np.linalg.norm(side)
    up = np.cross(side, forward)
    half_h = math.tan(math.radians(camera.fov_y_deg) / 2.0)
    half_w = half_h * width / height
    x = (2.0 * (np.arange(width) + 0.5) / width - 1.0) * half_w
    y = (1.0 - 2.0 * (np.arange(height) + 0.5) / height) * half_h
    d = forward + x[None, :, None] * side + y[:, None, None] * up
    return eye, d / np.linalg.norm(d, axis=-1, keepdims=True)
