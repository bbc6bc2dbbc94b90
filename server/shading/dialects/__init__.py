"""The dialects: whose names a student's shader may use (docs/shader-interface.md).

Each dialect is one module of this package (its names, what it supplies, its vertex stage,
its value table); this is where they are registered.  The registry must name the schema's
dialects (``server.scene.schema.DIALECTS``, the contract), in its order, with the schema's
default first: a mismatch raises here, at import, not at a student's render.
"""

from __future__ import annotations

import copyreg

from server.scene.schema import DEFAULT_DIALECT
from server.scene.schema import DIALECTS as SCHEMA_DIALECTS
from server.shading.dialects import glsl_cookbook, learnopengl, shadeplay, threejs, webgl
from server.shading.dialects.dialect import Dialect, Missing, Sampler

__all__ = ["DEFAULT", "DIALECTS", "Dialect", "Missing", "Sampler", "check_registry", "dialect", "dialect_hint",
           "other_dialect_name"]

REGISTERED: tuple[Dialect, ...] = tuple(m.DIALECT for m in (shadeplay, learnopengl, glsl_cookbook, webgl, threejs))


def check_registry(registered: tuple[Dialect, ...], names: tuple[str, ...], default: str) -> None:
    """The registered dialects are the schema's, in its order, the default first."""
    got = tuple(d.name for d in registered)
    if got != tuple(names) or not got or got[0] != default:
        raise RuntimeError(
            f"the dialect registry {got} does not match the schema's dialects {tuple(names)} "
            f"(default {default!r} first): register each in server/shading/dialects/__init__.py"
        )


check_registry(REGISTERED, SCHEMA_DIALECTS, DEFAULT_DIALECT)

DIALECTS: dict[str, Dialect] = {d.name: d for d in REGISTERED}
DEFAULT: Dialect = DIALECTS[DEFAULT_DIALECT]


def dialect(name: str) -> Dialect:
    return DIALECTS[name]


# A key that crosses a process boundary carries its dialect by name: the other side's entry.
copyreg.pickle(Dialect, lambda d: (dialect, (d.name,)))


def other_dialect_name(name: str, current: Dialect) -> tuple[Dialect, str | None] | None:
    """If ``name`` is another dialect's word for a concept: that dialect, and this one's word."""
    for d in DIALECTS.values():
        if d is current:
            continue
        for concept, word in d.concepts.items():
            if word == name or ("." in word and word.split(".")[0] == name):
                return d, current.concepts.get(concept)
    return None


def dialect_hint(name: str, current: Dialect) -> tuple[str, dict] | None:
    """Where ``name`` is another dialect's word: the sentence that says so, and the ``fix``
    to merge into the request's ``shader`` (that dialect), for an error about ``name``."""
    other = other_dialect_name(name, current)
    if other is None:
        return None
    theirs, ours = other
    use = f" or use `{ours}`" if ours else ""
    return f'`{name}` is the {theirs.title} name: send "dialect": "{theirs.name}"{use}', {"dialect": theirs.name}
