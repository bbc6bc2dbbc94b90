"""A student's light-count uniforms folded into constants where the scene fixes the counts.

The lecture's shader loops ``for (int i = 0; i < u_num_point_lights; ++i)``.  llvmpipe
runs that loop to a uniform bound at 3× the time of the same loop to a constant one (86.7
against 28.6 ms a 256² frame, docs/benchmarks.md), and compiles it at 3.5× the time on the
first draw; a scene fixes the count, so each shadeplay-dialect stage that declares
``uniform int u_num_point_lights;`` (or the directional or spot count) gets it as
``const int u_num_point_lights = 1;``, on the same line, before it is compiled.

What folding must not change, and how it does not:

* Only the plain declaration is folded: ``uniform [precision] int NAME;`` at the start of
  a line.  Another type (an interface error, as before), an initialiser (the service
  writes the uniform over it), several names in one declaration: left as written.
* A count the request sets itself in ``shader.uniforms`` is the student's value: not folded.
* A loop that never ends with the uniform must not end with the constant: the compiler,
  seeing ``while (i < 1)`` with ``i`` never changed, drops the loop as unreachable code
  and the shader draws black where it used to time out (tests/grading_class's Victor).
  So a count is folded only where each use of it bounds a loop that ends anyway:
  ``for (...; i < COUNT; ++i)`` (or ``i++``, ``i += 1``) whose body never assigns ``i``,
  or ``if (i >= COUNT) break;`` inside such a loop over ``i`` (whatever its bound).  A
  ``while``, any other use, or the name in a preprocessor line: left as written.  (A
  macro in the body that changes ``i`` is beyond this reading of the text.)
* A program that compiles only with the constant (the count as an array size), or only
  with the uniform (``u_point[u_num_point_lights - 1]`` with no point light: a constant
  index out of bounds) is compiled as the student wrote it: server/gpu/programs.py
  compiles the unfolded program first and keeps the folded one only if it also compiles.
"""

from __future__ import annotations

import re
from collections import Counter

from server.scene.schema import Scene
from server.shading.declarations import strip_comments

# The uniforms server/gpu/uniforms.py writes for a student's program, by light type.
COUNT_UNIFORMS = {"directional": "u_num_directional_lights", "point": "u_num_point_lights",
                  "spot": "u_num_spot_lights"}
Constants = tuple[tuple[str, int], ...]


def constants_of(scene: Scene) -> Constants:
    """(name, count) of each count uniform a student's program of ``scene`` may fold: the
    counts as server/gpu/uniforms.py writes them (every light of the scene, by type), but a
    count ``shader.uniforms`` sets.  A dialect fed only its own names has no such uniform:
    compose() folds nothing for it (its entry is the key's, looked up once)."""
    shader = scene.shader
    if shader is None:
        return ()
    own = shader.uniforms or {}
    counts = Counter(light.type for light in scene.lights)
    return tuple((name, counts[kind]) for kind, name in COUNT_UNIFORMS.items() if name not in own)


def fold(source: str, constants: Constants) -> str:
    """``source`` with each plain ``uniform int NAME;`` of ``constants`` a constant where
    every use of NAME bounds a loop that ends anyway (the rest of its line, and every other
    line, as written)."""
    code = strip_comments(source)
    for name, value in constants:
        pattern = re.compile(rf"^([ \t]*)uniform([ \t]+(?:(?:lowp|mediump|highp)[ \t]+)?)int[ \t]+{name}[ \t]*;",
                             re.MULTILINE)
        declared = [m.span() for m in pattern.finditer(code)]
        if not declared or not _bounds_ending_loops_only(code, name, declared):
            continue
        constant = f"int {name} = {int(value)};"
        source = pattern.sub(lambda m, c=constant: f"{m.group(1)}const{m.group(2)}{c}", source)
    return source


_FOR = re.compile(r"\bfor\s*\(")


def _close(code: str, start: int, open_: str, close: str) -> int:
    """The index of the ``close`` that matches the ``open_`` at ``start`` (len(code) if none)."""
    depth = 0
    for i in range(start, len(code)):
        if code[i] == open_:
            depth += 1
        elif code[i] == close:
            depth -= 1
            if depth == 0:
                return i
    return len(code)


def _loops(code: str) -> list[tuple[str | None, tuple[int, int], tuple[int, int]]]:
    """Each ``for`` loop: its variable if it ends whatever its body does (``i < ...`` as
    its condition, ``++i``, ``i++`` or ``i += 1`` as its step, no assignment to ``i`` in
    its body; else None), its condition's span and its body's span."""
    out = []
    for m in _FOR.finditer(code):
        close = _close(code, m.end() - 1, "(", ")")
        parts = code[m.end():close].split(";")
        body_start = len(code[:close + 1]) + len(code[close + 1:]) - len(code[close + 1:].lstrip())
        body_end = _close(code, body_start, "{", "}") if code[body_start:body_start + 1] == "{" else code.find(";", body_start)
        body = (body_start, len(code) if body_end < 0 else body_end + 1)
        var = None
        if len(parts) == 3:
            cond = re.fullmatch(r"\s*(\w+)\s*<[^<=].*", parts[1] + " ", re.DOTALL)
            x = cond.group(1) if cond else None
            step = x and re.fullmatch(rf"\s*(?:\+\+\s*{x}|{x}\s*\+\+|{x}\s*\+=\s*1)\s*", parts[2])
            assigned = x and re.search(rf"(?<![\w.]){x}\s*(?:[-+*/%&|^]|<<|>>)?=(?!=)|(?:\+\+|--)\s*{x}\b|\b{x}\s*(?:\+\+|--)",
                                       code[body[0]:body[1]])
            var = x if step and not assigned else None
        cond_start = m.end() + len(parts[0]) + 1
        out.append((var, (cond_start, cond_start + len(parts[1]) if len(parts) > 1 else cond_start), body))
    return out


def _bounds_ending_loops_only(code: str, name: str, declared: list[tuple[int, int]]) -> bool:
    """Whether every use of ``name`` outside its declarations bounds a loop that ends
    anyway (the module's docstring)."""
    loops = _loops(code)
    for m in re.finditer(rf"\b{name}\b", code):
        at = m.start()
        if any(a <= at < b for a, b in declared):
            continue
        line = code[code.rfind("\n", 0, at) + 1:at]
        if line.lstrip().startswith("#"):
            return False
        bound = any(var and a <= at < b and re.fullmatch(rf"\s*{var}\s*<\s*{name}\s*", code[a:b])
                    for var, (a, b), _ in loops)
        guard = re.search(r"\bif\s*\(\s*(\w+)\s*>=\s*$", code[:at])
        guarded = guard is not None and re.match(r"\s*\)\s*(?:break\s*;|\{\s*break\s*;\s*\})", code[m.end():]) and any(
            var == guard.group(1) and b0 <= at < b1 for var, _, (b0, b1) in loops)
        if not (bound or guarded):
            return False
    return True
