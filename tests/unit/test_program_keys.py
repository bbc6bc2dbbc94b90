"""Every program key (a class with its ``templates``: FeatureKey, the bake's, the harness's,
the IBL prefilter's, ...) is defined in server/shading, next to ProgramKey; and no module
imports another package's private name."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SERVER = ROOT / "server"


def _classes(path: Path) -> list[tuple[str, set[str], bool]]:
    """(name, base names, names its templates) of each class."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ClassDef):
            targets = [t for stmt in node.body for t in (stmt.targets if isinstance(stmt, ast.Assign) else
                                                         [stmt.target] if isinstance(stmt, ast.AnnAssign) else [])]
            bases = {b.id for b in node.bases if isinstance(b, ast.Name)}
            out.append((node.name, bases, any(isinstance(t, ast.Name) and t.id == "templates" for t in targets)))
    return out


def _key_classes(paths: list[Path]) -> dict[str, Path]:
    """Program keys: classes that name their template files, and their subclasses."""
    classes = [(name, bases, templates, p) for p in paths for name, bases, templates in _classes(p)]
    keys = {name: p for name, _, templates, p in classes if templates}
    while True:
        more = {name: p for name, bases, _, p in classes if name not in keys and bases & set(keys)}
        if not more:
            return keys
        keys |= more


def _private_imports(path: Path, package: str) -> list[str]:
    """``from server.<other> import _name``, other not the module's own package."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 and node.module.startswith("server."):
            other = node.module.split(".")[1]
            found += [f"{node.module}.{a.name}" for a in node.names if a.name.startswith("_") and other != package]
    return found


def test_program_keys_live_in_shading():
    where = {name: p.relative_to(SERVER).parts[0] for name, p in _key_classes(sorted(SERVER.rglob("*.py"))).items()}
    assert {"FeatureKey", "BakeKey", "HarnessKey", "PrefilterKey", "OutlineKey", "SkyboxKey", "UberKey"} <= set(where)
    assert {name: pkg for name, pkg in where.items() if pkg != "shading"} == {}


def test_no_private_name_crosses_a_package():
    found = {}
    for p in sorted(SERVER.rglob("*.py")):
        hits = _private_imports(p, p.relative_to(SERVER).parts[0].removesuffix(".py"))
        if hits:
            found[str(p.relative_to(ROOT))] = hits
    assert found == {}


def test_the_checks_see_what_they_look_for(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("from server.shading.features import _FixedProgram, FeatureKey\n"
                   "class PrefilterKey(_FixedProgram):\n    templates = ('a.vert', 'a.frag')\n"
                   "class BakeKey(FeatureKey):\n    pass\n"
                   "class FeatureKey:\n    templates: tuple = ('mesh.vert', 'mesh.frag')\n")
    assert set(_key_classes([bad])) == {"PrefilterKey", "BakeKey", "FeatureKey"}
    assert _private_imports(bad, "gpu") == ["server.shading.features._FixedProgram"]
    assert _private_imports(bad, "shading") == []
