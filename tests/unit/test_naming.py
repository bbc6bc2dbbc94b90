"""One word, one meaning (issue 18, point 8): "attenuation" names the light's attenuation
model, c = (c1, c2, c3) (the JSON field, the schema's ``Attenuation``, the GLSL struct member
and the ``<attenuation>`` slot whose chunks compute it), and nothing else.  The feature key's
bit is ``attenuates``; the factor f_a the chunks compute is ``distance_factor`` /
``DISTANCE_FACTOR``.  And the physically based models' inverse-square default lives beside
the schema, not in parse.py."""

from __future__ import annotations

import ast
import re
from dataclasses import fields
from pathlib import Path

from server.scene import schema
from server.shading.compose import shader_dir
from server.shading.features import SLOTS, FeatureKey
from tests.support import scene

ROOT = Path(__file__).resolve().parents[2]
# The renderer's side, the scene's and the float64 reference (which writes its code again on
# its own, tests/unit/test_reference_independence.py, in the same words).
CHECKED = sorted((ROOT / "server").rglob("*.py"))
WORD = re.compile(r"^attenuation$", re.IGNORECASE)


def _misuses(tree: ast.AST, path: str) -> list[str]:
    """Identifiers spelled "attenuation" (any case) other than the light's field, read as
    ``.attenuation`` or declared ``attenuation: Attenuation`` in a model, and the model's own
    class ``Attenuation``."""
    bad = []
    for node in ast.walk(tree):
        where = f"{path}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.ClassDef) and WORD.match(node.name):
            if not (node.name == "Attenuation" and path == "server/scene/schema.py"):
                bad.append(f"{where}: class {node.name}")
            continue
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and WORD.match(node.target.id):
            if not (isinstance(node.annotation, ast.Name) and node.annotation.id == "Attenuation"):
                bad.append(f"{where}: {node.target.id}: {ast.unparse(node.annotation)}")
            continue
        if isinstance(node, ast.Name) and WORD.match(node.id):
            ok = node.id == "Attenuation"  # the class, where it is imported or used
            ok = ok or any(isinstance(p, ast.AnnAssign) and p.target is node for p in ast.walk(tree))
            if not ok:
                bad.append(f"{where}: name {node.id}")
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and WORD.match(node.name):
            bad.append(f"{where}: def {node.name}")
        elif isinstance(node, ast.arg) and WORD.match(node.arg):
            bad.append(f"{where}: argument {node.arg}")
        elif isinstance(node, ast.keyword) and node.arg and WORD.match(node.arg):
            bad.append(f"{where}: keyword {node.arg}=")
        elif isinstance(node, ast.alias) and WORD.match(node.asname or node.name.split(".")[-1]) and node.name != "Attenuation":
            bad.append(f"{where}: import {node.name}")
        elif isinstance(node, ast.Attribute) and WORD.match(node.attr) and node.attr not in ("attenuation", "Attenuation"):
            bad.append(f"{where}: .{node.attr}")
    return bad


def test_attenuation_in_python_is_only_the_lights_model():
    bad = []
    for p in CHECKED:
        rel = str(p.relative_to(ROOT))
        bad += _misuses(ast.parse(p.read_text(), rel), rel)
    assert bad == [], bad
    assert len(CHECKED) > 50


def test_the_checker_sees_each_other_meaning():
    """The check above catches the names this replaced: the key's bool, the macro's factor."""
    old = '''
from server.scene.schema import Attenuation
@dataclass
class FeatureKey:
    attenuation: bool
    def of(cls, scene):
        attenuation = any(l.attenuation.linear for l in scene.lights)
        return cls(attenuation=attenuation)
def attenuation(c, d): ...
'''
    assert len(_misuses(ast.parse(old), "server/shading/features.py")) == 5
    fine = "class PointLight:\n    attenuation: Attenuation = Attenuation()\nx = light.attenuation.constant\n"
    assert _misuses(ast.parse(fine), "server/scene/schema.py") == []


def test_the_feature_keys_bit_says_what_it_is():
    names = {f.name for f in fields(FeatureKey)}
    assert "attenuation" not in names and "attenuates" in names
    # clamp_attenuation is conventions.clamp_attenuation's own name (the JSON field).
    assert {n for n in names if "attenuat" in n} == {"attenuates", "attenuate_ambient", "clamp_attenuation"}
    assert FeatureKey.of(scene(lights=[{"type": "point", "attenuation": {"linear": 1}}])).attenuates
    assert not FeatureKey.of(scene(lights=[{"type": "point"}])).attenuates


_COMMENT = re.compile(r"//[^\n]*|/\*.*?\*/", re.DOTALL)


def test_attenuation_in_glsl_is_only_the_lights_constants():
    """In code (comments are prose): ``.attenuation`` and the struct member ``vec3
    attenuation;`` (c from the CPU), ``#include <attenuation>`` (the slot of its code); no
    ATTENUATION macro, no attenuation() function."""
    bad = []
    files = [p for p in sorted(shader_dir().rglob("*")) if p.suffix in (".glsl", ".vert", ".frag")]
    for p in files:
        code = _COMMENT.sub("", p.read_text())
        code = re.sub(r"\.attenuation\b|^\s*vec3 attenuation;|^#include <attenuation>$", "", code, flags=re.MULTILINE)
        bad += [f"{p.relative_to(shader_dir())}: {m}" for m in re.findall(r"\w*attenuation\w*", code, re.IGNORECASE)]
    assert bad == [], bad
    assert len(files) > 60


def test_every_distance_factor_chunk_defines_the_macro():
    """Each chunk the <attenuation> slot can give defines DISTANCE_FACTOR(light, d), f_a."""
    chunks = {SLOTS["attenuation"](FeatureKey(shading="phong", lighting="phong", space="eye", directional_lights=0,
                                              point_lights=1, spot_lights=0, attenuates=a, clamp_attenuation=c, falloff=f), "fragment")
              for a in (False, True) for c in (False, True) for f in (False, True)}
    assert chunks == {"attenuation", "attenuation_none", "attenuation_unclamped", "pbr/attenuation_falloff"}
    for chunk in chunks:
        text = (shader_dir() / "chunks" / f"{chunk}.glsl").read_text()
        assert re.search(r"^#define DISTANCE_FACTOR\(light, d\) ", text, re.MULTILINE), chunk


def test_the_inverse_square_default_is_the_schemas():
    parse_py = (ROOT / "server" / "scene" / "parse.py").read_text()
    tree = ast.parse(parse_py)
    assigned = {t.id for node in ast.walk(tree) if isinstance(node, ast.Assign) for t in node.targets if isinstance(t, ast.Name)}
    assert "INVERSE_SQUARE" not in assigned and "Attenuation(" not in parse_py
    assert "default_attenuation" in parse_py  # parse.py applies the schema's rule
    assert (schema.INVERSE_SQUARE.constant, schema.INVERSE_SQUARE.linear, schema.INVERSE_SQUARE.quadratic) == (0, 0, 1)
    light = lambda **f: schema.PointLight(type="point", **f)  # noqa: E731
    assert schema.default_attenuation("ggx", light()) is schema.INVERSE_SQUARE
    assert schema.default_attenuation("ggx", light(falloff={"form": "lecture"})) is schema.INVERSE_SQUARE
    assert schema.default_attenuation("ggx", light(attenuation={"constant": 1})) is None
    assert schema.default_attenuation("ggx", light(falloff={"form": "windowed", "range": 3})) is None
    assert schema.default_attenuation("phong", light()) is None
    assert schema.default_attenuation("ggx", schema.DirectionalLight(type="directional")) is None
    for model in schema.PHYSICAL_MODELS:
        assert scene(lighting=model, lights=[{"type": "spot"}]).lights[0].attenuation == schema.INVERSE_SQUARE
