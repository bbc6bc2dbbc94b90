"""Pixel values against the closed forms of SCENE.md, with no reference renderer between.

A white Lambert plane seen straight from above; every 8th pixel centre maps to a known
point (x, 0, z), where the expected value is f_a(d)·f_spot·(N·L), all in closed form.
Tolerance 1/255: 0.5 for rounding to 8 bits plus float32 error (measured max 0.50–0.51).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.support import scene

SIZE = 256
EYE_HEIGHT = 4.0
FOV = 30.0


def _plane_scene(lights):
    return scene(
        mesh={"primitive": "plane", "segments": 4},
        camera={"eye": [0, EYE_HEIGHT, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y_deg": FOV},
        material={"ambient": [0, 0, 0], "diffuse": [1, 1, 1], "specular": [0, 0, 0], "shininess": 1},
        lighting="lambert",
        lights=lights,
        width=SIZE,
        height=SIZE,
        msaa=0,
        background=[0, 0, 0],
    )


def _sample_points():
    """Pixel centres (row, col) on an 8-pixel grid and the plane points they see."""
    half = EYE_HEIGHT * math.tan(math.radians(FOV) / 2)
    rows, cols = np.meshgrid(np.arange(4, SIZE, 8), np.arange(4, SIZE, 8), indexing="ij")
    x = (2 * (cols + 0.5) / SIZE - 1) * half
    z = -(1 - 2 * (rows + 0.5) / SIZE) * half  # image up is world −z
    inside = (np.abs(x) < 0.98) & (np.abs(z) < 0.98)
    return rows[inside], cols[inside], x[inside], z[inside]


def f_a(c1, c2, c3, d):
    return np.minimum(1.0 / (c1 + c2 * d + c3 * d * d), 1.0)


@pytest.mark.parametrize(
    "c, height",
    [
        ((0.5, 0.4, 0.3), 1.5),  # all three terms
        ((0.2, 0.1, 0.5), 1.0),  # f_a clamps to 1 near the centre, falls off outside
        ((0.0, 1.0, 0.0), 0.7),  # linear only: min(1/d, 1)
        ((0.0, 0.0, 1.0), 0.8),  # inverse square
    ],
)
def test_point_light_attenuation(renderer, c, height):
    light = {"type": "point", "position": [0, height, 0], "attenuation": dict(zip(("constant", "linear", "quadratic"), c))}
    pixels = renderer.render(_plane_scene([light])).pixels[..., 0].astype(float)
    rows, cols, x, z = _sample_points()
    d = np.sqrt(x * x + z * z + height * height)
    expected = f_a(*c, d) * (height / d)  # N·L = h / d for N = +y
    err = np.abs(pixels[rows, cols] - 255 * expected)
    assert err.max() <= 1.0, err.max()
    # The chosen constants must make f_a vary across the plane (and clamp where said).
    assert np.ptp(f_a(*c, d)) > 0.1


@pytest.mark.parametrize("cutoff, exponent", [(20.0, 8.0), (25.0, 0.0), (12.0, 1.0), (90.0, 2.0)])
def test_spot_light_cone(renderer, cutoff, exponent):
    height = 2.0
    light = {
        "type": "spot",
        "position": [0, height, 0],
        "direction": [0, -1, 0],
        "cutoff_deg": cutoff,
        "exponent": exponent,
    }
    pixels = renderer.render(_plane_scene([light])).pixels[..., 0].astype(float)
    rows, cols, x, z = _sample_points()
    d = np.sqrt(x * x + z * z + height * height)
    cos_angle = height / d  # −L·D with D = −y
    angle = np.degrees(np.arccos(cos_angle))
    f_spot = np.where(angle <= cutoff, cos_angle**exponent, 0.0)
    expected = f_spot * cos_angle  # f_a = 1, N·L = cos_angle
    away_from_edge = np.abs(angle - cutoff) > 0.5
    err = np.abs(pixels[rows, cols] - 255 * expected)[away_from_edge]
    assert err.max() <= 1.0, err.max()
    if cutoff < 40:
        assert (angle > cutoff + 0.5).sum() > 50 and (pixels[rows, cols][angle > cutoff + 0.5] == 0).all()
        assert (angle < cutoff - 0.5).sum() > 20


def test_ambient_is_not_attenuated_or_coned(renderer):
    """k_a·I_a is added whatever f_a and f_spot are (SCENE.md's equation)."""
    light = {
        "type": "spot",
        "position": [0, 2, 0],
        "direction": [0, -1, 0],
        "cutoff_deg": 5,
        "ambient": [0.4, 0.2, 0.1],
        "attenuation": {"constant": 4, "linear": 0, "quadratic": 0},
    }
    s = _plane_scene([light]).model_copy(update={"material": scene(material={"ambient": [0.5, 1, 1]}).material})
    pixels = renderer.render(s).pixels.astype(float)
    rows, cols, x, z = _sample_points()
    outside = np.degrees(np.arctan2(np.hypot(x, z), 2.0)) > 6
    got = pixels[rows[outside], cols[outside]]
    assert np.abs(got - 255 * np.array([0.2, 0.2, 0.1])).max() <= 0.51
