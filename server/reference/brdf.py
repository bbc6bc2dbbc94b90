"""The reflection models in float64, written from their formulas (not from the GLSL).

Each ``direct_*`` returns the light-independent factor of one light's contribution
before f_a·f_spot: what multiplies the light's colours.  ``brdf`` gives f_r itself for the
hemispherical-albedo (white furnace) integrals of ``server.reference.energy``.
"""

from __future__ import annotations

import math

import numpy as np

MIN_ROUGHNESS = 0.045  # the shaders' floor (docs/models.md)


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1)


def half_vector(l: np.ndarray, v: np.ndarray, n: np.ndarray) -> np.ndarray:
    h = l + v
    length = np.linalg.norm(h, axis=-1, keepdims=True)
    # L = −V: no half vector; −N stands in, as in the shaders (docs/numerics.md).
    return np.where(length > 0, h / np.where(length > 0, length, 1.0), -n)


def phong_lobe(n, l, v, shininess: float) -> np.ndarray:
    r = 2.0 * dot(n, l)[..., None] * n - l
    return np.power(np.maximum(dot(r, v), 0.0), shininess)


def blinn_lobe(n, l, v, shininess: float) -> np.ndarray:
    return np.power(np.maximum(dot(n, half_vector(l, v, n)), 0.0), shininess)


def normalization(lighting: str, shininess: float) -> float:
    """Lewis's (n+2)/2π for Phong; Giesen's exact Blinn-Phong factor."""
    if lighting == "normalized_phong":
        return (shininess + 2) / (2 * math.pi)
    return (shininess + 2) * (shininess + 4) / (8 * math.pi * (2 ** (-shininess / 2) + shininess))


def ggx_material(material, base=None) -> tuple[np.ndarray, np.ndarray, float]:
    """(Lambert colour, f0, alpha) from Filament's metallic-roughness parameters; ``base``
    overrides k_d (a diffuse texture's texels times k_d)."""
    base = np.asarray(material.diffuse, dtype=np.float64) if base is None else base
    m = material.metallic
    f0 = np.asarray(material.f0, dtype=np.float64) if material.f0 is not None else (
        0.16 * material.reflectance**2 * (1 - m) + base * m
    )
    return (1 - m) * base, f0, max(material.roughness, MIN_ROUGHNESS) ** 2


def ggx_d(n_dot_h: np.ndarray, alpha: float) -> np.ndarray:
    a2 = alpha * alpha
    return a2 / (math.pi * (n_dot_h * n_dot_h * (a2 - 1) + 1) ** 2)


def smith_ggx_correlated(n_dot_v: np.ndarray, n_dot_l: np.ndarray, alpha: float) -> np.ndarray:
    """Height-correlated Smith visibility V = G / (4 N·L N·V) (Heitz 2014, Filament)."""
    a2 = alpha * alpha
    lam_v = n_dot_l * np.sqrt(n_dot_v * n_dot_v * (1 - a2) + a2)
    lam_l = n_dot_v * np.sqrt(n_dot_l * n_dot_l * (1 - a2) + a2)
    return 0.5 / (lam_v + lam_l)


def schlick(v_dot_h: np.ndarray, f0: np.ndarray) -> np.ndarray:
    return f0 + (1 - f0) * (1 - v_dot_h)[..., None] ** 5


def ggx_specular(n, l, v, alpha: float, f0: np.ndarray) -> np.ndarray:
    n_dot_l = dot(n, l)
    n_dot_v = np.maximum(dot(n, v), 1e-4)
    h = half_vector(l, v, n)
    d = ggx_d(np.clip(dot(n, h), 0, 1), alpha)
    vis = smith_ggx_correlated(n_dot_v, np.maximum(n_dot_l, 0.0), alpha)
    return (d * vis)[..., None] * schlick(np.clip(dot(v, h), 0, 1), f0)


def cel_color(table: np.ndarray, tc: np.ndarray, gradient: bool) -> np.ndarray:
    """Nearest lookup in an N-entry table at tc ∈ [0, 1], clamped; GL_NEAREST picks floor(tc·N)."""
    idx = np.clip(np.floor(tc * len(table)).astype(np.int64), 0, len(table) - 1)
    color = table[idx]
    return color * (tc * 0.8 + 0.2)[..., None] if gradient else color


def brdf(lighting: str, material, n, l, v, *, k_d: float = 1.0, k_s: float = 1.0) -> np.ndarray:
    """Scalar f_r(l, v) with white k_d and k_s (for furnace tests), zero below the horizon.

    "phong", "blinn_phong" and "lambert" are the lecture's formulas read as BRDFs: the
    diffuse term k_d·(N·L) is f_r = k_d, and the highlight k_s·lobe, not multiplied by
    N·L in the lecture, is f_r = k_s·lobe / (N·L).
    """
    n_dot_l = dot(n, l)
    above = n_dot_l > 0
    safe = np.where(above, n_dot_l, 1.0)
    n_exp = material.shininess
    if lighting == "lambert":
        f = np.full(n_dot_l.shape, k_d)
    elif lighting == "phong":
        f = k_d + k_s * phong_lobe(n, l, v, n_exp) / safe
    elif lighting == "blinn_phong":
        f = k_d + k_s * blinn_lobe(n, l, v, n_exp) / safe
    elif lighting == "normalized_phong":
        f = k_d / math.pi + k_s * normalization(lighting, n_exp) * phong_lobe(n, l, v, n_exp)
    elif lighting == "normalized_blinn_phong":
        f = k_d / math.pi + k_s * normalization(lighting, n_exp) * blinn_lobe(n, l, v, n_exp)
    elif lighting == "ggx":
        _, _, alpha = ggx_material(material)
        spec = ggx_specular(n, l, v, alpha, np.ones(3))[..., 0]  # F = 1: the furnace
        f = k_d / math.pi + k_s * spec
    else:
        raise ValueError(f"no BRDF for {lighting!r}")
    return np.where(above, f, 0.0)
