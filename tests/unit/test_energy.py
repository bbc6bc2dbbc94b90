"""The lecture's closing question, "is the Phong model physically correct? No", as tests:
white-furnace albedo a(v) = ∫ f_r cos θ dω of each model, in float64.

The quadrature (server/reference/energy.py) is checked first against closed forms; its
measured error there is ≤ 1.2e-6, so "never exceeds 1" is asserted as a ≤ 1 + 5e-6.
"""

from __future__ import annotations

import math

import pytest

from server.reference.brdf import normalization
from server.reference.energy import albedo
from server.scene.schema import Material

QUADRATURE = 5e-6
VIEW_ANGLES = (0, 20, 40, 60, 75, 85)
SHININESS = (0, 0.5, 1, 2, 5, 20, 100, 1000, 10000)
ROUGHNESS = (0.045, 0.1, 0.25, 0.5, 0.75, 1.0)


def test_quadrature_against_closed_forms():
    m = Material(shininess=7)
    # Lambert σ/π with σ = 1 reflects everything, at any view angle.
    for angle in (0, 50, 85):
        assert abs(albedo("normalized_phong", m, angle, k_d=1, k_s=0) - 1) < 1.2e-6
    # Lewis's (n+2)/2π lobe at normal incidence: exactly 1.
    assert abs(albedo("normalized_phong", m, 0) - 1) < 1.2e-6
    # The lecture's Phong highlight read as a BRDF, at normal incidence: 2π/(n+1).
    assert abs(albedo("phong", m, 0) - 2 * math.pi / 8) < 1e-5


@pytest.mark.parametrize("lighting", ["normalized_phong", "normalized_blinn_phong"])
def test_normalised_lobes_never_exceed_one(lighting):
    worst = max(albedo(lighting, Material(shininess=n), a, n_theta=512, n_phi=256) for n in SHININESS for a in VIEW_ANGLES)
    assert worst <= 1 + QUADRATURE, worst


def test_ggx_never_exceeds_one():
    """F = 1 (the furnace) and single scattering: GGX loses energy at high roughness
    (measured a(0°) = 0.31 at roughness 1) but never gains it."""
    values = [albedo("ggx", Material(roughness=r), a, n_theta=512, n_phi=256) for r in ROUGHNESS for a in VIEW_ANGLES]
    assert max(values) <= 1 + QUADRATURE, max(values)
    assert albedo("ggx", Material(roughness=1.0), 0) < 0.35


@pytest.mark.parametrize(
    "lighting, material",
    [
        ("ggx", Material(roughness=0.045)),
        ("ggx", Material(roughness=0.5)),
        ("normalized_phong", Material(shininess=1)),
        ("normalized_blinn_phong", Material(shininess=1)),
        ("normalized_blinn_phong", Material(shininess=10000)),
    ],
)
def test_grazing_view(lighting, material):
    """89° from the normal a sharp lobe is cut by the horizon: the quadrature needs 2048 × 1024
    nodes there (the GGX 0.045 value moves by 4e-7 from 2048 to 4096 nodes; measured 0.99206)."""
    assert albedo(lighting, material, 89, n_theta=2048, n_phi=1024) <= 1 + QUADRATURE


def test_plain_phong_is_not_energy_conserving():
    """Where the lecture's formulas create energy: k_d = 1 reflects π times the light, and
    the highlight of a low shininess reflects more than arrives (2π/(n+1) > 1 for n < 5.28)."""
    m = Material(shininess=1)
    assert albedo("lambert", m, 0, k_d=1, k_s=0) == pytest.approx(math.pi, rel=1e-5)
    assert albedo("phong", m, 0) == pytest.approx(math.pi, rel=1e-5)
    assert albedo("blinn_phong", m, 0) > 5
    assert albedo("phong", Material(shininess=5), 0) > 1
    assert albedo("phong", Material(shininess=6), 0) < 1
    # …and how far off: the normalised lobe at the same n is exactly 1.
    assert albedo("normalized_phong", m, 0) == pytest.approx(1, abs=QUADRATURE)


def test_approximate_blinn_factor_would_overshoot():
    """Why the exact Blinn-Phong factor: (n+8)/(8π) puts the albedo above 1 at small n."""
    for n in (1, 2, 4):
        exact = albedo("normalized_blinn_phong", Material(shininess=n), 0)
        approx = exact * ((n + 8) / (8 * math.pi)) / normalization("normalized_blinn_phong", n)
        assert exact <= 1 + QUADRATURE and approx > 1.01, (n, exact, approx)
