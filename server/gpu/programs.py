"""Compiled programs, one per program key (``ProgramKey``: a FeatureKey, ...) per GL context.

pyrender keys its cache on the context and the sorted defines; here the cache belongs to
the context's GPU resources (server/gpu/resources.py), so the key alone is enough.  Built-in keys are few and kept;
programs with a student's source are kept in a bounded LRU (a class can send hundreds).
A student's compile or link error becomes a ``shader_compile_error`` naming stage and line.
"""

from __future__ import annotations

import re
from dataclasses import replace
from typing import Callable

import moderngl

from server.errors import ShadeplayError
from server.lru import LRU
from server.shading.compose import program_source
from server.shading.declarations import parse, strip_comments
from server.shading.dialects import Dialect, dialect_hint
from server.shading.features import ProgramKey

# Mesa: "0:12(5): error: `foo' undeclared"; other drivers write "ERROR: 0:12: ...".
_MESSAGE = re.compile(r"^\s*(?:ERROR:\s*)?(\d+):(\d+)(?:\((\d+)\))?:\s*(error|warning)?:?( *)(.*)$", re.IGNORECASE)
_STAGE_HEADER = {"vertex_shader": "vertex", "fragment_shader": "fragment"}


def parse_gl_errors(text: str) -> list[dict]:
    """moderngl's compile/link error text -> [{"stage", "line", "column", "message"}]."""
    errors: list[dict] = []
    stage = "link" if "Linker failed" in text else None
    for raw in text.splitlines():
        line = raw.strip()
        if line in _STAGE_HEADER:
            stage = _STAGE_HEADER[line]
            continue
        if not line or set(line) <= {"="} or line.startswith("GLSL "):
            continue
        m = _MESSAGE.match(line)
        if m:
            if (m.group(4) or "error").lower() != "error":
                continue
            if len(m.group(5)) > 1 and errors and errors[-1]["line"] == int(m.group(2)):
                # Mesa's indented continuation ("candidates are: ...") belongs to the error before.
                errors[-1]["message"] += "; " + m.group(6)
                continue
            errors.append({"stage": stage or "unknown", "line": int(m.group(2)),
                           "column": int(m.group(3)) if m.group(3) else None, "message": m.group(6)})
        elif "error" in line.lower():
            errors.append({"stage": stage or "link", "line": None, "column": None, "message": line})
    return errors


_NAMED = re.compile(r"[`'\"]([A-Za-z_][A-Za-z0-9_]*)'")


def locate(errors: list[dict], sources: dict[str, str]) -> list[dict]:
    """Point errors at the student's tokens: a column at the start of the identifier the
    message names (nearest the driver's column), and a link error that names an identifier
    at the line where the student declares it."""
    for e in errors:
        m = _NAMED.search(e["message"])
        if m is None:
            continue
        name = m.group(1)
        if e["stage"] in sources and e.get("line"):
            lines = strip_comments(sources[e["stage"]]).split("\n")
            if 0 < e["line"] <= len(lines):
                starts = [k.start() + 1 for k in re.finditer(rf"\b{name}\b", lines[e["line"] - 1])]
                if starts:
                    e["column"] = min(starts, key=lambda c: abs(c - (e.get("column") or 0)))
        elif e.get("line") is None:
            for stage, src in sources.items():
                decl = parse(src).find(name)
                if decl is not None:
                    e.update(stage=stage, line=decl.line, column=decl.column)
                    break
    return errors


_UNDECLARED = re.compile(r"^[`'\"]([A-Za-z_][A-Za-z0-9_]*)' undeclared")


def name_dialects(errors: list[dict], current: Dialect) -> list[dict]:
    """An identifier the compiler calls undeclared that another dialect supplies (three.js's
    ``modelMatrix`` sent without ``dialect: "threejs"``): the error names that dialect, as
    the interface check does for a name it cannot fill, with the ``fix`` that applies it."""
    for e in errors:
        m = _UNDECLARED.match(e["message"])
        hint = dialect_hint(m.group(1), current) if m else None
        if hint is not None:
            e.update(name=m.group(1), suggestion=hint[0], fix=hint[1])
    return errors


class ProgramCache:
    def __init__(self, ctx: moderngl.Context, max_custom: int = 64) -> None:
        self.ctx = ctx
        self._programs: dict[ProgramKey, moderngl.Program] = {}
        self._custom: LRU[moderngl.Program] = LRU(max_custom, self._evict)
        self.on_evict: Callable[[ProgramKey], None] | None = None
        self.compiles = 0
        self.hits = 0

    @property
    def max_custom(self) -> int:
        return self._custom.capacity

    @max_custom.setter
    def max_custom(self, n: int) -> None:
        self._custom.capacity = n

    def _evict(self, key: ProgramKey, program: moderngl.Program) -> None:
        if self.on_evict is not None:
            self.on_evict(key)  # the GPU resources drop their vertex arrays of this program first
        program.release()

    def get(self, key: ProgramKey) -> tuple[moderngl.Program, bool]:
        """The program for ``key`` and whether it had to be compiled now."""
        custom = key.custom
        program = (self._custom if custom else self._programs).get(key)
        if program is not None:
            self.hits += 1
            return program, False
        # A student's program as written first: its errors are the student's own, and a
        # source that compiles only with the counts folded is refused as before.
        written = replace(key, folded=()) if getattr(key, "folded", ()) else key
        program = self._compile(written)
        if written is not key and program_source(key) != program_source(written):
            try:  # the counts as constants (server/shading/fold.py), where that compiles too
                folded = self.ctx.program(vertex_shader=program_source(key)[0].source,
                                          fragment_shader=program_source(key)[1].source)
                program.release()
                program = folded
            except moderngl.Error:
                pass  # folding broke it (a constant index out of bounds): the program as written
        if custom:
            self._custom.put(key, program)
        else:
            self._programs[key] = program
        self.compiles += 1
        return program, True

    def _compile(self, key: ProgramKey) -> moderngl.Program:
        vertex, fragment = program_source(key)
        try:
            return self.ctx.program(vertex_shader=vertex.source, fragment_shader=fragment.source)
        except moderngl.Error as exc:
            if not key.custom:
                raise  # a built-in program that does not compile is our bug
            errors = parse_gl_errors(str(exc)) or [{"stage": "link", "line": None, "column": None, "message": str(exc)[-500:]}]
            students = {st: src for st in ("vertex", "fragment") if (src := key.custom_source(st)) is not None}
            errors = name_dialects(locate(errors, students), key.dialect_entry)
            first = errors[0]
            where = f"{first['stage']} shader line {first['line']}" if first["line"] else f"{first['stage']}"
            hint = next((f" ({e['suggestion']})" for e in errors if e.get("fix")), "")
            raise ShadeplayError(
                "shader_compile_error", f"the shader does not compile: {where}: {first['message']}{hint}", errors=errors
            ) from None

    def __len__(self) -> int:
        return len(self._programs) + len(self._custom)

    def __contains__(self, key: ProgramKey) -> bool:
        return key in self._programs or key in self._custom
