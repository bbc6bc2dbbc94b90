"""GGX's image-based lighting (docs/models.md, "Image-based lighting"): the split sum and the
GPU's Monte Carlo against the float64 reference's Monte Carlo of the same BRDF over the same
cubemap texels (server/reference/ibl.py), the white furnace against the float64 quadrature
of server/reference/energy.py, and the precomputed parts against closed forms.

Errors are in 1/255 over the sphere's interior pixels, binned by the view angle θ_v (between
N and V); each bound is the measured value (rgba32f target, 80², msaa 0, noted beside it)
with a margin."""

from __future__ import annotations

import math

import numpy as np
import pytest

from server.assets import builtin
from server.assets.store import cubemap_asset
from server.errors import ShadeplayError
from server.gpu import ibl
from server.reference import reference_image
from server.reference.energy import albedo
from server.reference.ibl import cubemap_radiance, ggx_environment, specular_albedo
from server.scene.schema import Material
from server.shading.compose import program_source
from server.shading.features import FeatureKey
from tests.support import interior, scene

SIZE = 80
SKY = {"builtin:sky": cubemap_radiance(builtin.sky())}
GOLD = [1.0, 0.766, 0.336]  # Hoffman's linear f0 of gold (Filament's table)
BINS = ((0, 30), (30, 60), (60, 75))
_references: dict = {}


@pytest.fixture(scope="module")
def white_cube(assets):
    return assets.store.put("cubemap", *cubemap_asset(np.full((6, 16, 16, 3), 255, np.uint8)))[0]


def _sphere(cubemap="builtin:sky", material=None, **fields):
    base = dict(
        lighting="ggx", lights=[], width=SIZE, height=SIZE, msaa=0,
        environment={"cubemap": cubemap, "skybox": False, "reflect": {}},
        material=material or {}, quality={"precision": "rgba32f"},
    )
    quality = dict(base["quality"], **fields.pop("quality", {}))
    return scene(**(base | fields | {"quality": quality}))


def _view_angle(ref, s) -> np.ndarray:
    to_eye = np.asarray(s.camera.eye) - ref.points
    to_eye /= np.linalg.norm(to_eye, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.sum(ref.normals * to_eye, axis=-1), -1, 1)))


def _binned(image, truth, mask, angle) -> dict:
    """{(lo, hi): (max, rms)} of |image − truth| in 1/255 per view-angle bin."""
    out = {}
    for lo, hi in BINS:
        d = np.abs(image - truth)[mask & (angle >= lo) & (angle < hi)] * 255.0
        assert d.size > 0, (lo, hi)
        out[(lo, hi)] = (float(d.max()), float(np.sqrt(np.mean(d * d))))
    return out


def _reference(s, key):
    """The reference image of a scene, made once per module (each costs seconds)."""
    if key not in _references:
        _references[key] = reference_image(s, environments=SKY, ibl_samples=1024)
    return _references[key]


# --- the white furnace --------------------------------------------------------------------


def _furnace(renderer, white_cube, roughness, mode, samples=256):
    s = _sphere(white_cube, {"metallic": 1.0, "diffuse": [1, 1, 1], "roughness": roughness},
                quality={"environment": mode, "environment_samples": samples})
    result = renderer.render(s)
    ref = reference_image(s.model_copy(update={"environment": None}))  # the geometry: normals and points
    angle = _view_angle(ref, s)
    mask = interior(ref.mask, result.coverage) & (angle < 80)
    grid = np.arange(0.0, 81.0, 1.0)
    table = np.array([albedo("ggx", Material(roughness=roughness), t, n_theta=256, n_phi=128) for t in grid])
    truth = np.interp(angle, grid, table)
    d = np.abs(result.color[..., 0] - truth)[mask] * 255
    assert (result.color[..., 0][mask] <= 1.0 + 1e-6).all()  # never more than arrives
    return float(d.max()), float(np.sqrt(np.mean(d * d)))


@pytest.mark.parametrize("roughness", [0.1, 0.3, 0.6, 1.0])
def test_white_furnace_split_sum_is_the_lobes_albedo(renderer, white_cube, roughness):
    """A uniform white environment, F0 = 1 (metallic 1, white base): every pixel is the GGX
    lobe's directional albedo a(θ_v) with F = 1, by the float64 quadrature of energy.py (≤ 1
    everywhere; 0.31 at roughness 1 and normal incidence: single scattering).  It holds the
    DFG table (A + B) and shows that prefiltering keeps a constant constant.  Measured over
    θ_v < 80°: max 0.03–0.21/255, RMS 0.014–0.067/255 (the table's quadrature and its
    bilinear lookup)."""
    worst, rms = _furnace(renderer, white_cube, roughness, "prefiltered")
    assert worst <= 0.5 and rms <= 0.15, (worst, rms)


@pytest.mark.parametrize("roughness", [0.3, 0.6])
def test_white_furnace_monte_carlo_converges_to_the_albedo(renderer, white_cube, roughness):
    """The GPU's Monte Carlo in the furnace: only its weights vary, so the error is the
    estimator's own, largest at grazing view angles where the weights spread most.  Measured
    at 256 samples: max 6.2/255 and RMS 1.08/255 (roughness 0.3), max 4.4 and RMS 0.80 (0.6),
    over θ_v < 80°, hence the bounds above 2/255 and 0.6/255; from 64 to 256 samples the RMS
    falls to 0.37 and 0.23 of itself (plain Monte Carlo would give 1/√4 = 0.5; Hammersley
    points converge faster)."""
    worst, rms = _furnace(renderer, white_cube, roughness, "monte_carlo", 256)
    _, rms_64 = _furnace(renderer, white_cube, roughness, "monte_carlo", 64)
    assert worst <= 8.0 and rms <= 1.4, (worst, rms)
    assert rms <= 0.6 * rms_64, (rms, rms_64)


# --- the sky, against the reference's Monte Carlo --------------------------------------------


@pytest.mark.parametrize("roughness", [0.1, 0.3, 0.6, 1.0])
@pytest.mark.parametrize("mode", ["prefiltered", "monte_carlo"])
def test_gold_sphere_under_the_sky(renderer, roughness, mode):
    """A gold sphere (metallic 1) lit only by builtin:sky: its reflection is tinted by F0 and
    blurred by its own roughness, as the reference's Monte Carlo of the same BRDF says."""
    material = {"metallic": 1.0, "diffuse": GOLD, "roughness": roughness}
    s = _sphere(material=material, quality={"environment": mode, "environment_samples": 256})
    result = renderer.render(s)
    ref = _reference(s, ("gold", roughness))
    errors = _binned(result.color, ref.color, interior(ref.mask, result.coverage), _view_angle(ref, s))
    print(f"gold {mode} r={roughness}:", {k: (round(a, 2), round(b, 2)) for k, (a, b) in errors.items()})
    for bin_, (worst, rms) in errors.items():
        bound_max, bound_rms = SKY_BOUNDS[mode][roughness][bin_]
        assert worst <= bound_max and rms <= bound_rms, (bin_, worst, rms)
    # Gold is gold: the reflection's blue is well under its red.
    m = interior(ref.mask, result.coverage)
    assert result.color[..., 2][m].mean() < 0.6 * result.color[..., 0][m].mean()


@pytest.mark.parametrize("mode", ["prefiltered", "monte_carlo"])
def test_dielectric_sphere_under_the_sky(renderer, mode):
    """Metallic 0: the diffuse term (spherical harmonics, or cosine samples) dominates."""
    material = {"metallic": 0.0, "diffuse": [0.8, 0.3, 0.2], "roughness": 0.5}
    s = _sphere(material=material, quality={"environment": mode, "environment_samples": 256})
    result = renderer.render(s)
    ref = _reference(s, ("plastic", 0.5))
    errors = _binned(result.color, ref.color, interior(ref.mask, result.coverage), _view_angle(ref, s))
    print(f"plastic {mode}:", {k: (round(a, 2), round(b, 2)) for k, (a, b) in errors.items()})
    for bin_, (worst, rms) in errors.items():
        bound_max, bound_rms = DIELECTRIC_BOUNDS[mode]
        assert worst <= bound_max and rms <= bound_rms, (bin_, worst, rms)


# Measured max / RMS (1/255) per view-angle bin, 0–30°, 30–60°, 60–75°.  The split sum's
# error is its approximation's (the lobe taken as isotropic around R with N = V = R, the
# prefiltered levels blended): it grows at grazing angles and across the sky's sharp horizon
# and sun, hence its bounds above 2/255 max and 0.6/255 RMS:
#   roughness 0.1: (7.5, 1.33)  (16.3, 1.55)  (21.4, 2.69)
#   roughness 0.3: (3.4, 0.91)  (12.0, 1.77)  (18.3, 4.20)
#   roughness 0.6: (4.7, 2.48)  (4.0, 1.82)   (6.0, 2.13)
#   roughness 1.0: (1.3, 0.60)  (2.2, 0.83)   (2.8, 1.20)
# Monte Carlo with 256 samples (its noise: max up to 3.6, RMS ≤ 0.84):
#   roughness 0.1: (0.9, 0.18)  (1.3, 0.14)  (1.6, 0.18)
#   roughness 0.3: (1.5, 0.39)  (2.1, 0.45)  (3.2, 0.68)
#   roughness 0.6: (1.8, 0.42)  (2.6, 0.53)  (3.6, 0.84)
#   roughness 1.0: (1.2, 0.33)  (1.6, 0.40)  (1.8, 0.54)
SKY_BOUNDS = {
    "prefiltered": {
        0.1: {(0, 30): (10, 1.7), (30, 60): (20, 2.0), (60, 75): (26, 3.4)},
        0.3: {(0, 30): (4.5, 1.2), (30, 60): (15, 2.3), (60, 75): (23, 5.2)},
        0.6: {(0, 30): (6.0, 3.1), (30, 60): (5.0, 2.3), (60, 75): (7.5, 2.7)},
        1.0: {(0, 30): (2.0, 0.8), (30, 60): (3.0, 1.1), (60, 75): (3.5, 1.5)},
    },
    "monte_carlo": {r: {(0, 30): (2.5, 0.6), (30, 60): (3.5, 0.7), (60, 75): (4.5, 1.1)} for r in (0.1, 0.3, 0.6, 1.0)},
}
# Metallic 0, roughness 0.5: split sum (0.7, 0.22) (1.0, 0.20) (2.5, 0.57) — the spherical
# harmonics' irradiance is close for this sky; Monte Carlo 256 (1.3, 0.26) (1.9, 0.30) (1.3, 0.29).
DIELECTRIC_BOUNDS = {"prefiltered": (3.2, 0.75), "monte_carlo": (2.5, 0.45)}


def test_image_based_and_direct_light_add_up_through_the_output(renderer):
    """Gold under the sky and a point light, through the ACES output, in world space and in
    eye space: the environment's light adds to the direct light's radiance before the
    transform, as in the reference.  Monte Carlo (256 samples), whose error is the smaller:
    measured max 9.4/255, RMS 0.93/255, where the linear image's is max 4.0, RMS 0.56 (the
    estimator's noise, with or without the light): ACES then sRGB multiply it by up to 2.4 in
    gold's dark blue channel, hence the bound above 2/255.  Eye and world space within 1/255."""
    fields = dict(
        material={"metallic": 1.0, "diffuse": GOLD, "roughness": 0.4},
        lights=[{"type": "point", "position": [2, 3, 4], "diffuse": [40, 40, 40], "specular": [40, 40, 40]}],
        output={"transform": "aces", "exposure": 0.5}, quality={"environment": "monte_carlo", "environment_samples": 256},
    )
    world = _sphere(space="world", **fields)
    eye = _sphere(space="eye", **fields)
    a, b = renderer.render(world), renderer.render(eye)
    assert np.abs(a.pixels.astype(int) - b.pixels.astype(int)).max() <= 1
    ref = _reference(world, ("gold-lit-aces", 0.4))
    mask = interior(ref.mask, a.coverage)
    d = np.abs(a.color - ref.color)[mask] * 255
    worst, rms = float(d.max()), float(np.sqrt(np.mean(d * d)))
    print(f"gold + light + aces: max {worst:.2f} rms {rms:.2f}")
    assert worst <= 12.0 and rms <= 1.3, (worst, rms)
    assert ref.color[mask].max() > 0.9  # the highlight is there


def test_prefiltering_is_done_once_per_cubemap_and_size(renderer):
    s = _sphere(material={"metallic": 1.0, "roughness": 0.35})
    renderer.render(s)
    made = dict(renderer.ibl.prefilter_ms)
    envs = len(renderer.ibl)
    renderer.render(_sphere(material={"metallic": 0.2, "roughness": 0.8}))  # other levels, same cubes
    renderer.render(s)
    assert renderer.ibl.prefilter_ms == made and len(renderer.ibl) == envs
    # The DFG table is computed once per process.
    assert ibl.dfg_table.cache_info().currsize == 1


def test_image_based_lighting_composes_only_for_ggx_with_a_reflection():
    plain = FeatureKey.of(scene(lighting="ggx", environment={"cubemap": "builtin:sky"}))
    assert plain.environment == "" and not plain.image_based
    lecture = FeatureKey.of(scene(environment={"cubemap": "builtin:sky", "reflect": {}}))
    assert lecture.environment == "mirror"  # the lecture's mirror stays the lecture's
    fast = FeatureKey.of(scene(lighting="ggx", environment={"cubemap": "builtin:sky", "reflect": {}}))
    slow = FeatureKey.of(scene(lighting="ggx", environment={"cubemap": "builtin:sky", "reflect": {}},
                               quality={"environment": "monte_carlo"}))
    assert (fast.environment, slow.environment) == ("ibl_split_sum", "ibl_monte_carlo")
    _, f = program_source(fast)
    assert "u_prefiltered_lo" in f.source and "u_irradiance_sh" in f.source and "u_env_samples" not in f.source
    assert "chunks/pbr/clamp_fragment.glsl" in f.sources  # SCENE.md's clamp, after adding
    _, f = program_source(slow)
    assert "u_env_samples" in f.source and "u_prefiltered_lo" not in f.source
    for key in (plain, lecture):
        _, f = program_source(key)
        assert "environment_ibl" not in f.source and not any("pbr/" in x for x in f.sources)


def test_a_glossy_lobe_on_ggx_is_refused_with_the_field():
    with pytest.raises(ShadeplayError) as e:
        scene(lighting="ggx", environment={"cubemap": "builtin:sky", "reflect": {"roughness": 0.3}})
    assert e.value.loc == ["environment", "reflect", "roughness"] and "material.roughness" in e.value.message


# --- the precomputed parts, on the CPU --------------------------------------------------------


@pytest.mark.parametrize("roughness", [0.05, 0.3, 0.7, 1.0])
def test_the_reference_monte_carlo_is_the_quadrature(roughness):
    """The reference's estimator in a white environment against energy.py's quadrature:
    measured |error| ≤ 0.0086 at θ_v ≤ 85° with 4096 samples (its variance at grazing
    angles), ≤ 0.0006 at θ_v ≤ 60°."""
    for theta, bound in ((0, 1e-3), (30, 1e-3), (60, 1.5e-3), (85, 0.012)):
        a = specular_albedo(math.cos(math.radians(theta)), max(roughness, 0.045) ** 2, samples=4096)
        q = albedo("ggx", Material(roughness=roughness), theta)
        assert abs(a - q) <= bound, (theta, a, q)


def test_the_dfg_table_against_the_quadrature():
    """A + B of the table is the F = 1 albedo (measured within 0.4/255 over the table), and
    B alone is the albedo's Fresnel part, the reference's estimator with f0 = 0."""
    table = ibl.dfg_table()
    n = len(table) - 1
    worst = 0.0
    for j in (0, 6, 19, 32, 50, 63):
        for i in (6, 20, 40, 63):
            q = albedo("ggx", Material(roughness=j / n), math.degrees(math.acos(i / n)), n_theta=512, n_phi=256)
            worst = max(worst, abs(table[j, i].sum() - q))
    assert worst * 255 <= 0.5, worst * 255
    b = specular_albedo(0.5, 0.5**2, f0=0.0, samples=16384)
    assert abs(table[32, 32, 1] - b) <= 2e-3, (table[32, 32, 1], b)  # row and column 32/63 ≈ 0.508


def test_irradiance_harmonics_closed_forms():
    """White: E/π = 1 everywhere.  L(ω) = 0.5 + 0.4·ω_y: E(n) = π·0.5 + 0.4·(2π/3)·n_y, so
    E/π = 0.5 + (0.8/3)·n_y, exact in order 2 (up to the faces' 8-bit rounding, ±0.002)."""
    white = np.full((6, 32, 32, 3), 255, np.uint8)
    c = ibl.irradiance_sh(white)
    np.testing.assert_allclose(c[0], 1.0, atol=1e-9)
    np.testing.assert_allclose(c[1:], 0.0, atol=1e-9)
    faces = builtin.cube_faces(lambda d: np.repeat(0.5 + 0.4 * d[..., 1:2], 3, axis=-1), 64)
    c = ibl.irradiance_sh(faces)
    n = np.array([[0, 1, 0], [0, -1, 0], [1, 0, 0], [0.6, 0.8, 0]])
    expected = 0.5 + 0.8 / 3.0 * n[:, 1]
    np.testing.assert_allclose(ibl.irradiance_from_sh(c, n)[:, 0], expected, atol=3e-3)


def test_irradiance_of_a_large_cubemap_is_the_full_sum_in_bounded_memory(monkeypatch):
    """The sum runs in blocks of rows (its float64 temporaries once took 1.25 GB at 1024²)
    and over faces box-filtered to about SH_MAX_SIZE: against the one-shot float64 sum over
    every texel (server/assets/builtin.py's directions), E/π agrees within 0.002/255 (measured:
    0.0011/255 here, 512² noise and a sun; 0.0006/255 on a 1024² noise cube), and exactly
    without the box."""
    rng = np.random.default_rng(3)
    faces = rng.integers(0, 256, (6, 512, 512, 3), dtype=np.uint8)
    faces[4, 250:262, 250:262] = 255
    size = faces.shape[1]
    d = builtin.face_directions(size).reshape(-1, 3)
    weight = np.tile(ibl._texel_solid_angles(size).ravel(), 6)
    y = ibl._sh_basis(d) * ibl._SH_CONSTANTS
    full = ((y * weight[:, None]).T @ (faces.reshape(-1, 3) / 255.0)) * (ibl._A_HAT[ibl._SH_BAND] * ibl._SH_CONSTANTS / math.pi)[:, None]
    n = rng.normal(size=(500, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    assert ibl._sh_box(size) == 2
    boxed = ibl.irradiance_from_sh(ibl.irradiance_sh(faces), n)
    assert np.abs(boxed - ibl.irradiance_from_sh(full, n)).max() * 255 < 2e-3
    monkeypatch.setattr(ibl, "SH_MAX_SIZE", size)  # no box: the blocks alone
    np.testing.assert_allclose(ibl.irradiance_sh(faces), full, rtol=0, atol=1e-12)


def test_prefilter_levels_bracket_the_roughness():
    assert ibl.prefilter_levels(0.0) == (0, 1, 0.0)
    assert ibl.prefilter_levels(1.0) == (ibl.PREFILTER_LEVELS - 2, ibl.PREFILTER_LEVELS - 1, 1.0)
    lo, hi, t = ibl.prefilter_levels(0.3)
    assert ibl.level_roughness(lo) <= 0.3 <= ibl.level_roughness(hi)
    assert math.isclose(ibl.level_roughness(lo) + t * (ibl.level_roughness(hi) - ibl.level_roughness(lo)), 0.3)


# --- the trade-off ------------------------------------------------------------------------


def test_split_sum_and_monte_carlo_are_points_of_the_trade(renderer):
    """/v1/tradeoff's sweep of a GGX sphere under the sky: the split sum is the fast point,
    Monte Carlo the accurate one as its samples grow (docs/tradeoff.md has the figures)."""
    from server.config import get_settings
    from server.quality.requests import TradeoffRequest, parse
    from server.render.tradeoff import measure
    from server.scene.parse import parse_scene

    def parse_point(d, prefix):
        return parse_scene(d, prefix=prefix)

    body = {"scene": {"lighting": "ggx", "lights": [], "width": 32, "height": 32,
                      "material": {"metallic": 1.0, "diffuse": GOLD, "roughness": 0.5},
                      "environment": {"cubemap": "builtin:sky", "skybox": False, "reflect": {}}},
            "knobs": {"environment": ["prefiltered", 4, 64]}, "repeats": 1}
    out = measure(renderer, parse(TradeoffRequest, body, get_settings()).plan, parse_point)
    points = {str(p["settings"]["environment"]): p for p in out["points"]}
    assert points["prefiltered"]["time_ms"] < points["64"]["time_ms"]
    assert points["64"]["rmse"] < points["4"]["rmse"]
    assert out["frontier"]
