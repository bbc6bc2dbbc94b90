"""A scene's conventions come from one accessor, ``conventions_of`` (server/scene/schema.py):
SCENE.md's defaults where the scene gives none.  Every Python reader uses it (the renderer,
the reference, parsing); the playground reads the same defaults from GET /v1/schema."""

from __future__ import annotations

import ast
from pathlib import Path

from server.scene.parse import parse_scene
from server.scene.schema import DEFAULT_CONVENTIONS, Conventions, Scene, conventions_of

ROOT = Path(__file__).resolve().parents[2]
HOME = ROOT / "server" / "scene" / "schema.py"


def test_the_defaults_when_absent():
    assert conventions_of(Scene()) is DEFAULT_CONVENTIONS
    assert DEFAULT_CONVENTIONS == Conventions()
    assert DEFAULT_CONVENTIONS.model_dump() == {"specular_gate": True, "attenuate_ambient": False, "clamp_attenuation": True}
    own = parse_scene({"conventions": {"specular_gate": False}})
    assert conventions_of(own) == Conventions(specular_gate=False)
    # SCENE.md's own conventions spelled out are the scene without them (one program, one ETag).
    assert parse_scene({"conventions": {"clamp_attenuation": True}}).conventions is None


def _rebuilt_defaults(path: Path) -> list[int]:
    """Lines that make the default conventions themselves: ``Conventions()``, or a test of
    ``x.conventions`` against None or by truth (``x.conventions or ...``)."""
    lines = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "Conventions" and not (node.args or node.keywords):
            lines.append(node.lineno)
        elif isinstance(node, ast.Compare) and isinstance(node.left, ast.Attribute) and node.left.attr == "conventions" \
                and any(isinstance(c, ast.Constant) and c.value is None for c in node.comparators):
            lines.append(node.lineno)
        elif isinstance(node, ast.BoolOp) and isinstance(node.values[0], ast.Attribute) and node.values[0].attr == "conventions":
            lines.append(node.lineno)
    return lines


def test_every_reader_uses_the_accessor():
    files = sorted(p for p in (ROOT / "server").rglob("*.py") if p != HOME)
    assert [f"{p.relative_to(ROOT)}:{line}" for p in files for line in _rebuilt_defaults(p)] == []
    assert len(_rebuilt_defaults(HOME)) == 2  # the accessor and its default


def test_the_check_sees_a_reader_of_its_own(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f(scene):\n    a = scene.conventions or Conventions()\n"
                   "    return scene.conventions is None or a.clamp_attenuation\n")
    assert _rebuilt_defaults(bad) == [2, 2, 3]
