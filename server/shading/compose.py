"""FeatureKey -> GLSL source, assembled from ``shaders/`` with ``#include <chunk>``.

The prologue is the ``#version`` line and the key's ``#define``s, then ``#line 1 0`` so that
line numbers in the template stay true.  Each included chunk gets its own GLSL source-string
number (``#line 1 N``), and the line after the include is restored with ``#line``, so a
compile error ``N:LINE`` points at the right file and line; ``ComposedShader.sources`` maps
N to the file name.  A chunk is included once per stage, and an include the key does not
need leaves an empty line, so the source holds nothing of it.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from server.shading.features import FeatureKey, OutlineKey, Stage

GLSL_VERSION = "#version 410 core"
_INCLUDE = re.compile(r"^[ \t]*#include\s*<([A-Za-z0-9_]+)>[ \t]*$")


def shader_dir() -> Path:
    override = os.environ.get("SHADEPLAY_SHADER_DIR")
    return Path(override) if override else Path(__file__).resolve().parents[2] / "shaders"


@lru_cache(maxsize=None)
def _read(relative: str) -> str:
    return (shader_dir() / relative).read_text()


@dataclass
class ComposedShader:
    source: str
    sources: list[str] = field(default_factory=list)  # GLSL source-string number -> file


class _Composer:
    def __init__(self, key: FeatureKey, stage: Stage) -> None:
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


def student_stage(source: str) -> ComposedShader:
    """A student's source runs as written; without a #version line it gets ours, and
    `#line 1` keeps every line number the student's own."""
    first = next((line for line in source.splitlines() if line.strip()), "")
    if first.lstrip().startswith("#version"):
        return ComposedShader(source, ["student"])
    return ComposedShader(f"{GLSL_VERSION}\n#line 1 0\n{source}", ["student"])


def compose(key: FeatureKey | OutlineKey, stage: Stage) -> ComposedShader:
    custom = getattr(key, f"custom_{stage}", None)
    if custom is not None:
        return student_stage(custom)
    template = key.templates[0] if stage == "vertex" else key.templates[1]
    composer = _Composer(key, stage)
    body = composer.expand(template)
    prologue = [GLSL_VERSION]
    prologue += [f"#define {n} {v}" if v is not None else f"#define {n}" for n, v in key.defines()]
    prologue.append("#line 1 0")
    return ComposedShader("\n".join(prologue + body) + "\n", composer.sources)


@lru_cache(maxsize=256)
def program_source(key: FeatureKey | OutlineKey) -> tuple[ComposedShader, ComposedShader]:
    """Both stages for a key (pure text: safe to call in the web process)."""
    return compose(key, "vertex"), compose(key, "fragment")
