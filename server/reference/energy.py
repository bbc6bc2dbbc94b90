"""Hemispherical albedo a(v) = ∫ f_r(l, v) cos θ_l dω_l, in float64 (the white furnace).

The quadrature is Gauss–Legendre in t on θ' = π·t³ around a lobe's peak direction (the
mirror direction for specular lobes, N for diffuse), trapezoidal in φ': the cube packs
nodes where a sharp lobe (GGX at roughness 0.045, Phong at n = 10⁴) has its mass.
Measured against closed forms (tests/unit/test_energy.py): |error| < 1e-6 for Lambert
and the normalised Phong lobe at normal incidence.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from server.reference.brdf import brdf


@lru_cache(maxsize=8)
def _nodes(n_theta: int, n_phi: int):
    t, w = np.polynomial.legendre.leggauss(n_theta)
    t, w = 0.5 * (t + 1), 0.5 * w  # on [0, 1]
    theta = math.pi * t**3
    w_theta = w * 3 * math.pi * t**2 * np.sin(theta)  # dθ' = 3π t² dt, dω = sin θ' dθ' dφ'
    phi = np.arange(n_phi) * (2 * math.pi / n_phi)
    return theta, w_theta, phi, 2 * math.pi / n_phi


def _frame(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u)


def albedo(lighting: str, material, view_angle_deg: float, *, k_d: float = 0.0, k_s: float = 1.0,
           n_theta: int = 1024, n_phi: int = 512) -> float:
    """a(v) for a view θ_v from the normal (N = +z), the lobe's white k_d and k_s."""
    n = np.array([0.0, 0.0, 1.0])
    tv = math.radians(view_angle_deg)
    v = np.array([math.sin(tv), 0.0, math.cos(tv)])
    mirror = 2 * (n @ v) * n - v
    axis = mirror if k_s > 0 else n
    theta, w_theta, phi, w_phi = _nodes(n_theta, n_phi)
    u, w = _frame(axis)
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    l = (st[..., None] * (np.cos(phi)[None, :, None] * u + np.sin(phi)[None, :, None] * w)) + ct[..., None] * axis
    f = brdf(lighting, material, np.broadcast_to(n, l.shape), l, np.broadcast_to(v, l.shape), k_d=k_d, k_s=k_s)
    cos_l = np.maximum(l[..., 2], 0.0)
    return float(np.sum(f * cos_l * w_theta[:, None]) * w_phi)
