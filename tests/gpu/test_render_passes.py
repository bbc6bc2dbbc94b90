"""The named passes of server/gpu/passes.py, run (issue 18.3): against the float64
reference, called by hand, and the GL state they leave; the shape they are held to is
tests/unit/test_render_passes.py's."""

from __future__ import annotations

import numpy as np
import pytest

# The passes, run.

SKY = {"cubemap": "builtin:sky", "skybox": True}


@pytest.mark.parametrize("quality, worst_max, rms_max", [
    ({"precision": "rgba8"}, 1.0, 0.4),  # measured 0.66, 0.28
    ({"precision": "rgba16f", "depth": "reversed_float"}, 0.6, 0.1),  # measured 0.33, 0.04
    # The average of 2×2 samples against the reference's one at the pixel's centre: the
    # highlight's slope shows (measured 3.53, 0.089).
    ({"precision": "rgba32f", "supersample": 2, "depth": "reversed_float"}, 4.5, 0.15),
])
def test_mesh_and_skybox_passes_against_the_reference(renderer, quality, worst_max, rms_max):
    from server.assets import builtin
    from server.reference import reference_image
    from tests.support import errors_255, interior, scene

    s = scene(width=96, height=96, environment=SKY, quality=quality)
    result = renderer.render(s)
    ref = reference_image(s, environments={"builtin:sky": builtin.sky_radiance})
    worst, rms = errors_255(result.color * 255, ref.color * 255, interior(ref.mask, result.coverage))
    assert worst <= worst_max and rms <= rms_max, (worst, rms)
    # The skybox's texels against the sky's function (measured median 0.16 to 0.25, mean 0.40 to 0.50).
    sky = ~ref.mask & (result.coverage == 0)
    d = np.abs(result.color - ref.color)[sky] * 255
    assert sky.sum() > 3000 and np.median(d) <= 0.5 and d.mean() <= 1.0, (sky.sum(), np.median(d), d.mean())
    # Read back: the coverage summed is the covered pixels, and the reference's disc.
    assert result.covered == pytest.approx(result.coverage.sum(), rel=1e-6)
    assert result.covered == pytest.approx(ref.mask.sum(), rel=0.03)


def test_the_outline_pass_draws_the_rim(renderer):
    """The inverted hull: a green rim of 3 pixels around the reference's silhouette, none of
    it inside, and the lit mesh against the reference (measured 0.56 max, 0.18 RMS)."""
    from scipy.ndimage import distance_transform_edt

    from server.reference import reference_image
    from tests.support import errors_255, interior, scene

    s = scene(lighting="cel", cel={"outline": {"width_px": 3, "color": [0, 1, 0]}}, width=128, height=128, msaa=0,
              background=[1, 1, 1], camera={"eye": [0, 0, 4]})
    result = renderer.render(s)
    ref = reference_image(s)
    green = (result.pixels[..., 1] == 255) & (result.pixels[..., 0] == 0) & (result.pixels[..., 2] == 0)
    outside = distance_transform_edt(~ref.mask)
    assert not (green & ref.mask).any() and outside[green].max() <= 4.0
    assert green[(outside > 0) & (outside <= 2.0)].all()
    worst, rms = errors_255(result.pixels, ref.color * 255, interior(ref.mask, result.coverage))
    assert worst <= 1.0 and rms <= 0.4, (worst, rms)


def test_the_passes_by_hand_are_the_render(renderer):
    """The passes of server/gpu/passes.py, called in order on the renderer's resources, make
    the very image Renderer.render does: cel with its outline, the skybox, MSAA, reversed Z
    and supersampling."""
    from server.gpu import passes
    from server.shading.features import FeatureKey
    from tests.support import scene

    s = scene(lighting="cel", cel={"outline": {"width_px": 2}}, environment=SKY, width=64, height=48,
              quality={"depth": "reversed_float", "supersample": 2})
    rendered = renderer.render(s)
    gpu, key = renderer.gpu, FeatureKey.of(s)
    with gpu.ctx:
        programs = passes.programs_for(gpu, s, key)
        draw = passes.mesh_setup(gpu, s, key, programs)
        frame = passes.begin_frame(gpu, s, rendered.samples, draw.mirrored)
        with frame.clip():
            passes.outline_pass(gpu, s, frame, programs.outline, draw.uniforms)
            passes.mesh_pass(draw)
            passes.skybox_pass(gpu, s, frame, programs.skybox, draw.uniforms)
        passes.end_frame(gpu, frame)
        image = passes.read_back(frame)
    assert not programs.compiled  # the render compiled them: the same resources
    assert np.array_equal(image.pixels, rendered.pixels) and np.array_equal(image.linear, rendered.linear)
    assert image.covered == rendered.covered


def test_a_baked_map_is_adopted_by_its_id(assets):
    """tradeoff.keep_baked stores the map through the Assets facade and hands the texture to
    the GPU resources, which then draw a scene naming it with no store read; a fresh Assets
    on the same store reads it back."""
    from server.assets.library import Assets
    from server.gpu.bake import bake
    from server.gpu.renderer import Renderer
    from server.render.tradeoff import keep_baked
    from server.scene.baked import baked_scene
    from server.scene.parse import parse_scene
    from tests.support import scene

    renderer = Renderer(assets=assets)  # its own texture cache, empty
    source = scene(width=32, height=32)
    pixels = bake(renderer, source, 32).pixels
    assert renderer.resources()["textures"] == 0
    asset_id = keep_baked(renderer, pixels)
    assert renderer.resources()["textures"] == 1
    assert np.array_equal(Assets(assets.store).image(asset_id), pixels)
    renderer.render(parse_scene(baked_scene(source, asset_id), assets=assets))
    assert renderer.resources()["textures"] == 1  # the adopted texture, drawn


FRONT_FACING_FRAG = """#version 410 core
out vec4 frag_color;
void main() { frag_color = gl_FrontFacing ? vec4(1.0, 1.0, 1.0, 1.0) : vec4(1.0, 0.0, 0.0, 1.0); }
"""


@pytest.mark.parametrize("mirror", [False, True], ids=["model", "mirrored model"])
def test_a_students_gl_front_facing_sees_the_outside(renderer, mirror):
    """The sphere's outside is its front faces to a student's gl_FrontFacing, for a
    mirroring model matrix too (negative determinant: the winding turns on screen, and the
    frame's front face follows), and whatever rendered before: a mirrored model's cel
    outline culls by the same front face and must not leave it for the next render."""
    from tests.support import scene

    model = {"scale": [-1, 1, 1]} if mirror else {}
    for before in ({}, {"scale": [-1, 1, 1]}):
        renderer.render(scene(lighting="cel", cel={"outline": {"width_px": 2}}, width=32, height=32, model=before))
        probe = renderer.render(scene(width=32, height=32, msaa=0, model=model, shader={"fragment": FRONT_FACING_FRAG}))
        covered = probe.coverage > 0.999
        assert covered.sum() > 200
        assert (probe.pixels[covered] == 255).all(), f"back faces seen after a render of model {before}"


@pytest.mark.parametrize("width, height", [(1, 1), (1, 5), (5, 1)])
def test_an_image_one_pixel_thin_reads_back_and_encodes(renderer, width, height):
    """A 1-pixel-thin readback is a flipped view numpy calls contiguous: it must still come
    out as an image the PNG encoder takes, and as the reference's pixels (no MSAA: each
    pixel is its centre's sample, as the reference's is; measured at most 0.37, 0.45 and
    0.5 of 1/255 at 1×1, 1×5 and 5×1)."""
    from server.encode import decode_png
    from server.reference import reference_image
    from tests.support import scene

    s = scene(width=width, height=height, msaa=0, camera={"eye": [0, 0, 1.5]})
    result = renderer.render(s)
    assert np.array_equal(decode_png(result.png(8)), result.pixels)
    ref = reference_image(s)
    assert ref.mask[height // 2, width // 2]  # the sphere's centre at least
    assert np.abs(result.pixels.astype(float) - ref.color * 255).max() <= 1.0
