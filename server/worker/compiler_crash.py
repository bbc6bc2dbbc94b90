"""A student shader that kills its render process: which job has one, and the 422 that
says where to simplify it.

Mesa's GLSL compiler recurses over the expression tree, so a long enough expression
(a sum of about 19,400 terms on an 8 MiB stack: docs/reliability.md) overflows the stack
and the process dies with SIGSEGV.  The pool (server/worker/pool.py) retries such a job
once on another process; dying twice is the shader's doing, answered here.
"""

from __future__ import annotations

import re

from server.errors import ShadeplayError
from server.protocol import Job

STAGES = ("vertex", "fragment")
# GLSL's operators, one match per operator token (&&, <=, += ... count once).
_OPERATOR = re.compile(r"&&|\|\||\^\^|<<=?|>>=?|[-+*/%<>=!&|^]=?|\?|:")
_COMMENT = re.compile(r"/\*.*?\*/|//[^\n]*", re.S)


def _shader(scene):
    if isinstance(scene, dict):
        return scene.get("shader")
    return getattr(scene, "shader", None)


def student_sources(scene) -> dict[str, str]:
    """A scene's (a Scene or its dict) student stages: {"fragment": source, ...}."""
    shader = _shader(scene)
    if shader is None:
        return {}
    get = shader.get if isinstance(shader, dict) else (lambda name: getattr(shader, name, None))
    return {stage: get(stage) for stage in STAGES if get(stage)}


def job_sources(job: Job) -> dict[str, str]:
    """The student stages of a pool job's scenes (a render's, a grade pair's two), the last
    scene's that has any."""
    sources: dict[str, str] = {}
    for scene in job.scenes():
        sources = student_sources(scene) or sources
    return sources


def busiest_line(source: str) -> tuple[int, int]:
    """(line, operators): the 1-based line of ``source`` with the most operators, the
    longest such line on a tie (comments do not count; lines are the student's own)."""
    # Comments blanked with their newlines kept, so that line numbers stay the source's.
    text = _COMMENT.sub(lambda m: "\n" * m.group().count("\n"), source)
    best = (0, 0, 1)  # operators, length, line
    for number, line in enumerate(text.split("\n"), 1):
        candidate = (len(_OPERATOR.findall(line)), len(line.strip()), number)
        if candidate[:2] > best[:2]:
            best = candidate
    return best[2], best[0]


def compiler_crashed(sources: dict[str, str], attempts: int) -> ShadeplayError:
    """The 422 for a student shader on which the render process died ``attempts`` times."""
    stage, (line, operators) = max(((s, busiest_line(src)) for s, src in sources.items()), key=lambda p: p[1][1])
    message = (f"the GLSL compiler crashed on your shader; simplify the expression at line {line} "
               f"of the {stage} shader ({operators} operators on that line): split it into several statements")
    exc = ShadeplayError(
        "shader_compiler_crashed", message, loc=["shader", stage],
        errors=[{"stage": stage, "line": line, "column": 1, "message": message}],
    )
    exc.attempts = attempts  # read by grading, as a RenderFailed's
    return exc
