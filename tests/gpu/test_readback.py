"""The readback in the image's orientation and layout (issue 31.2, server/gpu/readback.py):
bit for bit the plain read (RGBA, rows flipped and channels sliced in numpy, a supersampled
image averaged by numpy's mean) over the standard scenes and every target path, the GL
without GL_MESA_pack_invert the same, the rows in the reference's order, and no pack state
left for the context's other reads."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bench.scenes import FEATURES
from server.gpu.limits import TargetSpec
from server.gpu.renderer import Renderer
from server.reference import reference_image
from server.scene.parse import parse_scene
from tests.support import errors_255, interior, scene

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples"
SKY = {"cubemap": "builtin:sky", "skybox": True}
# gl_FragCoord and gl_FrontFacing in a student's shader: both read GL's own orientation.
FRAGCOORD_FRAG = """#version 410 core
out vec4 frag_color;
void main() {
    vec2 p = gl_FragCoord.xy;
    frag_color = vec4(fract(p.x / 17.0), fract(p.y / 13.0), gl_FrontFacing ? 1.0 : 0.25, 1.0);
}
"""
# Every target path: 8 bits, MSAA's resolve, supersampled, float, reversed Z; odd sizes.
PATHS = {
    "msaa 0": {"msaa": 0},
    "msaa 4": {"msaa": 4},
    "supersample 2": {"msaa": 0, "quality": {"supersample": 2}},
    "supersample 3, msaa 4, rgba16f": {"quality": {"supersample": 3, "precision": "rgba16f"}},
    "rgba32f, reversed Z": {"msaa": 0, "quality": {"precision": "rgba32f", "depth": "reversed_float"}},
    "supersample 2, rgba32f": {"msaa": 0, "quality": {"supersample": 2, "precision": "rgba32f"}},
}
VARIED = {
    "cel outline, mirrored, skybox": {"lighting": "cel", "cel": {"outline": {"width_px": 2}}, "model": {"scale": [-1, 1, 1]},
                                      "environment": SKY},
    "student gl_FragCoord, gl_FrontFacing": {"shader": {"fragment": FRAGCOORD_FRAG}},
    "student lecture shader and vertex stage": {"shader": {"fragment": (EXAMPLES / "blinn_phong.frag").read_text(),
                                                           "vertex": (EXAMPLES / "passthrough.vert").read_text()}},
    "monte carlo environment": {"lighting": "ggx", "material": {"metallic": 1.0, "roughness": 0.4},
                                "environment": {"cubemap": "builtin:sky", "skybox": True, "reflect": {}},
                                "quality": {"environment": "monte_carlo", "environment_samples": 8}},
}
CASES = [(f"{name}", FEATURES[name] | {"width": 45, "height": 31}) for name in FEATURES]
CASES += [(f"{name}, {path}", fields | PATHS[path] | {"width": 37, "height": 23,
                                                     "quality": fields.get("quality", {}) | PATHS[path].get("quality", {})})
          for name, fields in VARIED.items() for path in PATHS]
CASES += [(f"default sphere, {path}", PATHS[path] | {"width": 29, "height": 19}) for path in PATHS]


def plain_read(renderer: Renderer, s, samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, float]:
    """(pixels, alpha, linear, covered) of the render just made, from its target (the cache
    keeps it, holding the frame) read as RGBA, flipped and sliced in numpy: the readback
    before issue 31."""
    gpu, q = renderer.gpu, s.quality
    spec = TargetSpec.of(s, samples)
    with gpu.job():
        targets = gpu.targets(spec)
        source = targets.resolved if targets.resolved is not None else targets.fbo
        eight_bit = q.precision == "rgba8"
        raw = source.read(components=4, alignment=1, dtype="f1" if eight_bit else "f4")
    rgba = np.frombuffer(raw, dtype=np.uint8 if eight_bit else np.float32).reshape(spec.height, spec.width, 4)[::-1]
    if eight_bit and q.supersample == 1:
        return rgba[..., :3], rgba[..., 3], None, float(rgba[..., 3].sum(dtype=np.uint64)) / 255.0
    x = rgba.astype(np.float32) / 255.0 if eight_bit else rgba
    h, w, s_ = spec.height, spec.width, q.supersample
    x = x.reshape(h // s_, s_, w // s_, s_, 4).mean(axis=(1, 3), dtype=np.float64).astype(np.float32)
    x = np.clip(x, 0.0, 1.0)
    return np.round(x[..., :3] * 255.0).astype(np.uint8), x[..., 3], x[..., :3], float(x[..., 3].sum(dtype=np.float64))


@pytest.fixture(scope="module")
def bottom_up(assets):
    """A renderer as on a GL without GL_MESA_pack_invert: rows read bottom-up, reversed after."""
    r = Renderer(assets=assets)
    r.gpu.invert_rows = False
    return r


def test_llvmpipe_reads_rows_top_first(renderer):
    assert "GL_MESA_pack_invert" in renderer.ctx.extensions and renderer.gpu.invert_rows


@pytest.mark.parametrize("name, fields", CASES, ids=[c[0] for c in CASES])
def test_the_readback_is_the_plain_read_bit_for_bit(renderer, bottom_up, assets, name, fields):
    s = parse_scene(fields, assets=assets)
    result = renderer.render(s)
    pixels, alpha, linear, covered = plain_read(renderer, s, result.samples)
    assert result.pixels.dtype == np.uint8 and result.pixels.flags.c_contiguous
    assert result.pixels.shape == (s.height, s.width, 3)
    assert np.array_equal(result.pixels, pixels)
    assert result.alpha.dtype == alpha.dtype and np.array_equal(result.alpha, alpha)
    assert (result.linear is None) == (linear is None)
    if linear is not None:
        assert result.linear.dtype == np.float32 and result.linear.flags.c_contiguous
        assert np.array_equal(result.linear, linear)
    assert result.covered == covered
    assert result.pixels_per_triangle == covered / result.face_count
    # The same image where the GL writes rows bottom-up.
    other = bottom_up.render(s)
    assert np.array_equal(other.pixels, result.pixels) and other.pixels.flags.c_contiguous
    assert np.array_equal(other.alpha, result.alpha) and other.covered == result.covered
    if linear is not None:
        assert np.array_equal(other.linear, result.linear)


@pytest.mark.parametrize("quality", [{}, {"precision": "rgba16f", "depth": "reversed_float"}], ids=["rgba8", "rgba16f"])
def test_row_zero_is_the_top_against_the_reference(renderer, quality):
    """The sphere up and to the left of an image wider than tall, lit from the top left: its
    silhouette and its pixels where the float64 reference has them (measured: the silhouette
    to the pixel, 0.83 max and 0.24 RMS for both; upside down the silhouettes do not meet)."""
    s = scene(width=81, height=47, msaa=0, camera={"eye": [1.2, -0.8, 4], "target": [1.2, -0.8, 0]},
              lights=[{"type": "point", "position": [-3, 4, 4]}], quality=quality)
    result = renderer.render(s)
    ref = reference_image(s)
    rows, cols = np.nonzero(ref.mask)
    assert rows.mean() < s.height / 2 and cols.mean() < s.width / 2  # the reference's sphere: top left
    assert np.abs(result.coverage - ref.mask).sum() < 0.02 * ref.mask.sum()
    worst, rms = errors_255(result.pixels, ref.color * 255, interior(ref.mask, result.coverage))
    assert worst <= 1.0 and rms <= 0.4, (worst, rms)


def test_no_pack_state_is_left_for_the_contexts_other_reads(renderer):
    """GL_PACK_INVERT_MESA is context state: left set, the bake's, the prefilter's and the
    harness's reads would come upside down.  A read after a render is in GL's order."""
    renderer.render(scene(width=16, height=8))
    ctx = renderer.ctx
    with renderer.gpu.job():
        color = ctx.renderbuffer((1, 2), components=4)
        fbo = ctx.framebuffer(color_attachments=[color])
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        fbo.clear(1.0, 1.0, 1.0, 1.0, viewport=(0, 1, 1, 1))
        rows = np.frombuffer(fbo.read(components=4, alignment=1), np.uint8).reshape(2, 4)[:, 0].tolist()
        fbo.release()
        color.release()
    assert rows == [0, 255]  # GL's row 0, the bottom, first


def _student(alpha: str, discard: str = "false") -> str:
    return ("#version 410 core\nout vec4 frag_color;\n"
            f"void main() {{\n    if ({discard}) discard;\n    frag_color = vec4(0.8, 0.3, 0.1, {alpha});\n}}\n")


@pytest.mark.parametrize("msaa", [0, 4])
@pytest.mark.parametrize("alpha", ["0.0", "0.5", "gl_FragCoord.x / 40.0"])
def test_the_coverage_is_the_depth_tests_not_a_students_alpha(renderer, msaa, alpha):
    """A student's fragment stage writing alpha 0 was "nothing was drawn" (issue 28): the
    coverage pass makes the alpha the depth test's, the same as a stage writing alpha 1
    (which the built-in programs do), bit for bit, the colour untouched."""
    from server.render.warnings import render_warnings

    builtin = renderer.render(scene(width=40, height=30, msaa=msaa))
    opaque = renderer.render(scene(width=40, height=30, msaa=msaa, shader={"fragment": _student("1.0")}))
    result = renderer.render(scene(width=40, height=30, msaa=msaa, shader={"fragment": _student(alpha)}))
    assert opaque.covered > 300 and result.covered == opaque.covered == builtin.covered
    assert np.array_equal(result.alpha, opaque.alpha) and np.array_equal(result.pixels, opaque.pixels)
    assert render_warnings(result) == render_warnings(opaque)
    assert not any("nothing was drawn" in w for w in render_warnings(result))
    # The pass's masks are the cached target's: the next render on it draws its colour.
    assert np.array_equal(renderer.render(scene(width=40, height=30, msaa=msaa)).pixels, builtin.pixels)


def test_a_discarded_fragment_is_not_covered(renderer):
    """The depth test's coverage: what a student's stage discards was not drawn (the left 16
    columns here: no MSAA, each pixel its centre's fragment)."""
    opaque = renderer.render(scene(width=40, height=30, msaa=0, shader={"fragment": _student("0.0")}))
    half = renderer.render(scene(width=40, height=30, msaa=0, shader={"fragment": _student("0.0", "gl_FragCoord.x < 16.0")}))
    assert half.covered == opaque.coverage[:, 16:].sum() > 100
    assert np.array_equal(half.coverage, np.where(np.arange(40) < 16, 0.0, opaque.coverage))
