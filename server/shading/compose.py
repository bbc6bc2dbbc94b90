"""A program's key (a ``ProgramKey``: a FeatureKey, the outline's, the skybox's, ...) -> GLSL
source, assembled from ``shaders/`` with ``#include <chunk>`` (the key's ``chunk_for``).

The prologue is the ``#version`` line and the key's ``#define``s, then ``#line 1 0`` so that
line numbers in the template stay true.  Each included chunk gets its own GLSL source-string
number (``#line 1 N``), and the line after the include is restored with ``#line``, so a
compile error ``N:LINE`` points at the right file and line; ``ComposedShader.sources`` maps
N to the file name.  A chunk is included once per stage, and an include the key does not
need leaves an empty line, so the source holds nothing of it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from server.config import Settings
from server.shading.declarations import Version, parse, version_of
from server.shading.dialects import DEFAULT, Dialect
from server.shading.features import ProgramKey, Stage
from server.shading.fold import fold

GLSL_VERSION = "#version 410 core"
_INCLUDE = re.compile(r"^[ \t]*#include\s*<([A-Za-z0-9_]+)>[ \t]*$")


@lru_cache(maxsize=1)
def shader_dir() -> Path:
    """SHADEPLAY_SHADER_DIR (through Settings), else the checkout's shaders/; read once a
    process, like the files themselves (_read)."""
    override = Settings().shader_dir
    return Path(override) if override else Path(__file__).resolve().parents[2] / "shaders"


@lru_cache(maxsize=None)
def _read(relative: str) -> str:
    return (shader_dir() / relative).read_text()


@dataclass
class ComposedShader:
    source: str
    sources: list[str] = field(default_factory=list)  # GLSL source-string number -> file


class _Composer:
    def __init__(self, key: ProgramKey, stage: Stage) -> None:
        self.key, self.stage = key, stage
        self.sources: list[str] = []
        self.included: set[str] = set()

    def expand(self, relative: str) -> list[str]:
        number = len(self.sources)
        self.sources.append(relative)
        out: list[str] = []
        for lineno, line in enumerate(_read(relative).splitlines(), start=1):
            m = _INCLUDE.match(line)
            if not m:
                out.append(line)
                continue
            name = m.group(1)
            chunk = self.key.chunk_for(name, self.stage)
            if chunk is None or chunk in self.included:
                # Not needed (or already in): leave no trace, only the line, to keep numbering.
                out.append("")
                continue
            self.included.add(chunk)
            path = f"chunks/{chunk}.glsl"
            if not (shader_dir() / path).is_file():
                raise FileNotFoundError(f"{relative}:{lineno}: no chunk {path} for <{name}>")
            out.append(f"#line 1 {len(self.sources)}")
            out.extend(self.expand(path))
            out.append(f"#line {lineno + 1} {number}")
        return out


ES_100 = "#version 100"


def _version_line(v: Version) -> str:
    return ES_100 if v.number == 100 else f"#version {v.number} {v.profile}"


def student_version(source: str, d: Dialect) -> Version:
    """The version a student's source runs as: its own #version, else the dialect's default
    (GLSL ES 1.00 for the web dialects, 410 core for the rest)."""
    return version_of(source) or (Version(100, "es", 0) if d.es else Version(410, "core", 0))


def student_stage(source: str, stage: Stage = "fragment", d: Dialect = DEFAULT) -> ComposedShader:
    """A student's source runs as written.  Without a #version line it gets the dialect's
    (blank lines and comments may come before one), and a dialect's prelude (three.js's
    declarations) goes after it; `#line` keeps every line number the student's own."""
    own = version_of(source)
    declared = {decl.name for decl in parse(source).globals}
    prelude = [p for p in d.prelude.get(stage, ()) if p.rstrip(";").split()[-1] not in declared]
    version = student_version(source, d)
    if version.es and stage == "fragment" and d.prelude:
        prelude.insert(0, "precision highp float;")  # three.js's prefix sets it too
    if version.number >= 300 and version.es:
        prelude = [_to_300es(p) for p in prelude]
    if own is None:
        head, body, first = [_version_line(version)], source, 1
    else:
        lines = source.split("\n")
        head, body, first = lines[: own.line], "\n".join(lines[own.line :]), own.line + 1
        if not prelude:
            return ComposedShader(source, ["student"])
    return ComposedShader("\n".join(head + prelude + [f"#line {first} 0", body]), ["student"])


_ES3_WORDS = {"attribute": "in", "varying": "out"}


def _to_300es(line: str) -> str:
    """A GLSL ES 1.00 vertex declaration in ES 3.00's words (our own built-in text only)."""
    word, _, rest = line.partition(" ")
    return f"{_ES3_WORDS[word]} {rest}" if word in _ES3_WORDS else line


def _dialect_vertex(key: ProgramKey) -> ComposedShader:
    """A dialect's built-in vertex stage, in the language version of the student's fragment
    stage (ES stages link only with the same version)."""
    d = key.dialect_entry
    version = student_version(key.custom_source("fragment"), d)
    text = _read(d.vertex)
    if version.es and version.number >= 300:
        text = "\n".join(_to_300es(line) for line in text.splitlines())
    elif not version.es:
        version = Version(410, "core", 0)
    return ComposedShader(f"{_version_line(version)}\n#line 1 0\n{text}\n", [d.vertex])


def compose(key: ProgramKey, stage: Stage) -> ComposedShader:
    custom = key.custom_source(stage)
    if custom is not None:
        # The light counts the scene fixes, as constants (server/shading/fold.py), for a
        # dialect that is fed the service's names (the counts are among them).
        d = key.dialect_entry
        return student_stage(custom if d.own_uniforms_only else fold(custom, getattr(key, "folded", ())), stage, d)
    if stage == "vertex" and key.dialect_entry.supplies_vertex_stage:
        return _dialect_vertex(key)
    template = key.templates[0] if stage == "vertex" else key.templates[1]
    composer = _Composer(key, stage)
    body = composer.expand(template)
    prologue = [GLSL_VERSION]
    prologue += [f"#define {n} {v}" if v is not None else f"#define {n}" for n, v in key.defines()]
    prologue.append("#line 1 0")
    return ComposedShader("\n".join(prologue + body) + "\n", composer.sources)


@lru_cache(maxsize=256)
def program_source(key: ProgramKey) -> tuple[ComposedShader, ComposedShader]:
    """Both stages for a key (pure text: safe to call in the web process)."""
    return compose(key, "vertex"), compose(key, "fragment")
