"""The GLSL unit-test harness: the real chunks (reflect_direct of every model, distance_factor,
spot_factor, pow_safe, normalize_or) on thousands of float32 inputs, against the float64
reference functions.  The inputs are rounded to float32 first, so both sides see the same
numbers and the difference is the GPU's arithmetic alone.

Tolerance for reflect_direct, per case and channel: |gpu − ref| ≤ 1e-6 + 1e-4·|ref| + P,
where P is how far the float64 result moves when each of the nine input components (N, L,
V) moves by KAPPA ulps of 1 (the largest change of the two signs, summed over components).
So the GPU may be off by what a few float32 roundings of its inputs explain, and no more:
that is pow(x, n)'s n·δx/x on a sharp lobe, and N·L's δ/(N·L) at a grazing light, where a
product like 1114·N·L (the normalised 1e4 lobe at its peak) carries N·L's absolute error
of ~1e-7.  A fixed relative tolerance cannot say both; it failed on a case with
N·L = 1e-6 at the peak of that lobe.  Measured in docs/numerics.md.
"""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest

from server.reference.brdf import blinn_lobe, phong_lobe
from server.reference.lighting import distance_factor, direct, spot_factor
from server.scene.parse import parse_scene
from server.gpu.harness import Harness, material_uniforms, spot_uniforms

CASES = 4096
# Input perturbation, in ulps of 1 (2^-24), that the GPU's float32 result may reflect.
# Measured: the worst case over 300 draws of 4096 cases per model needs 0.45 of it
# (Blinn-Phong and normalised Blinn-Phong at n = 1e4; docs/numerics.md).
KAPPA = 8
ULP = 2.0**-24


def _seed(*parts) -> int:
    """A seed that is the same in every process (Python's hash() of a str is not)."""
    return zlib.crc32(repr(parts).encode())


def f32(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float32).astype(np.float64)


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _cases(rng, shininess: float):
    """N, L, V: random front-facing triples, a quarter of them near the highlight (V close
    to the mirror direction, within the lobe's width), and the special cases."""
    n = _unit(rng.normal(size=(CASES, 3)))
    l = _unit(rng.normal(size=(CASES, 3)))
    l = np.where((np.sum(n * l, 1) < 0)[:, None], -l, l)
    v = _unit(rng.normal(size=(CASES, 3)))
    v = np.where((np.sum(n * v, 1) < 0)[:, None], -v, v)
    near = slice(0, CASES // 4)
    r = 2 * np.sum(n[near] * l[near], 1, keepdims=True) * n[near] - l[near]
    width = 1.0 / math.sqrt(max(shininess, 1.0))
    v[near] = _unit(r + width * rng.normal(size=r.shape))
    z, x = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    special = [
        (z, x, z),  # N·L = 0 exactly
        (z, _unit(np.array([1.0, 0.0, 1e-6])), z),  # grazing light, N·L = 1e-6
        (z, _unit(np.array([1.0, 0.0, 1e-3])), _unit(np.array([-1.0, 0.0, 1e-3]))),  # grazing both
        (z, _unit(np.array([0.3, 0.4, 0.5])), -_unit(np.array([0.3, 0.4, 0.5]))),  # L = −V: no half vector
        (z, z, z),  # L = V = N: the peak
        (z, _unit(np.array([0.0, 1.0, 1.0])), x),  # V ⟂ N
        (z, -z, z),  # light straight below
    ]
    for i, (sn, sl, sv) in enumerate(special):
        n[-1 - i], l[-1 - i], v[-1 - i] = sn, sl, sv
    return f32(n), f32(l), f32(v)


MODELS = [
    ("lambert", {}),
    *[("phong", {"shininess": s}) for s in (0, 1e-4, 1, 200, 1e4, 1e6)],
    *[("blinn_phong", {"shininess": s}) for s in (0, 1e-4, 1, 200, 1e4, 1e6)],
    *[("normalized_phong", {"shininess": s}) for s in (0, 1, 200, 1e4)],
    *[("normalized_blinn_phong", {"shininess": s}) for s in (0, 1, 200, 1e4)],
    *[("ggx", {"roughness": r, "metallic": m}) for r in (0.0, 0.3, 1.0) for m in (0.0, 1.0)],
]


def perturbation(f, n, l, v, delta: float):
    """f(n, l, v) in float64, and how far it moves when one component of one input moves
    by ±delta: the larger of the two signs, summed over the nine components (first-order
    worst case; at a step, such as N·L = 0, it is the step's height)."""
    ref = f(n, l, v)
    moved = np.zeros_like(ref)
    for which in range(3):
        for j in range(3):
            largest = np.zeros_like(ref)
            for sign in (1.0, -1.0):
                x = [n.copy(), l.copy(), v.copy()]
                x[which][:, j] += sign * delta
                largest = np.maximum(largest, np.abs(f(*x) - ref))
            moved += largest
    return ref, moved


@pytest.fixture(scope="module")
def harness(renderer):
    return Harness(renderer)


@pytest.mark.parametrize("lighting, material", MODELS, ids=[f"{m}-{p}" for m, p in MODELS])
def test_reflect_direct_matches_float64(harness, lighting, material):
    rng = np.random.default_rng(_seed(lighting, material))
    s = parse_scene({"lighting": lighting, "material": dict(material, specular=[0.7, 0.7, 0.7], diffuse=[0.5, 0.2, 0.7])})
    exponent = s.material.shininess if lighting != "ggx" else 2 / max(s.material.roughness, 0.045) ** 4
    n, l, v = _cases(rng, exponent)
    gpu = harness.run(lighting, "reflect", n, l, v, material_uniforms(lighting, s.material))[:, :3]
    ref, moved = perturbation(lambda *x: direct(s, *x, np.ones(3), np.ones(3)), n, l, v, KAPPA * ULP)
    assert np.isfinite(gpu).all()
    tol = 1e-6 + 1e-4 * np.abs(ref) + moved
    excess = np.abs(gpu - ref) / tol
    worst = int(np.argmax(excess.max(axis=1)))
    assert excess.max() <= 1.0, (excess.max(), n[worst], l[worst], v[worst], gpu[worst], ref[worst])
    # The tolerance can fail: it rejects a result 0.1 % off (on a share of lit cases measured
    # at 0.70–1.0, but 0.006 for a metal at the roughness floor, all highlight), and a lobe
    # with its exponent 1 % off wherever float32 can tell (1 ≤ n ≤ 1e4 and GGX below roughness
    # 1: excess 3.3–265; at n = 1e6, x^1.01n and x^n differ by less than float32 resolves).
    assert (0.001 * np.abs(ref) > tol).any()
    if (lighting != "lambert" and 1 <= exponent <= 1e4) or (lighting == "ggx" and s.material.roughness < 1):
        wrong = s.model_copy(update={"material": s.material.model_copy(update={
            "shininess": s.material.shininess * 1.01, "roughness": max(s.material.roughness, 0.045) * 1.01})})
        assert (np.abs(direct(wrong, n, l, v, np.ones(3), np.ones(3)) - ref) > tol).any()
    # The special cases exactly: nothing where N·L ≤ 0, the defined value at L = −V.
    assert np.all(gpu[-1] == 0) and np.all(gpu[-7] == 0)
    if lighting in ("blinn_phong", "normalized_blinn_phong") and exponent > 0:
        # L = −V (lit, so V is below the surface): −N stands in for H, so only the diffuse
        # term is left: k_d · N·L (over π for the normalised model).
        n_dot_l = 0.5 / math.sqrt(0.5)
        diffuse = np.array([0.5, 0.2, 0.7]) * n_dot_l / (math.pi if lighting.startswith("normalized") else 1.0)
        assert np.allclose(gpu[-4], diffuse, rtol=1e-6), (gpu[-4], diffuse)


def _below_horizon(rng, count: int):
    """N, L, V with the light below the surface's horizon, N·L from −1e-5 (grazing) to
    −0.76, and V above it where a highlight would show were it not gated: R·V > 0 and
    N·H > 0.  With L = cos α·T + sin α·N (α < 0) and V ∝ −T + β·N + γ·S, R·V > 0 needs
    β < cot |α|, and N·H > 0 needs β/|V| > |sin α|.  A third of the cases put V within a
    few |α| of the mirror direction R (just below the horizon), where sharp lobes peak."""
    draws = 4 * count
    n = _unit(rng.normal(size=(draws, 3)))
    t = _unit(np.cross(n, rng.normal(size=(draws, 3))))
    s = np.cross(n, t)
    alpha = -(10.0 ** rng.uniform(-5, np.log10(0.85), draws))[:, None]
    l = np.cos(alpha) * t + np.sin(alpha) * n
    lo, hi = 1.05 * np.abs(np.sin(alpha)), 1.0 / np.tan(np.abs(alpha))
    beta = lo + (hi - lo) * rng.uniform(0.02, 0.98, (draws, 1))
    v = _unit(-t + beta * n + 0.3 * rng.normal(size=(draws, 1)) * s)
    mirror = np.arange(draws) % 3 == 0
    r = np.sin(alpha) * n - np.cos(alpha) * t
    near = _unit(r + 2.5 * np.abs(np.sin(alpha)) * n + 0.5 * np.abs(alpha) * rng.normal(size=(draws, 1)) * s)
    v = np.where(mirror[:, None], near, v)
    n, l, v = f32(n), f32(l), f32(v)
    n_dot_l = np.sum(n * l, 1)
    r = 2 * n_dot_l[:, None] * n - l
    h = _unit(l + v)
    # |N·L| > 1e-6: float32's dot product keeps its sign (its error is a few 1e-8).
    keep = (n_dot_l < -1e-6) & (np.sum(r * v, 1) > 0) & (np.sum(n * h, 1) > 0)
    assert keep.sum() >= count, keep.sum()
    idx = np.where(keep)[0][:count]
    return n[idx], l[idx], v[idx]


@pytest.mark.parametrize("lighting, material", MODELS, ids=[f"{m}-{p}" for m, p in MODELS])
def test_no_highlight_below_the_horizon(harness, lighting, material):
    """SCENE.md's gate: spec = 0 where N·L ≤ 0, for every model, on cases where the lobe
    itself is not zero (R·V > 0 and N·H > 0): the GPU gives exactly nothing, as the
    reference does.  Measured: 0 on every case of every model.  For Phong and Blinn-Phong,
    whose lobe does not carry N·L, an ungated highlight k_s·lobe would be over the
    tolerance on a share of the cases, checked below (Phong / Blinn-Phong: 100 % at n ≤ 1;
    29 / 9 % at 200; 22 / 1.1 % at 1e4; 15 / 0.1 % at 1e6: below the horizon N·H stays
    under ~0.71, so a sharp Blinn-Phong lobe is all but zero there anyway)."""
    rng = np.random.default_rng(_seed("below the horizon", lighting, material))
    s = parse_scene({"lighting": lighting, "material": dict(material, specular=[0.7, 0.7, 0.7], diffuse=[0.5, 0.2, 0.7])})
    n, l, v = _below_horizon(rng, CASES)
    gpu = harness.run(lighting, "reflect", n, l, v, material_uniforms(lighting, s.material))[:, :3]
    ref, moved = perturbation(lambda *x: direct(s, *x, np.ones(3), np.ones(3)), n, l, v, KAPPA * ULP)
    assert np.all(ref == 0.0) and np.all(moved == 0.0)  # no case within float32 of the horizon
    tol = 1e-6 + 1e-4 * np.abs(ref) + moved
    worst = int(np.argmax(np.abs(gpu).max(axis=1)))
    assert np.all(np.abs(gpu) <= tol), (gpu[worst], n[worst], l[worst], v[worst])
    if lighting in ("phong", "blinn_phong"):
        lobe = (phong_lobe if lighting == "phong" else blinn_lobe)(n, l, v, s.material.shininess)
        assert (0.7 * lobe[:, None] > tol).any()


def test_distance_factor_matches_float64_from_tiny_to_huge(harness):
    """c from 1e-30 to 1e9, d from 0 to 1e9: f_a = min(1/(c1 + c2 d + c3 d²), 1)."""
    rng = np.random.default_rng(7)
    c = f32(10.0 ** rng.uniform(-30, 9, size=(CASES, 3)) * (rng.random((CASES, 3)) < 0.8))
    c[:, 0] = np.where(c.sum(1) == 0, 1.0, c[:, 0])  # the schema rejects c = 0
    d = f32(np.concatenate([[0.0, 1e-30, 1e9], 10.0 ** rng.uniform(-6, 9, CASES - 3)]))
    gpu = harness.run("phong", "distance_factor", c, d[:, None])[:, 0]
    ref = distance_factor(c[:, 0], c[:, 1], c[:, 2], d)
    assert np.isfinite(gpu).all() and ((gpu >= 0) & (gpu <= 1)).all()
    # Measured worst: 3.6e-7 relative (a float32 sum of three terms, a division).
    assert np.all(np.abs(gpu - ref) <= 1e-30 + 1e-6 * ref), np.max(np.abs(gpu - ref) / np.maximum(ref, 1e-38))


@pytest.mark.parametrize("cutoff, exponent", [(30, 0), (30, 1), (30, 1e4), (0.01, 1), (89.99, 2), (90, 0), (90, 1e4)])
def test_spot_factor_matches_float64_at_extreme_cones(harness, cutoff, exponent):
    rng = np.random.default_rng(int(cutoff * 100 + exponent))
    axis = _unit(np.array([0.2, -0.3, -1.0]))
    # Directions spread around −axis, within a few cutoffs of it.
    spread = math.radians(min(3 * cutoff, 180))
    theta = rng.uniform(0, spread, CASES)
    helper = _unit(np.cross(axis, [1.0, 0.0, 0.0]))
    other = np.cross(axis, helper)
    phi = rng.uniform(0, 2 * math.pi, CASES)
    towards = np.cos(theta)[:, None] * axis + np.sin(theta)[:, None] * (np.cos(phi)[:, None] * helper + np.sin(phi)[:, None] * other)
    l = f32(-towards)  # L points from the surface to the light
    gpu = harness.run("phong", "spot", l, uniforms=spot_uniforms(axis, cutoff, exponent))[:, 0]
    # The reference takes exact unit vectors: a float32-rounded unit vector is off by 6e-8
    # in length, more than 1 − cos(0.01°) = 1.5e-8.
    ref = spot_factor(np.sum(-_unit(l) * axis, axis=1), cutoff, exponent)
    assert np.isfinite(gpu).all()
    # The cone's edge is a step: a case within float32's resolution of it (1e-6 rad) may
    # fall either way.  Away from the edge: one cosine, so pow(x, n)'s n·δx/x alone, with
    # δx a few ulps (rtol = 1e-4 + 4e-7·n, 6.7 ulps; deterministic seeds, all pass).
    angle = np.arctan2(np.linalg.norm(np.cross(-l, axis), axis=1), np.sum(-l * axis, axis=1))
    away = np.abs(angle - math.radians(cutoff)) > 1e-6 * (1 + math.radians(cutoff))
    rtol = 1e-4 + 4e-7 * exponent
    assert np.all(np.abs(gpu - ref)[away] <= 1e-6 + rtol * ref[away])
    assert (~away).mean() < 0.01


def test_pow_safe_and_normalize_or_define_the_undefined(harness):
    """pow_safe(0, 0) = 1 (the limit x^e → 1 as e → 0), pow_safe(0, e > 0) = 0;
    normalize_or of the zero vector, or of one whose squared length underflows float32,
    is the fallback +z.  (Inputs below float32's smallest normal number, 1.2e-38, are
    flushed to zero by llvmpipe; the schema's bounds keep scenes far from them.)"""
    a = np.array([[0, 0], [0, 1e-4], [0, 1e6], [1, 1e6], [1e-30, 2], [0.5, 0], [0.999, 1e6], [1e-30, 1e-4]])
    b = np.array([[0, 0, 0], [1e-30, 0, 0], [3, 4, 0], [1e18, 1e18, 0], [-2, 0, 0], [1e-19, 0, 0], [0, 0, 0], [0, 1, 0]])
    gpu = harness.run("phong", "numerics", a, b)
    ref_pow = np.where(a[:, 1] == 0, 1.0, f32(a[:, 0]) ** a[:, 1])
    assert np.isfinite(gpu).all()
    assert np.allclose(gpu[:, 0], ref_pow, rtol=1e-4, atol=1e-30), (gpu[:, 0], ref_pow)
    assert np.array_equal(gpu[0, 1:], [0, 0, 1]) and np.array_equal(gpu[1, 1:], [0, 0, 1])
    assert np.allclose(gpu[2, 1:], [0.6, 0.8, 0]) and np.allclose(gpu[4, 1:], [-1, 0, 0])
    assert np.allclose(gpu[3, 1:], [math.sqrt(0.5), math.sqrt(0.5), 0], rtol=1e-6)
