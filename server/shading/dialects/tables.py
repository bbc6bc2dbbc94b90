"""What the dialects' value tables share: the scene's matrices, its lights by kind, and the
samplers its material gives."""

from __future__ import annotations

import numpy as np

from server.geometry.transforms import (
    look_at,
    model_matrix,
    perspective,
    perspective_reversed_z,
)
from server.scene.schema import Scene
from server.shading.dialects.dialect import Missing, Sampler

# Slots of each light array the interface fills (the schema allows 8 lights in all).
MAX_LIGHTS = 8


def matrices(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The model, view and projection matrices (M, V, P)."""
    cam = scene.camera
    projection = perspective_reversed_z if scene.quality.depth == "reversed_float" else perspective
    return (
        model_matrix(scene.model),
        look_at(cam.eye, cam.target, cam.up),
        projection(cam.fov_y_deg, scene.width / scene.height, cam.near, cam.far),
    )


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def lights_of(scene: Scene) -> list:
    return [] if scene.lighting == "unlit" else list(scene.lights)


def first_of(scene: Scene, *types):
    return next((l for l in lights_of(scene) if isinstance(l, types)), None)


def none_of(what: str) -> Missing:
    return Missing(f"it needs {what} in the scene's lights, and there is none")


def diffuse_sampler(scene: Scene) -> Sampler:
    m = scene.material
    return Sampler("image", m.diffuse_map) if m.diffuse_map else Sampler("color", tuple(m.diffuse))


def normal_sampler(scene: Scene) -> Sampler | Missing:
    m = scene.material
    if m.normal_map is not None:
        return Sampler("normal", m.normal_map.texture)
    if m.bump_map is not None:
        return Sampler("bump", (m.bump_map.texture, m.bump_map.strength))
    return Missing("it is bound only when the scene sets material.normal_map or material.bump_map")
