"""The quality block's knobs, each against the float64 reference (docs/tradeoff.md has the
whole trade).  Every tolerance below is a measured value with a margin; the measurement is
written beside it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from server.assets import builtin
from server.assets.store import cubemap_asset
from server.encode import decode_png16, encode_png
from server.reference import reference_image
from server.scene.parse import parse_scene
from server.render.warnings import render_warnings
from tests.support import interior, smooth_sky

BASE = dict(
    width=128, height=128, mesh={"primitive": "sphere", "subdivisions": 7},
    lights=[{"type": "directional", "direction": [-1, -1, -1]}], material={"shininess": 30},
)


def _errors(image: np.ndarray, truth: np.ndarray, mask: np.ndarray, scale: float) -> tuple[float, float]:
    d = np.abs(image - truth)[mask] * scale
    return float(d.max()), float(np.sqrt(np.mean(d * d)))


@pytest.mark.parametrize(
    "precision, max_tol, rms_tol",
    [
        # Measured (1/65535): rgba16f max 33.5 RMS 9.2 (half floats keep 11 bits);
        # rgba32f max 5.7 RMS 0.65 (the float32 shader arithmetic and the mesh itself).
        ("rgba16f", 64, 16),
        ("rgba32f", 12, 2),
    ],
)
def test_float_target_with_16_bit_png(renderer, precision, max_tol, rms_tol):
    s = parse_scene(dict(BASE, quality={"precision": precision, "png_bits": 16}))
    result = renderer.render(s)
    ref = reference_image(s)
    png = encode_png(result.channels(16))
    decoded = decode_png16(png)  # the bytes a client gets, not the array behind them
    assert decoded.dtype == np.uint16 and decoded.shape == (128, 128, 3)
    mask = interior(ref.mask, result.coverage, margin=3)
    worst, rms = _errors(decoded / 65535.0, ref.color, mask, 65535.0)
    assert worst <= max_tol and rms <= rms_tol, (worst, rms)


def test_an_8_bit_target_is_limited_by_its_rounding(renderer):
    """rgba8's error is the rounding to 8 bits: RMS ≈ 65535/255/√12 = 74 (measured 70.6)
    — the float targets beat it by an order of magnitude or more."""
    s = parse_scene(BASE)
    result = renderer.render(s)
    ref = reference_image(s)
    mask = interior(ref.mask, result.coverage, margin=3)
    _, rms = _errors(result.pixels / 255.0, ref.color, mask, 65535.0)
    assert 55 <= rms <= 85, rms
    # And the 8-bit pixels are round(255 c) of the truth to within one step.
    worst, _ = _errors(result.pixels / 255.0, ref.color, mask, 255.0)
    assert worst <= 1.0, worst


def _area_reference(s, k: int = 8) -> np.ndarray:
    """The pixel's average over its area: the reference at k×k points per pixel."""
    big = s.model_copy(update={"width": s.width * k, "height": s.height * k})
    return reference_image(big).color.reshape(s.height, k, s.width, k, 3).mean(axis=(1, 3))


def test_supersampling_converges_to_the_area_average(renderer):
    """Measured RMS over the whole image (1/255, msaa 0): s=1 2.34, s=2 0.71, s=3 0.43,
    s=4 0.29; with msaa 4 as well: 0.92, 0.28, 0.16, 0.11."""
    truth = _area_reference(parse_scene(dict(BASE, msaa=0)))
    rms = {}
    for msaa in (0, 4):
        for ss in (1, 2, 4):
            s = parse_scene(dict(BASE, msaa=msaa, quality={"supersample": ss, "precision": "rgba32f"}))
            result = renderer.render(s)
            assert result.pixels.shape == (128, 128, 3)
            rms[msaa, ss] = _errors(result.linear, truth, np.ones((128, 128), bool), 255.0)[1]
    for msaa in (0, 4):
        assert rms[msaa, 1] > rms[msaa, 2] > rms[msaa, 4], rms
        assert rms[msaa, 4] < 0.2 * rms[msaa, 1], rms
    assert rms[0, 4] <= 0.45 and rms[4, 4] <= 0.2, rms
    assert rms[4, 1] < rms[0, 1], rms  # MSAA alone helps too


def test_reversed_z_float_depth_resolves_what_24_bits_cannot(renderer):
    """A slab 0.01 thick, 50 units away, near/far = 1e-5/100 (ratio 1e-7).  Its far face is
    drawn after the near one, so wherever the depths tie the far face shows.  Measured: with
    24-bit depth the far face shows on 100 % of the slab; with reversed-Z float depth on 0 %."""
    wrong = {}
    for depth in ("unorm24", "reversed_float"):
        s = parse_scene(dict(
            width=96, height=96, msaa=0, mesh={"primitive": "cube"},
            model={"translate": [0, 0, -47], "scale": [1, 1, 0.01], "rotate_deg": [0, 180, 0]},
            camera={"eye": [0, 0, 3], "near": 1e-5, "far": 100, "fov_y_deg": 3}, shading="flat", lighting="lambert",
            lights=[{"type": "directional", "direction": [0, 0, -1]}],
            material={"ambient": [0.2, 0, 0], "diffuse": [0, 0.8, 0]}, quality={"depth": depth},
        ))
        result = renderer.render(s)
        ref = reference_image(s, geometry="mesh")
        mask = ref.mask & (result.coverage > 0.99)
        bad = (np.abs(result.pixels - ref.quantized()).max(-1) > 2) & mask
        wrong[depth] = bad.sum() / mask.sum()
    assert wrong["unorm24"] > 0.9 and wrong["reversed_float"] == 0.0, wrong


def test_reversed_z_renders_an_ordinary_scene_like_the_default(renderer, assets):
    """Same picture at ordinary depth ranges, skybox included (it moves to depth 0)."""
    scene = dict(BASE, environment={"cubemap": "builtin:sky", "skybox": True}, model={"translate": [0.3, 0, 0]})
    a = renderer.render(parse_scene(scene))
    b = renderer.render(parse_scene(dict(scene, quality={"depth": "reversed_float"})))
    diff = np.abs(a.pixels.astype(int) - b.pixels)
    assert diff.max() <= 1 and (diff > 0).mean() < 0.001, (diff.max(), (diff > 0).mean())


@pytest.fixture(scope="module")
def smooth_cube(assets):
    return assets.store.put("cubemap", *cubemap_asset(builtin.cube_faces(smooth_sky, 128)))[0]


def test_glossy_reflection_monte_carlo_converges_and_prefiltering_is_biased(renderer, smooth_cube):
    """Roughness 0.5 on a sphere in a smooth environment; reference: 48² stratified lobe
    directions per pixel in float64.  Measured RMS (1/255): prefiltered 2.85; Monte Carlo
    16 → 1.01, 64 → 0.29, 256 → 0.082 (1024 → 0.027)."""
    base = dict(width=96, height=96, mesh={"primitive": "sphere", "subdivisions": 6}, lights=[],
                environment={"cubemap": smooth_cube, "skybox": False, "reflect": {"roughness": 0.5}},
                camera={"eye": [0.5, 0.6, 3]})
    ref = reference_image(parse_scene(base), environments={smooth_cube: smooth_sky})
    rms = {}
    for q in ({"environment": "prefiltered"}, *({"environment": "monte_carlo", "environment_samples": n} for n in (16, 64, 256))):
        s = parse_scene(dict(base, quality=dict(q, precision="rgba32f")))
        result = renderer.render(s)
        assert np.isfinite(result.linear).all()
        mask = interior(ref.mask, result.coverage, margin=3)
        rms[q.get("environment_samples", 0)] = _errors(result.linear, ref.color, mask, 255.0)[1]
    assert rms[16] > rms[64] > rms[256], rms
    # Prefiltering's error is a bias of the mip lookup (deterministic: 2.848 on every run),
    # not noise, so its bound sits just above it; it was 4.0.  Monte Carlo at 256: 0.082.
    assert rms[256] <= 0.2 and rms[0] <= 3.0, rms
    assert rms[64] < rms[0]  # 64 samples beat the mip lookup here, at ~13× its draw time


def test_roughness_zero_is_the_mirror_whatever_the_quality(renderer, smooth_cube):
    scene = dict(BASE, environment={"cubemap": smooth_cube, "skybox": False, "reflect": {"strength": 0.6}})
    mirror = renderer.render(parse_scene(scene))
    for mode in ("prefiltered", "monte_carlo"):
        other = renderer.render(parse_scene(dict(scene, quality={"environment": mode})))
        assert other.key.environment == "mirror" and np.array_equal(mirror.pixels, other.pixels)


def test_pixels_per_triangle_matches_the_sphere_silhouette(renderer):
    """A unit sphere 3 away under a 45° field of view covers a disc of radius
    tan(asin(1/3)) / tan(22.5°) · H/2 pixels; per triangle, that over 20·4^s."""
    for subdivisions, size in ((3, 256), (7, 128)):
        s = parse_scene(dict(BASE, width=size, height=size, mesh={"primitive": "sphere", "subdivisions": subdivisions}))
        result = renderer.render(s)
        radius = math.tan(math.asin(1 / 3)) / math.tan(math.radians(22.5)) * size / 2
        expected = math.pi * radius**2 / (20 * 4**subdivisions)
        assert result.pixels_per_triangle == pytest.approx(expected, rel=0.01)
        # The lecture's threshold: fewer than 5 pixels per triangle is too complex a mesh.
        warnings = render_warnings(result)  # the render process's policy (server/worker/render_warnings.py)
        assert bool(warnings) == (expected < 5), (expected, warnings)
