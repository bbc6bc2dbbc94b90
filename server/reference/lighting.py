"""SCENE.md's lighting equation, vectorised over points, in float64.

I = Σ_i [ k_a⊙I_a,i + f_spot,i · f_a,i · ( k_d⊙I_d,i · diffuse_i + k_s⊙I_s,i · spec_i ) ]
"""

from __future__ import annotations

import math

import numpy as np


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1)


def attenuation(c1: float, c2: float, c3: float, d: np.ndarray) -> np.ndarray:
    """f_a = min(1 / (c1 + c2 d + c3 d²), 1)."""
    with np.errstate(divide="ignore"):
        return np.minimum(1.0 / (c1 + c2 * d + c3 * d * d), 1.0)


def spot_factor(minus_l_dot_d: np.ndarray, cutoff_deg: float, exponent: float) -> np.ndarray:
    """max(−L·D, 0)^exponent inside the cone (angle ≤ cutoff), else 0; 0^0 = 1."""
    inside = minus_l_dot_d >= math.cos(math.radians(cutoff_deg))
    return np.where(inside, np.power(np.maximum(minus_l_dot_d, 0.0), exponent), 0.0)


def specular(lighting: str, n: np.ndarray, l: np.ndarray, v: np.ndarray, shininess: float) -> np.ndarray:
    n_dot_l = _dot(n, l)
    if lighting == "lambert":
        return np.zeros(n_dot_l.shape)
    if lighting == "phong":
        r = 2.0 * n_dot_l[..., None] * n - l
        base = np.maximum(_dot(r, v), 0.0)
    elif lighting == "blinn_phong":
        h = l + v
        length = np.linalg.norm(h, axis=-1, keepdims=True)
        # L = −V leaves no half vector; N stands in (as the shaders do).
        h = np.where(length > 0, h / np.where(length > 0, length, 1.0), n)
        base = np.maximum(_dot(n, h), 0.0)
    else:
        raise ValueError(f"no reference for lighting {lighting!r}")
    return np.where(n_dot_l > 0.0, np.power(base, shininess), 0.0)


def shade(scene, p: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Colour (..., 3), clamped to [0, 1], at world points ``p`` with unit normals ``n``."""
    mat = scene.material
    ka, kd, ks = (np.asarray(c, dtype=np.float64) for c in (mat.ambient, mat.diffuse, mat.specular))
    v = _unit(np.asarray(scene.camera.eye, dtype=np.float64) - p)
    total = np.zeros(p.shape[:-1] + (3,))
    for light in scene.lights:
        ia, idif, ispec = (np.asarray(c, dtype=np.float64) for c in (light.ambient, light.diffuse, light.specular))
        if light.type == "directional":
            l = np.broadcast_to(-_unit(np.asarray(light.direction, dtype=np.float64)), p.shape)
            factor = np.ones(p.shape[:-1])
        else:
            to_light = np.asarray(light.position, dtype=np.float64) - p
            d = np.linalg.norm(to_light, axis=-1)
            safe = np.where(d > 0, d, 1.0)[..., None]
            l = np.where(d[..., None] > 0, to_light / safe, n)
            a = light.attenuation
            factor = attenuation(a.constant, a.linear, a.quadratic, d)
            if light.type == "spot":
                axis = _unit(np.asarray(light.direction, dtype=np.float64))
                factor = factor * spot_factor(_dot(-l, axis), light.cutoff_deg, light.exponent)
        diffuse = np.maximum(_dot(n, l), 0.0)
        spec = specular(scene.lighting, n, l, v, mat.shininess)
        total += ka * ia + factor[..., None] * (kd * idif * diffuse[..., None] + ks * ispec * spec[..., None])
    return np.clip(total, 0.0, 1.0)
