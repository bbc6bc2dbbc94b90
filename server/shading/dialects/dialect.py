"""What a dialect is: a tutorial family's names for what the service supplies
(docs/shader-interface.md).

A dialect says which attribute names and locations the mesh's buffers go to, which GLSL
version a source without ``#version`` gets, which built-in vertex stage runs beside a
student's fragment stage, (three.js only) the declarations its ``ShaderMaterial`` puts in
front of every shader, and its value table: every uniform name it fills for a scene, with
the value (computed on the CPU in float64), a :class:`Sampler`, or :class:`Missing`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from server.scene.schema import Scene
    from server.shading.features import FeatureKey

# The mesh's vertex buffers (server/gpu/meshes.py names them so).
POSITION, NORMAL, TANGENT, UV = "a_position", "a_normal", "a_tangent", "a_uv"


@dataclass(frozen=True)
class Missing:
    """A name the dialect knows that this scene cannot fill, and why."""

    reason: str


@dataclass(frozen=True)
class Sampler:
    kind: str  # "image", "bump", "normal", "cube" (an asset) or "color" (a 1×1 texture)
    source: object  # the asset id, (id, strength) for a bump map, or an RGB colour


# A dialect's value table: uniform name (``#sampler`` for a sampler) -> value, Sampler or Missing.
Table = Callable[["Scene", "FeatureKey"], "dict[str, object]"]


@dataclass(frozen=True, eq=False)
class Dialect:
    """One entry of the registry (server/shading/dialects/__init__.py); one instance per
    name, compared by identity (the registry pickles it by name)."""

    name: str
    title: str  # how the docs and messages name it
    attributes: dict[str, str]  # attribute name -> mesh buffer
    locations: dict[int, str]  # layout(location = N) -> mesh buffer, for names of one's own
    uniforms: Table  # what it supplies for a scene
    es: bool = False  # a source without #version is GLSL ES 1.00 (else 410 core)
    # The built-in vertex stage beside a student's fragment stage, under shaders/ (an ES
    # dialect's is written in GLSL ES 1.00 and translated when the student writes 3.00,
    # since both stages must share a version); None: the scene's own composed vertex stage.
    vertex: str | None = None
    # Its names are the service's own, which the renderer writes for every program
    # (server/gpu/binding.py): its table adds to those, and the plan binds nothing itself.
    # A tutorial's dialect is fed its own table only.
    own_uniforms_only: bool = True
    # Declarations put after #version when the student's source does not declare the
    # name itself (three.js's ShaderMaterial prefix), per stage.
    prelude: dict[str, tuple[str, ...]] = field(default_factory=dict)
    # A concept's name in this dialect, for "`FragPos` is the LearnOpenGL name: use ...".
    concepts: dict[str, str] = field(default_factory=dict)

    @property
    def supplies_vertex_stage(self) -> bool:
        """A vertex stage of its own runs beside a student's fragment stage."""
        return self.vertex is not None
