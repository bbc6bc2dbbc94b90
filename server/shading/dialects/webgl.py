"""webglfundamentals' names (GLSL ES 1.00 by default): ``a_position``, ``u_world``,
``u_lightWorldPosition`` ... and its vertex stage."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from server.scene.schema import DirectionalLight, PointLight, Scene, SpotLight
from server.shading.dialects.dialect import NORMAL, POSITION, UV, Dialect
from server.shading.dialects.tables import (
    diffuse_sampler,
    first_of,
    lights_of,
    matrices,
    none_of,
    unit,
)

if TYPE_CHECKING:
    from server.shading.features import FeatureKey


def uniforms(scene: Scene, key: FeatureKey) -> dict[str, object]:
    M, V, P = matrices(scene)
    m = scene.material
    u: dict[str, object] = {
        "u_world": M, "u_worldInverseTranspose": np.linalg.inv(M).T, "u_worldViewProjection": P @ V @ M,
        "u_matrix": P @ V @ M, "u_projection": P, "u_view": V, "u_viewProjection": P @ V,
        "u_viewWorldPosition": scene.camera.eye, "u_color": (*m.diffuse, 1.0), "u_shininess": m.shininess,
        "u_texture#sampler": diffuse_sampler(scene),
    }
    lights = lights_of(scene)
    directional, positional, spot = first_of(scene, DirectionalLight), first_of(scene, PointLight, SpotLight), first_of(scene, SpotLight)
    u["u_reverseLightDirection"] = -unit(directional.direction) if directional else none_of("a directional light")
    u["u_lightWorldPosition"] = positional.position if positional else none_of("a point or spot light")
    u["u_lightColor"] = lights[0].diffuse if lights else none_of("a light")
    # The lessons have no k_s: their specular colour is the light's, times the material's here.
    u["u_specularColor"] = tuple(np.multiply(lights[0].specular, m.specular)) if lights else none_of("a light")
    if spot is not None:
        inner = spot.inner_cutoff_deg if spot.inner_cutoff_deg is not None else spot.cutoff_deg
        u.update({"u_lightDirection": unit(spot.direction), "u_limit": math.cos(math.radians(spot.cutoff_deg)),
                  "u_innerLimit": math.cos(math.radians(inner)), "u_outerLimit": math.cos(math.radians(spot.cutoff_deg))})
    return u


DIALECT = Dialect(
    "webgl", "WebGL (webglfundamentals)",
    attributes={"a_position": POSITION, "a_normal": NORMAL, "a_texcoord": UV},
    locations={0: POSITION, 1: NORMAL, 2: UV},
    uniforms=uniforms,
    es=True,
    vertex="dialects/webgl.vert",
    concepts={
        "position_in": "a_position", "normal_in": "a_normal", "uv_in": "a_texcoord",
        "normal_var": "v_normal", "uv_var": "v_texcoord", "position_var": "v_worldPosition",
        "model": "u_world", "normal_matrix": "u_worldInverseTranspose", "projection": "u_worldViewProjection",
        "eye": "u_viewWorldPosition", "kd": "u_color", "shininess": "u_shininess",
        "light_position": "u_lightWorldPosition",
    },
)
