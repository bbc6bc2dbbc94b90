"""A scene's uniform values, computed on the CPU in float64.

Lighting happens in one space, world or eye (``scene.space``).  Everything the shader
needs is brought into that space here: the model matrix, its normal matrix (the inverse
transpose, never computed in a shader), light positions and directions, and the eye.
"""

from __future__ import annotations

import math

import numpy as np

from server.geometry.transforms import look_at, model_matrix, normal_matrix, perspective
from server.scene.schema import DirectionalLight, PointLight, Scene, SpotLight


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def scene_uniforms(scene: Scene) -> dict[str, object]:
    """Uniform name -> value (float64 arrays; matrices row-major as in numpy)."""
    cam = scene.camera
    model = model_matrix(scene.model)
    view = look_at(cam.eye, cam.target, cam.up)
    proj = perspective(cam.fov_y_deg, scene.width / scene.height, cam.near, cam.far)

    if scene.space == "eye":
        to_lighting = view
        model_to_lighting = view @ model
        lighting_to_clip = proj
    else:
        to_lighting = np.eye(4)
        model_to_lighting = model
        lighting_to_clip = proj @ view

    def point(p) -> np.ndarray:
        return (to_lighting @ np.append(np.asarray(p, dtype=np.float64), 1.0))[:3]

    def direction(d) -> np.ndarray:
        return _unit(to_lighting[:3, :3] @ _unit(d))

    u: dict[str, object] = {
        "u_model": model_to_lighting,
        "u_normal_matrix": normal_matrix(model_to_lighting),
        "u_lighting_to_clip": lighting_to_clip,
        "u_eye": np.asarray(cam.eye, dtype=np.float64),
        "u_material.ambient": scene.material.ambient,
        "u_material.diffuse": scene.material.diffuse,
        "u_material.specular": scene.material.specular,
        "u_material.shininess": scene.material.shininess,
    }
    counts = {"directional": 0, "point": 0, "spot": 0}
    for light in scene.lights:
        kind = light.type
        name = f"u_{kind}[{counts[kind]}]"
        counts[kind] += 1
        u[f"{name}.ambient"] = light.ambient
        u[f"{name}.diffuse"] = light.diffuse
        u[f"{name}.specular"] = light.specular
        if isinstance(light, DirectionalLight):
            u[f"{name}.to_light"] = -direction(light.direction)
        if isinstance(light, (PointLight, SpotLight)):
            u[f"{name}.position"] = point(light.position)
            a = light.attenuation
            u[f"{name}.attenuation"] = (a.constant, a.linear, a.quadratic)
        if isinstance(light, SpotLight):
            u[f"{name}.direction"] = direction(light.direction)
            u[f"{name}.cos_cutoff"] = math.cos(math.radians(light.cutoff_deg))
            u[f"{name}.exponent"] = light.exponent
    return u


def write_uniforms(program, values: dict[str, object]) -> int:
    """Upload the values the program uses (inactive uniforms are skipped); returns how many."""
    written = 0
    for name, value in values.items():
        if name not in program:
            continue
        arr = np.asarray(value, dtype=np.float64)
        if arr.ndim == 2:
            arr = arr.T  # GLSL matrices are column-major
        program[name].write(np.ascontiguousarray(arr, dtype="f4").tobytes())
        written += 1
    return written
