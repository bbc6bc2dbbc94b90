"""Cel shading and the physically based models against the float64 reference, the cel
bands where the table and exponent put them, the outline's width in pixels, and the
radiometry of the physical models against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from server.gpu.renderer import Renderer
from server.reference import reference_image
from server.shading.features import OutlineKey
from tests.support import cel_band_index, cone_edge, erode, errors_255, interior, scene

SIZE = 256
MAX_255, RMS_255 = 2.0, 0.6

# Bright enough for the 1/π of the physical models: intensity 30 at d ≈ 5.4 gives E ≈ 1.
PBR_LIGHTS = {
    "directional": [{"type": "directional", "direction": [-1, -1, -1], "diffuse": [2.5, 2.5, 2.5], "specular": [2.5, 2.5, 2.5]}],
    "point": [{"type": "point", "position": [2, 3, 4], "diffuse": [30, 28, 26], "specular": [30, 28, 26]}],
    "spot": [
        {
            "type": "spot", "position": [0.5, 1, 4], "direction": [-0.1, -0.25, -1], "cutoff_deg": 10, "exponent": 4,
            "diffuse": [20, 20, 20], "specular": [20, 20, 20],
        }
    ],
}
PBR_LIGHTS["mixed"] = PBR_LIGHTS["directional"] + PBR_LIGHTS["point"] + PBR_LIGHTS["spot"] + [
    {"type": "point", "position": [-3, 1, 2], "diffuse": [4, 10, 6], "specular": [4, 10, 6],
     "attenuation": {"constant": 1, "linear": 0.5, "quadratic": 0.2}},
]
MATERIALS = {
    "normalized_phong": {"diffuse": [0.5, 0.2, 0.7], "specular": [0.3, 0.3, 0.3], "shininess": 40},
    "normalized_blinn_phong": {"diffuse": [0.5, 0.2, 0.7], "specular": [0.3, 0.3, 0.3], "shininess": 120},
    "ggx": {"diffuse": [0.9, 0.6, 0.3], "roughness": 0.4, "metallic": 0.3, "reflectance": 0.5},
}


@pytest.mark.parametrize("light_type", ["directional", "point", "spot", "mixed"])
@pytest.mark.parametrize("lighting", ["normalized_phong", "normalized_blinn_phong", "ggx"])
def test_physical_models_match_reference(renderer, lighting, light_type):
    lights = PBR_LIGHTS[light_type]
    s = scene(lighting=lighting, lights=lights, material=MATERIALS[lighting], width=SIZE, height=SIZE)
    result = renderer.render(s)
    ref = reference_image(s)
    mask = interior(ref.mask, result.coverage) & ~cone_edge(ref, lights)
    worst, rms = errors_255(result.pixels, ref.quantized(), mask)
    assert worst <= MAX_255 and rms <= RMS_255, f"max {worst}/255, rms {rms:.3f}/255"
    assert ref.color[mask].max() > 0.5


@pytest.mark.parametrize(
    "cel",
    [
        {},  # the lecture's: four reds, exponent 5, gradient
        {"gradient": False, "exponent": 1},
        {"bands": 6, "exponent": 2},
        {"bands": 4, "quantize": "floor", "exponent": 1, "gradient": False},  # the GLSL Cookbook's toon levels
        {"table": [[0.1, 0.2, 0.9], [0.9, 0.9, 0.2], [0.2, 0.9, 0.3]], "gradient": False, "exponent": 0.5},
    ],
)
def test_cel_matches_reference_off_band_edges(renderer, cel):
    lights = [{"type": "point", "position": [3, 3, 4]}, {"type": "directional", "direction": [1, 0, -1], "diffuse": [0.3, 0.3, 0.3]}]
    s = scene(lighting="cel", cel=cel, lights=lights, width=SIZE, height=SIZE, material={"diffuse": [0.9, 0.5, 0.2]})
    result = renderer.render(s)
    ref = reference_image(s)
    # A band edge is a step: leave out pixels whose neighbourhood holds two bands.
    edges = np.zeros(ref.mask.shape, dtype=bool)
    for idx in cel_band_index(ref, s):
        for k in np.unique(idx):
            inside = idx == k
            edges |= inside & ~erode(inside, 1)
    mask = interior(ref.mask, result.coverage) & ~edges
    worst, rms = errors_255(result.pixels, ref.quantized(), mask)
    assert worst <= MAX_255 and rms <= RMS_255, f"max {worst}/255, rms {rms:.3f}/255"
    assert len(np.unique(cel_band_index(ref, s)[0][mask])) >= 3, "the scene must show several bands"


def test_cel_band_edges_fall_at_the_predicted_angles(renderer):
    """Light along the view axis: band k of N starts where (N·L)^e = k/N, i.e. at the angle
    arccos((k/N)^(1/e)) from the light.  Measured on the rendered image's centre row."""
    table = [[0.2, 0, 0], [0.4, 0, 0], [0.6, 0, 0], [0.8, 0, 0], [1.0, 0, 0]]
    exponent = 3.0
    s = scene(
        lighting="cel", cel={"table": table, "gradient": False, "exponent": exponent},
        lights=[{"type": "directional", "direction": [0, 0, -1]}], width=512, height=512, msaa=0,
        background=[0, 0, 1],
    )
    pixels = renderer.render(s).pixels.astype(int)
    ref = reference_image(s)
    row = 256
    # Angle between N and L (= +z) at each pixel of the centre row, from the reference.
    angle = np.degrees(np.arccos(np.clip(ref.normals[row, :, 2], -1, 1)))
    red = pixels[row, :, 0]
    measured = []
    for k in range(1, len(table)):
        predicted = math.degrees(math.acos((k / len(table)) ** (1 / exponent)))
        level = round(255 * table[k][0])
        cols = np.where((red == level) & ref.mask[row])[0]
        # The band's outermost pixel, on the right half of the row (angle grows outwards).
        right = cols[cols >= 256]
        edge = angle[right.max()]
        step = angle[right.max() + 1] - edge  # one pixel's angular width there
        measured.append((predicted, edge))
        assert edge <= predicted + 1e-9 and predicted - edge <= step + 1e-9, (k, predicted, edge, step)
    assert len(measured) == 4


@pytest.mark.parametrize("width_px", [2.0, 5.0])
def test_outline_width_in_pixels_at_two_resolutions(renderer, width_px):
    counts = []
    for size in (256, 512):
        s = scene(
            lighting="cel", cel={"outline": {"width_px": width_px, "color": [0, 1, 0]}},
            width=size, height=size, msaa=0, background=[1, 1, 1], camera={"eye": [0, 0, 4]},
        )
        pixels = renderer.render(s).pixels.astype(int)
        green = (pixels[..., 1] == 255) & (pixels[..., 0] == 0) & (pixels[..., 2] == 0)
        ref = reference_image(s)
        for row in (size // 2, size // 3):
            line = green[row]
            inside = np.where(ref.mask[row])[0]
            left_rim = line[: inside.min()].sum()
            right_rim = line[inside.max() + 1 :].sum()
            counts += [left_rim, right_rim]
        # Along the centre column too.
        inside = np.where(ref.mask[:, size // 2])[0]
        counts += [green[: inside.min(), size // 2].sum(), green[inside.max() + 1 :, size // 2].sum()]
    assert all(abs(c - width_px) <= 1 for c in counts), counts


def test_cel_resources_exist_only_for_cel():
    r = Renderer()
    r.render(scene(width=32, height=32))
    r.render(scene(lighting="ggx", width=32, height=32))
    # No texture maps here: the textures held are the cel colour tables.
    assert r.resources()["textures"] == 0 and OutlineKey() not in r.programs
    r.render(scene(lighting="cel", width=32, height=32))
    assert r.resources()["textures"] == 1 and OutlineKey() not in r.programs
    r.render(scene(lighting="cel", cel={"outline": {"width_px": 2}}, width=32, height=32))
    assert OutlineKey() in r.programs and r.resources()["textures"] == 1  # same table, same texture


def _plane(lighting, lights, material, size=128):
    return scene(
        mesh={"primitive": "plane", "segments": 4}, lighting=lighting, lights=lights, material=material,
        camera={"eye": [0, 4, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y_deg": 30},
        width=size, height=size, msaa=0, background=[0, 0, 0],
    )


def test_point_light_is_radiant_intensity_with_inverse_square_falloff(renderer):
    """Lambert σ/π under a point light of intensity I at height h, attenuation left to its
    default (1/d² for these models): L = σ/π · I · cos θ / d², from the camera geometry."""
    h, intensity, sigma = 1.5, 6.0, 0.8
    s = _plane("normalized_phong", [{"type": "point", "position": [0, h, 0], "diffuse": [intensity] * 3}],
               {"diffuse": [sigma] * 3, "specular": [0, 0, 0]})
    assert s.lights[0].attenuation.quadratic == 1 and s.lights[0].attenuation.constant == 0
    pixels = renderer.render(s).pixels[..., 0].astype(float)
    half = 4 * math.tan(math.radians(15))
    rows, cols = np.meshgrid(np.arange(2, 128, 6), np.arange(2, 128, 6), indexing="ij")
    x = (2 * (cols + 0.5) / 128 - 1) * half
    z = -(1 - 2 * (rows + 0.5) / 128) * half
    keep = (np.abs(x) < 0.98) & (np.abs(z) < 0.98)
    d2 = x**2 + z**2 + h**2
    expected = sigma / math.pi * intensity * (h / np.sqrt(d2)) / d2
    err = np.abs(pixels[rows, cols] - 255 * np.minimum(expected, 1))[keep]
    assert err.max() <= 1.0, err.max()


def test_ggx_at_normal_incidence_closed_form(renderer):
    """Camera and light straight above the plane's centre: N = L = V there, so
    D = 1/(π α²), V = 1/4, F = f0 and L = (c_diff/π + f0/(4 π α²)) · I / h²."""
    h, intensity = 4.0, 40.0
    material = {"diffuse": [0.6, 0.4, 0.2], "roughness": 0.8, "metallic": 0.25, "reflectance": 0.5}
    s = _plane("ggx", [{"type": "point", "position": [0, h, 0], "diffuse": [intensity] * 3, "specular": [intensity] * 3}],
               material, size=129)  # odd size: a pixel centre lies on the axis
    pixels = renderer.render(s).pixels.astype(float)
    alpha = 0.8**2
    base = np.array(material["diffuse"])
    f0 = 0.16 * 0.5**2 * 0.75 + base * 0.25
    expected = ((0.75 * base) / math.pi + f0 / (4 * math.pi * alpha**2)) * intensity / h**2
    assert np.abs(pixels[64, 64] - 255 * expected).max() <= 1.0, (pixels[64, 64], 255 * expected)


def test_directional_light_is_irradiance(renderer):
    e, sigma = 2.0, 0.9
    s = _plane("ggx", [{"type": "directional", "direction": [0, -1, 0], "diffuse": [e] * 3, "specular": [0, 0, 0]}],
               {"diffuse": [sigma] * 3, "metallic": 0})
    pixels = renderer.render(s).pixels.astype(float)
    assert abs(pixels[64, 64, 0] - 255 * sigma / math.pi * e) <= 1.0
