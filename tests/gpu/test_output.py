"""The output block (docs/scene.md, "Output"): exposure and the display transform against
closed forms and the float64 reference; SCENE.md's output, left out or spelled out, bit for
bit as before and with no code for it; the skybox transformed and the background colour not;
the trade-off sweep's reference and grading see the transformed image."""

from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest

from server.config import get_settings
from server.errors import ShadeplayError
from server.reference import reference_image
from server.reference.output import aces_narkowicz, srgb_encode
from server.scene.parse import scene_hash
from server.shading.compose import program_source
from server.shading.features import FeatureKey, skybox_key
from tests.support import errors_255, interior, scene

SIZE = 128


def _srgb(x: float) -> float:
    """IEC 61966-2-1, written out once more for the closed forms."""
    x = min(max(x, 0.0), 1.0)
    return 12.92 * x if x <= 0.0031308 else 1.055 * x ** (1 / 2.4) - 0.055


def _aces(x: float) -> float:
    """Narkowicz 2016: x(2.51x + 0.03) / (x(2.43x + 0.59) + 0.14), clamped."""
    return min(max(x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14), 0.0), 1.0)


@pytest.mark.parametrize("fields", [
    {}, {"lighting": "ggx"}, {"shading": "gouraud"}, {"shading": "flat", "lighting": "lambert"},
    {"environment": {"cubemap": "builtin:sky", "skybox": True, "reflect": {"strength": 0.5}}},
    {"lighting": "ggx", "environment": {"cubemap": "builtin:sky", "skybox": True, "reflect": {}}},
])
def test_scene_md_output_spelled_out_or_not_is_bit_for_bit_the_same(renderer, fields):
    plain = scene(width=64, height=64, **fields)
    spelled = scene(width=64, height=64, output={"exposure": 0, "transform": "none"}, **fields)
    empty = scene(width=64, height=64, output={}, **fields)
    assert spelled.output is None and empty.output is None
    assert FeatureKey.of(plain) == FeatureKey.of(spelled) == FeatureKey.of(empty)
    assert scene_hash(plain) == scene_hash(spelled)  # one ETag
    assert skybox_key(plain) == skybox_key(spelled)
    a, b = renderer.render(plain), renderer.render(spelled)
    assert np.array_equal(a.pixels, b.pixels)
    for stage in program_source(FeatureKey.of(plain)):
        assert "u_exposure" not in stage.source and "output_transform" not in stage.source
        assert not any("pbr/output" in x or "pbr/lighting_return" in x for x in stage.sources)


def _plane(irradiance: float, sigma: float, output: dict, shading: str = "phong", size: int = 16):
    """A Lambertian plane facing a directional light of irradiance E: radiance σ/π·E at
    every pixel (normalized_phong, k_s = 0)."""
    return scene(
        mesh={"primitive": "plane", "segments": 2}, lighting="normalized_phong", shading=shading,
        lights=[{"type": "directional", "direction": [0, -1, 0], "diffuse": [irradiance] * 3, "specular": [0, 0, 0]}],
        material={"diffuse": [sigma] * 3, "specular": [0, 0, 0]}, output=output,
        camera={"eye": [0, 2, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y_deg": 20},
        width=size, height=size, msaa=0, background=[0, 0, 0], quality={"precision": "rgba32f"},
    )


@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat"])
@pytest.mark.parametrize("transform, curve", [("none", lambda x: min(x, 1.0)), ("srgb", _srgb),
                                              ("aces", lambda x: _srgb(_aces(x)))])
def test_transforms_against_their_closed_forms(renderer, transform, curve, shading):
    """c = curve(2^exposure · L) for radiances L from 0.002 to 6 (beyond 1: HDR), exposures
    −2, 0, 1.5, read from an rgba32f target: within 1e-6 of the formula (measured 6.0e-8,
    float32's last bit)."""
    worst = 0.0
    for irradiance in (0.006, 0.1, 1.0, 3.0, 19.0):
        for exposure in (-2.0, 0.0, 1.5):
            s = _plane(irradiance, 1.0, {"transform": transform, "exposure": exposure}, shading)
            got = renderer.render(s).color[4:12, 4:12, 0]
            radiance = irradiance / math.pi
            expected = curve(2.0**exposure * radiance)
            worst = max(worst, float(np.abs(got - expected).max()))
    assert worst <= 1e-6, worst


@pytest.mark.parametrize("transform", ["none", "srgb", "aces"])
@pytest.mark.parametrize("shading, geometry", [("phong", "analytic"), ("gouraud", "mesh")])
def test_output_against_the_reference(renderer, transform, shading, geometry):
    """A sphere brighter than 1 in places (an HDR highlight) through each transform, per
    fragment (the analytic sphere) and per vertex (Gouraud: the transformed colour of each
    vertex, interpolated, against the reference's own on the same triangles).  Measured max /
    RMS (1/255): per fragment 1 / 0.13 for each transform, Gouraud 2 / 0.11.  (Flat shading is
    held to the closed forms above; against the mesh reference it differs at some faces'
    highlights with or without an output, measured 25/255 for blinn_phong, which is the
    reference's flat faces' matter, not the transform's.)"""
    s = scene(lighting="normalized_blinn_phong", shading=shading, width=SIZE, height=SIZE,
              mesh={"primitive": "sphere", "subdivisions": 5 if geometry == "analytic" else 2},
              lights=[{"type": "point", "position": [2, 3, 4], "diffuse": [60, 60, 60], "specular": [60, 60, 60]}],
              material={"diffuse": [0.5, 0.2, 0.7], "specular": [0.5, 0.5, 0.5], "shininess": 60},
              output={"transform": transform, "exposure": 0.7})
    result = renderer.render(s)
    ref = reference_image(s, geometry=geometry)
    mask = interior(ref.mask, result.coverage)
    worst, rms = errors_255(result.pixels, ref.quantized(), mask)
    print(f"output {transform} {shading}: max {worst:.2f} rms {rms:.3f}")
    assert worst <= 2.0 and rms <= 0.6, (worst, rms)
    if geometry == "analytic":
        hdr = reference_image(s.model_copy(update={"output": None}))
        assert hdr.color[mask].max() == 1.0  # without the transform the highlight clips: HDR values


def test_the_skybox_is_transformed_and_the_background_colour_is_not(renderer):
    """The sky is a radiance like the surface's: it goes through the output transform.  The
    clear colour is a display colour and is written as it is, with any output."""
    from server.assets import builtin

    env = {"cubemap": "builtin:sky", "skybox": True}
    s = scene(environment=env, output={"transform": "aces", "exposure": 1.0}, width=96, height=96, msaa=0,
              quality={"precision": "rgba32f"})
    result = renderer.render(s)
    ref = reference_image(s, environments={"builtin:sky": builtin.sky_radiance})
    sky = ~ref.mask & (result.coverage == 0)
    # The sky through the cubemap's texels against its function: they differ at the sharp
    # horizon and the sun's edge (test_surface_detail measures the plain skybox); the median
    # shows the transform was applied once.  Measured median 0.13/255, mean 0.57/255.
    d = np.abs(result.color - ref.color)[sky] * 255
    assert np.median(d) <= 0.5 and d.mean() <= 1.5, (np.median(d), d.mean())
    plain = renderer.render(scene(environment=env, width=96, height=96, msaa=0, quality={"precision": "rgba32f"}))
    assert np.abs(plain.color[sky] - result.color[sky]).mean() > 0.05  # it did change the sky
    for output in (None, {"transform": "srgb", "exposure": 3}):
        bg = renderer.render(scene(background=[0.2, 0.4, 0.6], output=output, width=32, height=32))
        assert tuple(bg.pixels[0, 0]) == (51, 102, 153)


def test_an_unlit_surface_keeps_its_colour_and_its_sky_is_transformed():
    s = scene(lighting="unlit", environment={"cubemap": "builtin:sky", "skybox": True}, output={"transform": "srgb"})
    assert FeatureKey.of(s).output == "" and skybox_key(s).output == "srgb"


def test_a_student_fragment_shader_writes_its_own_output():
    frag = "#version 410 core\nout vec4 c;\nvoid main() { c = vec4(1.0); }\n"
    with pytest.raises(ShadeplayError) as e:
        scene(shader={"fragment": frag}, output={"transform": "srgb"})
    assert e.value.loc == ["output"] and "fragment shader" in e.value.message
    scene(shader={"fragment": frag}, output={"exposure": 0})  # SCENE.md's output: nothing to apply
    vertex = ("#version 410 core\nlayout(location = 0) in vec3 a_position;\nuniform mat4 u_model;\n"
              "uniform mat4 u_lighting_to_clip;\nvoid main() { gl_Position = u_lighting_to_clip * u_model * vec4(a_position, 1.0); }\n")
    scene(shader={"vertex": vertex}, output={"transform": "srgb"})  # the built-in fragment stage applies it


def test_the_tradeoff_reference_and_grading_see_the_transformed_image(renderer, assets):
    from server.quality.grading import grade
    from server.quality.requests import GradeRequest, parse
    from server.reference.output import apply_output
    from server.render.grading import PngPairs
    from server.render.tradeoff import reference

    plain = scene(width=16, height=16)
    srgb = scene(width=16, height=16, output={"transform": "srgb"})
    linear, encoded = reference(plain), reference(srgb)
    # Averages of 4×4 points per pixel: the encoded average is the average of the encoded
    # points, near srgb(average) where the sphere is smooth (the middle of the picture).
    middle = (slice(5, 11), slice(5, 11))
    np.testing.assert_allclose(encoded[middle], srgb_encode(linear[middle]), atol=0.02)  # measured 0.0103 (the highlight)
    assert np.abs(encoded[middle] - linear[middle]).max() > 0.1
    assert apply_output(srgb, np.array([0.5]))[0] == pytest.approx(_srgb(0.5))

    async def render(s):
        return renderer.render(s).png(8)

    def run(submission, reference_fields):
        request = parse(GradeRequest, {"submission": submission, "reference": reference_fields,
                                       "scenes": [{"width": 48, "height": 48}], "metric": "max_abs", "threshold": 2},
                        get_settings()).request()
        return asyncio.run(grade(request, PngPairs(render, assets), get_settings(), assets))

    both = {"output": {"transform": "aces"}}
    assert run(both, both)["passed"]
    assert not run({}, both)["passed"]  # the reference is the transformed image
    assert aces_narkowicz(np.array([1.0]))[0] == pytest.approx(_aces(1.0))


def test_the_curves_stay_finite_for_the_brightest_scenes(renderer):
    """A mirror-like white metal plane under 8 lights of the schema's largest irradiance, at
    the largest exposure: at the highlight's centre 2^20 · L ≈ 10²⁰, whose square overflows
    float32 — ACES's cap at 1e4 keeps the curve at 1 there (without it, inf/inf)."""
    for transform in ("none", "srgb", "aces"):
        s = scene(mesh={"primitive": "plane", "segments": 2}, lighting="ggx", width=33, height=33, msaa=0,
                  camera={"eye": [0, 3, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y_deg": 20},
                  output={"transform": transform, "exposure": 20}, material={"roughness": 0.0, "metallic": 1.0, "diffuse": [1, 1, 1]},
                  lights=[{"type": "directional", "direction": [0, -1, 0], "diffuse": [1e9] * 3, "specular": [1e9] * 3}] * 8,
                  quality={"precision": "rgba32f"})
        result = renderer.render(s)
        assert np.isfinite(result.linear).all(), transform
        assert (result.linear[16, 16] >= 1.0 - 1e-6).all(), (transform, result.linear[16, 16])  # srgb(1) = 1 − 6e-8
