"""The renderer's shape (issue 18.3), held by tests that read the source: GPU resources in
one object, a render of named passes each short, the bake through public methods, the
warnings policy with the caller that reports it.  The passes, run, against the float64
reference: tests/gpu/test_render_passes.py."""

from __future__ import annotations

import ast
from pathlib import Path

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
    skybox before coverage, inside the frame, and read_back after it."""
    from server.gpu import renderer

    tree = ast.parse(Path(renderer.__file__).read_text())
    render = next(n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == "_render")
    found = [n for n in ast.walk(render) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)]
    calls = [n.func.id for n in sorted(found, key=lambda n: (n.lineno, n.col_offset))]
    order = [c for c in calls if c.endswith("_pass") or c in ("programs_for", "mesh_setup", "begin_frame", "end_frame", "read_back")]
    assert order == ["programs_for", "mesh_setup", "begin_frame", "outline_pass", "mesh_pass", "skybox_pass",
                     "coverage_pass", "end_frame", "read_back"]
    # The four draws, and only they, in the frame's clip convention (reversed Z's [0, 1]).
    clip = next(n for n in ast.walk(render) if isinstance(n, ast.With) and "frame.clip()" in ast.unparse(n.items[0]))
    inside = {n.func.id for n in ast.walk(clip) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
    assert {c for c in inside if c in order} == {"outline_pass", "mesh_pass", "skybox_pass", "coverage_pass"}


@pytest.mark.parametrize("path", [GPU / "bake.py", ROOT / "server" / "quality" / "tradeoff.py"])
def test_bake_and_tradeoff_use_public_interfaces(path):
    assert _reaches(path) == []


def test_the_reach_check_sees_a_reach(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f(renderer):\n    renderer.programs.get(1)\n    renderer.assets.store.put(2)\n"
                   "    renderer.write_scene(3)\n    return renderer._vaos\n")
    assert sorted(_reaches(bad)) == ["bad.py:2: .programs", "bad.py:3: .store", "bad.py:4: .write_scene", "bad.py:5: ._vaos"]


def test_the_gpu_side_measures_and_the_caller_warns():
    """No warning policy in server/gpu: its threshold and texts live in server/worker/render_warnings.py."""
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
    from server.render.warnings import MIN_PIXELS_PER_TRIANGLE, render_warnings

    assert MIN_PIXELS_PER_TRIANGLE == 5.0
    assert render_warnings(_Measured(0.0, 0.0)) == ["nothing was drawn: the mesh is outside the camera's view"]
    assert render_warnings(_Measured(0.0, 0.0, custom_vertex="void main() {}")) == ["nothing was drawn: check gl_Position"]
    assert render_warnings(_Measured(300.0, 4.999)) == [
        "5.00 pixels per triangle, under 5: the mesh is more complex than this view can show "
        "(fewer triangles would look the same)"
    ]
    assert render_warnings(_Measured(300.0, 5.0)) == []
