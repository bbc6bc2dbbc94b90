"""three.js's ``ShaderMaterial`` names (GLSL ES 1.00 by default): ``position``, ``modelMatrix``,
``cameraPosition`` ..., the declarations its prefix puts in front of every shader, and its
vertex stage."""

from __future__ import annotations

from typing import TYPE_CHECKING

from server.geometry.transforms import normal_matrix
from server.scene.schema import Scene
from server.shading.dialects.dialect import NORMAL, POSITION, TANGENT, UV, Dialect
from server.shading.dialects.tables import matrices

if TYPE_CHECKING:
    from server.shading.features import FeatureKey


def uniforms(scene: Scene, key: FeatureKey) -> dict[str, object]:
    M, V, P = matrices(scene)
    return {
        "modelMatrix": M, "modelViewMatrix": V @ M, "projectionMatrix": P, "viewMatrix": V,
        "normalMatrix": normal_matrix(V @ M), "cameraPosition": scene.camera.eye, "isOrthographic": False,
    }


_THREE_VERTEX = (
    "uniform mat4 modelMatrix;", "uniform mat4 modelViewMatrix;", "uniform mat4 projectionMatrix;",
    "uniform mat4 viewMatrix;", "uniform mat3 normalMatrix;", "uniform vec3 cameraPosition;",
    "uniform bool isOrthographic;",
    "attribute vec3 position;", "attribute vec3 normal;", "attribute vec2 uv;", "attribute vec4 tangent;",
)
_THREE_FRAGMENT = ("uniform mat4 viewMatrix;", "uniform vec3 cameraPosition;", "uniform bool isOrthographic;")

DIALECT = Dialect(
    "threejs", "three.js (ShaderMaterial)",
    attributes={"position": POSITION, "normal": NORMAL, "uv": UV, "tangent": TANGENT},
    locations={},
    uniforms=uniforms,
    es=True,
    vertex="dialects/threejs.vert",
    prelude={"vertex": _THREE_VERTEX, "fragment": _THREE_FRAGMENT},
    concepts={
        "position_in": "position", "normal_in": "normal", "uv_in": "uv",
        "normal_var": "vNormal", "uv_var": "vUv", "position_var": "vViewPosition",
        "model": "modelMatrix", "view": "viewMatrix", "projection": "projectionMatrix",
        "normal_matrix": "normalMatrix", "eye": "cameraPosition",
    },
)
