"""Compiled programs, one per FeatureKey per GL context.

pyrender keys its cache on the context and the sorted defines; here the cache belongs to
the context's renderer, so the key alone is enough.  Counters let tests and metrics see
whether a render compiled anything.
"""

from __future__ import annotations

import moderngl

from server.shading.compose import program_source
from server.shading.features import FeatureKey


class ProgramCache:
    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self._programs: dict[FeatureKey, moderngl.Program] = {}
        self.compiles = 0
        self.hits = 0

    def get(self, key: FeatureKey) -> tuple[moderngl.Program, bool]:
        """The program for ``key`` and whether it had to be compiled now."""
        program = self._programs.get(key)
        if program is not None:
            self.hits += 1
            return program, False
        vertex, fragment = program_source(key)
        program = self.ctx.program(vertex_shader=vertex.source, fragment_shader=fragment.source)
        self._programs[key] = program
        self.compiles += 1
        return program, True

    def __len__(self) -> int:
        return len(self._programs)
