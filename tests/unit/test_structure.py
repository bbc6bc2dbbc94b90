"""The code's shape, held by tests (issue 18): routes and the job backends use the
facades they are given, not what those objects hold; dependencies are typed."""

from __future__ import annotations

import ast
import typing
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CALLERS = sorted([*(ROOT / "server" / "api").glob("*.py"), *(ROOT / "server" / "jobs").glob("*.py")])


def _reach_throughs(path: Path) -> list[str]:
    """`a.store.x`, `a.pool.x` and `a._private` where `a` is not self/cls: reaching past a facade."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.Attribute):
            continue
        inner = node.value
        if isinstance(inner, ast.Attribute) and isinstance(inner.value, ast.Name) and inner.value.id not in ("self", "cls"):
            if inner.attr in ("store", "pool"):
                found.append(f"{path.name}:{node.lineno}: {inner.value.id}.{inner.attr}.{node.attr}")
        if isinstance(inner, ast.Name) and inner.id not in ("self", "cls") and node.attr.startswith("_") and not node.attr.startswith("__"):
            found.append(f"{path.name}:{node.lineno}: {inner.id}.{node.attr}")
    return found


@pytest.mark.parametrize("path", CALLERS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_no_reaching_past_a_facade(path):
    assert _reach_throughs(path) == []


def test_the_check_sees_a_reach_through(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f(assets, pool):\n    assets.store.put(1)\n    return pool._workers\n")
    assert len(_reach_throughs(bad)) == 2


def test_dependencies_are_typed():
    from server.api import deps
    from server.assets.library import Assets

    for name in ("AssetsDep", "PoolDep", "RenderDep", "SettingsDep", "MetricsDep", "JobsDep"):
        base = typing.get_args(getattr(deps, name))[0]
        assert base is not object and isinstance(base, type), name
    assert typing.get_args(deps.AssetsDep)[0] is Assets


def test_the_shader_folder_comes_through_settings(monkeypatch, tmp_path):
    from server.shading import compose

    monkeypatch.setenv("SHADEPLAY_SHADER_DIR", str(tmp_path))
    compose.shader_dir.cache_clear()
    try:
        assert compose.shader_dir() == tmp_path
    finally:
        monkeypatch.delenv("SHADEPLAY_SHADER_DIR")
        compose.shader_dir.cache_clear()
    assert (compose.shader_dir() / "mesh.frag").is_file()


def _package_imports(top_level_only: bool = False) -> dict[str, set[str]]:
    """server's packages (server.api, server.gpu, ...; a lone module counts as its own) and
    the other ones each imports, from the source."""
    graph: dict[str, set[str]] = {}
    server = ROOT / "server"
    for path in server.rglob("*.py"):
        rel = path.relative_to(server).parts
        pkg = "server." + (rel[0].removesuffix(".py"))
        deps = graph.setdefault(pkg, set())
        tree = ast.parse(path.read_text())
        nodes = tree.body if top_level_only else ast.walk(tree)
        for node in nodes:
            names = []
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            for name in names:
                parts = name.split(".")
                if parts[0] == "server" and len(parts) > 1:
                    other = f"server.{parts[1]}"
                    if other != pkg:
                        deps.add(other)
                elif parts[0] == "moderngl":
                    deps.add("moderngl")
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    found, state = [], {}

    def visit(node, path):
        state[node] = "open"
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                found.append(path[path.index(nxt):] + [nxt] if nxt in path else [node, nxt])
            elif nxt not in state:
                visit(nxt, path + [nxt])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    return found


def test_no_cycle_between_packages():
    assert _cycles(_package_imports()) == []


def test_the_cycle_check_sees_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c", "a"]]


def test_shading_is_text_only():
    """server/shading composes GLSL: it imports no GL and nothing of the GPU side."""
    deps = _package_imports()["server.shading"]
    assert "moderngl" not in deps and "server.gpu" not in deps, deps
