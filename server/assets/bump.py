"""Height map -> tangent-space normal map (the lecture's "bump maps can be converted to
normal maps"), once per (height map, strength), by central differences with wrap-around.

Heights are the image's luminance in [0, 1].  With x growing to the right (u) and y up
(v; image row 0 is the top, v = 1), n = normalize(−k·∂h/∂x, −k·∂h/∂y, 1) where ∂h is per
texel and k = strength: a step from black to white across one texel is k texels high.
Normals are stored as round(127·n + 128), decoded by the shaders as (t·255 − 128)/127, so
a flat map is exactly (128, 128, 255) → (0, 0, 1).
"""

from __future__ import annotations

import numpy as np


def luminance(pixels: np.ndarray) -> np.ndarray:
    return (pixels[..., :3].astype(np.float64) @ np.array([0.2126, 0.7152, 0.0722])) / 255.0


def encode_normals(n: np.ndarray) -> np.ndarray:
    return np.clip(np.round(n * 127.0 + 128.0), 0, 255).astype(np.uint8)


def decode_normals(pixels: np.ndarray) -> np.ndarray:
    return (pixels.astype(np.float64) - 128.0) / 127.0


def height_to_normal(pixels: np.ndarray, strength: float) -> np.ndarray:
    h = luminance(pixels)
    dx = (np.roll(h, -1, axis=1) - np.roll(h, 1, axis=1)) / 2.0
    dy = (np.roll(h, 1, axis=0) - np.roll(h, -1, axis=0)) / 2.0  # row above minus row below: +v
    n = np.stack([-strength * dx, -strength * dy, np.ones_like(h)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return encode_normals(n)
