"""The renderer's shape (issue 18.3), held by tests: GPU resources in one object, a render
of named passes each short, the bake through public methods, the warnings policy with the
caller that reports it; and the passes, run, against the float64 reference."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
GPU = ROOT / "server" / "gpu"
MAX_FUNCTION_LINES = 40
# What a renderer held before it was split: no caller reaches for these any more.  The
# caches and the store, on anything; the binding and vertex arrays, on a renderer (the
# GPU resources' own methods are the public way).
CACHES = {"programs", "meshes", "textures", "ibl", "store"}
RENDERER_METHODS = {"write_scene", "vertex_array", "write_student"}


def _long_functions(path: Path, limit: int = MAX_FUNCTION_LINES) -> list[str]:
    tree = ast.parse(path.read_text())
    return [
        f"{path.name}:{node.name} is {node.end_lineno - node.lineno + 1} lines"
        for node in ast.walk(tree)
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno + 1 > limit
    ]


def _reaches(path: Path) -> list[str]:
    """``x._private`` where x is not self/cls, any ``.programs``, ``.meshes``, ``.store`` (and
    the rest of CACHES), and ``renderer.write_scene`` (RENDERER_METHODS): reaching into the
    renderer or the asset store."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.Attribute):
            continue
        owner = node.value.id if isinstance(node.value, ast.Name) else None
        private = node.attr.startswith("_") and not node.attr.startswith("__")
        on_renderer = owner == "renderer" and node.attr in RENDERER_METHODS
        if (private and owner not in ("self", "cls")) or node.attr in CACHES or on_renderer:
            found.append(f"{path.name}:{node.lineno}: .{node.attr}")
    return found


@pytest.mark.parametrize("name", ["passes.py", "renderer.py", "resources.py", "binding.py"])
def test_the_render_is_short_functions(name):
    assert _long_functions(GPU / name) == []


def test_the_length_check_sees_a_long_function(tmp_path):
    long = tmp_path / "long.py"
    long.write_text("def f():\n" + "    x = 1\n" * 45)
    assert _long_functions(long) == ["long.py:f is 46 lines"]


def test_the_render_is_the_named_passes_in_order():
    """Renderer._render calls the passes of server/gpu/passes.py, outline before mesh before
    skybox, inside the frame, and read_back after it."""
    from server.gpu import renderer

    tree = ast.parse(Path(renderer.__file__).read_text())
    render = next(n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == "_render")
    found = [n for n in ast.walk(render) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)]
    calls = [n.func.id for n in sorted(found, key=lambda n: (n.lineno, n.col_offset))]
    order = [c for c in calls if c.endswith("_pass") or c in ("programs_for", "mesh_setup", "begin_frame", "end_frame", "read_back")]
    assert order == ["programs_for", "mesh_setup", "begin_frame", "outline_pass", "mesh_pass", "skybox_pass",
                     "end_frame", "read_back"]


@pytest.mark.parametrize("path", [GPU / "bake.py", ROOT / "server" / "quality" / "tradeoff.py"])
def test_bake_and_tradeoff_use_public_interfaces(path):
    assert _reaches(path) == []


def test_the_reach_check_sees_a_reach(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f(renderer):\n    renderer.programs.get(1)\n    renderer.assets.store.put(2)\n"
                   "    renderer.write_scene(3)\n    return renderer._vaos\n")
    assert sorted(_reaches(bad)) == ["bad.py:2: .programs", "bad.py:3: .store", "bad.py:4: .write_scene", "bad.py:5: ._vaos"]


def test_the_gpu_side_measures_and_the_caller_warns():
    """No warning policy in server/gpu: its threshold and texts live in server/worker/warnings.py."""
    from server.gpu.renderer import RenderResult

    for path in GPU.glob("*.py"):
        text = path.read_text()
        for policy in ("MIN_PIXELS_PER_TRIANGLE", "pixels per triangle, under", "nothing was drawn"):
            assert policy not in text, (path.name, policy)
    fields = RenderResult.__dataclass_fields__
    assert "warnings" not in fields and {"covered", "face_count", "pixels_per_triangle", "key"} <= set(fields)


def test_the_bake_stores_nothing():
    text = (GPU / "bake.py").read_text()
    assert "server.assets" not in text and ".put(" not in text and "def keep" not in text


class _Key:
    def __init__(self, custom_vertex=None):
        self.custom_vertex = custom_vertex


class _Measured:
    def __init__(self, covered, ppt, custom_vertex=None):
        self.covered, self.pixels_per_triangle, self.key = covered, ppt, _Key(custom_vertex)


def test_the_warnings_policy():
    from server.worker.warnings import MIN_PIXELS_PER_TRIANGLE, render_warnings

    assert MIN_PIXELS_PER_TRIANGLE == 5.0
    assert render_warnings(_Measured(0.0, 0.0)) == ["nothing was drawn: the mesh is outside the camera's view"]
    assert render_warnings(_Measured(0.0, 0.0, custom_vertex="void main() {}")) == ["nothing was drawn: check gl_Position"]
    assert render_warnings(_Measured(300.0, 4.999)) == [
        "5.00 pixels per triangle, under 5: the mesh is more complex than this view can show "
        "(fewer triangles would look the same)"
    ]
    assert render_warnings(_Measured(300.0, 5.0)) == []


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
        frame = passes.begin_frame(gpu, s, rendered.samples)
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
    from server.quality.tradeoff import keep_baked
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


def test_the_outline_pass_leaves_the_winding_as_it_found_it(renderer):
    """A mirrored model's outline turns the front-face winding around for its hull; the
    next render, a student's shader reading gl_FrontFacing, must see the sphere's outside
    as front faces again (GL's default counter-clockwise)."""
    from tests.support import scene

    mirrored = scene(lighting="cel", cel={"outline": {"width_px": 2}}, width=32, height=32,
                     model={"scale": [-1, 1, 1]})
    renderer.render(mirrored)
    probe = renderer.render(scene(width=32, height=32, msaa=0, shader={"fragment": FRONT_FACING_FRAG}))
    covered = probe.coverage > 0.999
    assert covered.sum() > 200
    assert (probe.pixels[covered] == 255).all(), "back faces seen: the outline left front_face at cw"
