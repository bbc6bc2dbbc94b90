"""The process boundary, held statically: from the web side's modules (the app, every route,
the job backends' web sides, the render service, the pools), no import statement, at
module top or inside a function, reaches the render side (server.render), the GPU code
(server.gpu) or moderngl.  The two sides share server/protocol.py's job types; the pool
starts a render process by module name (server/worker/launch.py).  The run-time probe
(a fresh interpreter that serves a render: tests/api/test_http.py) holds the same line
for what is loaded."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SERVER = ROOT / "server"
WEB_ROOTS = (
    "server.app", "server.jobs", "server.jobs.rq", "server.jobs.sqlite", "server.render_service",
    "server.worker.pool", "server.worker.cpu",
    *sorted(f"server.api.{p.stem}" for p in (SERVER / "api").glob("*.py") if p.stem != "__init__"),
)
FORBIDDEN = ("server.render", "server.gpu", "moderngl", "glcontext")


def _modules(root: Path = SERVER) -> dict[str, Path]:
    """Every module under server/: its dotted name -> its file."""
    out = {}
    for path in root.rglob("*.py"):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path) -> set[tuple[str, int]]:
    """(module, line) for every import in the file, anywhere in it; ``from a import b`` gives
    ``a`` and ``a.b`` (b may be a submodule), relative imports resolved; each name with its
    parent packages, whose __init__ runs first."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(up + ([node.module] if node.module else []))
            names = [base, *(f"{base}.{a.name}" for a in node.names)]
        for full in names:
            parts = full.split(".")
            found.update((".".join(parts[:i]), node.lineno) for i in range(1, len(parts) + 1))
    return found


def _reach(roots, modules: dict[str, Path]) -> dict[str, list[str]]:
    """Every module reachable from ``roots`` (server's and others' by top-level name) -> the
    chain of imports that reaches it."""
    chains: dict[str, list[str]] = {r: [r] for r in roots}
    todo = list(roots)
    while todo:
        name = todo.pop()
        for imported, line in sorted(_imports(name, modules[name])):
            target = imported if imported in modules else imported.split(".")[0]
            if target not in chains:
                chains[target] = chains[name] + [f"{modules[name].name}:{line} {imported}"]
                if target in modules:
                    todo.append(target)
    return chains


def _violations(roots=WEB_ROOTS, modules=None) -> list[str]:
    chains = _reach(roots, modules or _modules())
    bad = [m for m in chains if any(m == f or m.startswith(f + ".") for f in FORBIDDEN)]
    return sorted(" <- ".join(reversed(chains[m])) for m in bad)


def test_the_web_side_never_imports_the_render_side():
    assert _violations() == []


def test_the_check_sees_an_import_inside_a_function(tmp_path):
    modules = _modules()
    cases = {
        "absolute": "import json\n\ndef f():\n    import server.gpu.renderer\n",
        "from_package": "def f():\n    from server import gpu\n",
        "relative": "def f():\n    from ..render import process\n",
        "moderngl": "class A:\n    def f(self):\n        import moderngl\n",
    }
    for case, source in cases.items():
        bad = tmp_path / f"{case}.py"
        bad.write_text(source)
        found = _violations(("server.api.bad",), dict(modules, **{"server.api.bad": bad}))
        assert found and all(f"{case}.py:" in v for v in found), (case, found)
    # One step further away: a web module that imports a module that hides the import.
    (tmp_path / "hides.py").write_text("def f():\n    import server.render.dispatch\n")
    (tmp_path / "uses.py").write_text("from server.worker import hides\n")
    found = _violations(("server.api.uses",), dict(modules, **{"server.api.uses": tmp_path / "uses.py",
                                                                "server.worker.hides": tmp_path / "hides.py"}))
    assert found and "hides.py:2 server.render.dispatch" in found[0]


def test_the_render_side_imports_at_module_top():
    """No import inside a function in server/render: what it loads, it loads as it loads."""
    nested = []
    for path in sorted((SERVER / "render").glob("*.py")):
        for fn in ast.walk(ast.parse(path.read_text())):
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                nested += [f"{path.name}:{n.lineno}" for n in ast.walk(fn) if isinstance(n, (ast.Import, ast.ImportFrom))]
    assert nested == []


def test_the_render_side_does_reach_gl():
    """The check is not vacuous: from the render side's entry points, GL is reachable."""
    chains = _reach(("server.render.process", "server.render.queue_worker"), _modules())
    assert {"moderngl", "server.gpu.renderer", "server.protocol"} <= set(chains)


def test_every_job_kind_has_one_handler():
    """A job kind is a dataclass of server/protocol.py and a handler: the render side's for a
    ``Job`` (``Stop`` ends the loop itself), the CPU processes' for a ``CpuJob``."""
    from server import protocol
    from server.render.dispatch import HANDLERS
    from server.worker import cpu

    def kinds(base):
        return {c for c in vars(protocol).values() if isinstance(c, type) and issubclass(c, base) and c is not base}

    assert set(HANDLERS) == kinds(protocol.Job) - {protocol.Stop}
    assert set(cpu.HANDLERS) == kinds(protocol.CpuJob)
