"""The dialect registry (server/shading/dialects/): one module per dialect, registered in one
place, the same names as the schema's (the contract) in the same order, checked at import;
"shadeplay" is the default entry and no special case; a render looks its dialect up once."""

from __future__ import annotations

import ast
import pickle
import pkgutil
import subprocess
import sys
from importlib import import_module
from pathlib import Path

import pytest

from server.scene import schema
from server.shading import dialects
from server.shading.compose import program_source, shader_dir
from server.shading.dialects import DEFAULT, DIALECTS, REGISTERED, Dialect, check_registry, dialect
from server.shading.features import FeatureKey
from tests.shader_corpus import CORRECT
from tests.support import scene

ROOT = Path(__file__).resolve().parents[2]


def test_the_registry_is_the_schemas_list():
    assert tuple(DIALECTS) == schema.DIALECTS == tuple(d.name for d in REGISTERED)
    assert DEFAULT is DIALECTS[schema.DEFAULT_DIALECT]
    assert schema.Shader.model_fields["dialect"].default == DEFAULT.name == "shadeplay"
    assert schema.Scene.model_json_schema()["$defs"]["Shader"]["properties"]["dialect"]["enum"] == list(DIALECTS)


def test_every_dialect_module_is_registered():
    """A module of the package that defines a dialect is in the registry, and each entry
    comes from its own module, named after it."""
    modules = {}
    for info in pkgutil.iter_modules(dialects.__path__):
        module = import_module(f"server.shading.dialects.{info.name}")
        if isinstance(getattr(module, "DIALECT", None), Dialect):
            modules[info.name] = module.DIALECT
    assert modules == DIALECTS


def test_what_each_dialect_supplies():
    for d in REGISTERED:
        assert d.supplies_vertex_stage == (d is not DEFAULT), d.name
        assert d.own_uniforms_only == (d is not DEFAULT), d.name
        if d.supplies_vertex_stage:
            assert (shader_dir() / d.vertex).is_file(), d.vertex
        assert set(d.attributes.values()) | set(d.locations.values()) <= {"a_position", "a_normal", "a_tangent", "a_uv", "a_face_center"}
    assert [d.name for d in REGISTERED if d.es] == ["webgl", "threejs"]


@pytest.mark.parametrize("registered, names, default", [
    (REGISTERED[:-1], schema.DIALECTS, "shadeplay"),  # a dialect the schema has, not registered
    (REGISTERED, (*schema.DIALECTS, "godot"), "shadeplay"),  # one the schema gained
    (REGISTERED[::-1], schema.DIALECTS[::-1], "shadeplay"),  # the default not first
    (REGISTERED, schema.DIALECTS, "webgl"),
])
def test_a_mismatch_is_refused(registered, names, default):
    with pytest.raises(RuntimeError, match="dialect registry"):
        check_registry(registered, names, default)


def test_the_import_check_fires():
    """In a fresh interpreter, a schema list the registry does not match: importing the
    registry raises (and the same interpreter imports it without the change)."""
    probe = ("import server.scene.schema as s\n{change}\n"
             "try:\n    import server.shading.dialects\nexcept RuntimeError as e:\n    print('refused:', e)\nelse:\n    print('imported')\n")
    for change, expected in (("s.DIALECTS = s.DIALECTS + ('godot',)", "refused: the dialect registry"), ("pass", "imported")):
        out = subprocess.run([sys.executable, "-c", probe.format(change=change)], cwd=ROOT, capture_output=True,
                             text=True, timeout=60, check=True).stdout
        assert out.startswith(expected), out


def test_a_key_carries_its_dialect():
    plain = FeatureKey.of(scene())
    assert plain.dialect == "shadeplay" and plain.dialect_entry is DEFAULT
    submission = FeatureKey.of(scene(**CORRECT["learnopengl/basic_lighting"][0]))
    assert submission.dialect_entry is dialect("learnopengl")
    assert submission.to_dict()["dialect"] == "learnopengl" and "dialect_entry" not in submission.to_dict()
    again = pickle.loads(pickle.dumps(submission))  # as a key crosses a process boundary
    assert again == submission and hash(again) == hash(submission) and again.dialect_entry is submission.dialect_entry


class _Counting(dict):
    lookups = 0

    def __getitem__(self, name):
        type(self).lookups += 1
        return super().__getitem__(name)


@pytest.mark.parametrize("name", ["learnopengl/basic_lighting", "threejs/lambert", "webgl/point_light_300es", "glsl_cookbook/spot"])
def test_a_render_looks_its_dialect_up_once(monkeypatch, name):
    """The key, its composed stages, the stage check and the value table: one lookup."""
    from server.gpu import interface

    counting = _Counting(DIALECTS)
    _Counting.lookups = 0
    monkeypatch.setattr(dialects, "DIALECTS", counting)
    program_source.cache_clear()
    s = scene(**CORRECT[name][0])
    key = FeatureKey.of(s)
    program_source(key)
    interface.check_stages(key)
    interface.supplied(s, key)
    assert _Counting.lookups == 1


def _dialect_name_tests(path: Path) -> list[int]:
    """Lines of ``x == "shadeplay"`` (or !=, in, ...): a dialect special-cased by its name."""
    names = set(schema.DIALECTS)
    return [node.lineno for node in ast.walk(ast.parse(path.read_text())) if isinstance(node, ast.Compare)
            for side in (node.left, *node.comparators) if isinstance(side, ast.Constant) and side.value in names]


def test_no_dialect_is_special_cased_by_name():
    """What sets a dialect apart is a property of its entry, not its name compared."""
    files = sorted({*(ROOT / "server" / "shading").rglob("*.py"), *(ROOT / "server" / "gpu").glob("*.py")})
    assert [f"{f.relative_to(ROOT)}:{line}" for f in files for line in _dialect_name_tests(f)] == []


def test_the_name_check_sees_one(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text('def f(key):\n    return key.dialect != "shadeplay" or "webgl" == key.dialect\n')
    assert _dialect_name_tests(bad) == [2, 2]
