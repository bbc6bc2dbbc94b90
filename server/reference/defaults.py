"""The scene as the reference reads it: every default the contract leaves implicit, derived
here from the request's own fields, apart from server/scene/parse.py.

The renderer gets its scene from ``parse.canonical()``, which fills in the same defaults.
If the reference consumed that canonical scene's spelled-out values, a wrong default in
parse.py would reach both sides alike and no comparison could see it.  So a test hands
the reference the request itself (the JSON dict, or the scene as validated), and this
module works out from it:

* a material preset, overridden field by field by what the scene sets itself;
* the cel table: ``bands`` n gives k_d·(i + 1)/n for i = 0 … n − 1 (k_d·i/n with
  ``quantize: "floor"``), no table and no bands
  the lecture's four reds (the bytes 0x44, 0x88, 0xCC, 0xFF);
* with the physically based models a point or spot light's colour is a radiant intensity,
  so a light that does not set ``attenuation`` (nor a falloff form) falls off as 1/d²
  (c = 0, 0, 1), and a light that does not set ``diffuse`` or ``specular`` gets, for each,
  the intensity that puts the irradiance π on the model's centre: I = π / f(|p − t|), t the
  model's translation and f the light's falloff there (π where f is 0, and f taken as at
  least 1e-20); a directional light E = π (docs/models.md, "Default intensities").

A scene that already spells them out (a canonical one) comes through unchanged.  Shared
with the renderer: the schema's types and the presets' table, which are the contract.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from server.reference.lighting import distance_falloff
from server.scene.presets import MATERIAL_PRESETS
from server.scene.schema import Attenuation, Cel, Material, Scene, conventions_of

PHYSICAL = ("normalized_phong", "normalized_blinn_phong", "ggx")
LECTURE_REDS = tuple((byte / 255.0, 0.0, 0.0) for byte in (0x44, 0x88, 0xCC, 0xFF))


def material(m: Material) -> Material:
    if m.preset is None:
        return m
    values = {k: v for k, v in MATERIAL_PRESETS[m.preset].items() if k != "source"}
    for name in m.model_fields_set - {"preset"}:
        values[name] = getattr(m, name)
    return Material(**values)


def cel_table(cel: Cel | None, diffuse) -> tuple[Cel, list[tuple[float, float, float]]]:
    cel = cel if cel is not None else Cel()
    if cel.bands is not None:
        # "floor": floor(tc·n)/n, the GLSL Cookbook's toon levels; "ceil": (floor(tc·n) + 1)/n.
        n, first = cel.bands, (0 if cel.quantize == "floor" else 1)
        return cel, [tuple(float(c) * (i + first) / n for c in diffuse) for i in range(n)]
    if cel.table is not None:
        return cel, [tuple(float(c) for c in row) for row in cel.table]
    return cel, list(LECTURE_REDS)


def _intensity(light, scene: Scene) -> float:
    if light.type == "directional":
        return math.pi
    centre = np.asarray(scene.model.translate, dtype=np.float64)
    d = float(np.linalg.norm(np.asarray(light.position, dtype=np.float64) - centre))
    clamp = conventions_of(scene).clamp_attenuation
    f = float(distance_falloff(light, np.array(d), clamp))
    return math.pi / max(f, 1e-20) if f > 0 else math.pi


def lights(scene: Scene) -> list:
    if scene.lighting not in PHYSICAL:
        return list(scene.lights)
    out = []
    for light in scene.lights:
        given = set(light.model_fields_set)
        lecture = getattr(getattr(light, "falloff", None), "form", "lecture") == "lecture"
        if light.type != "directional" and lecture and "attenuation" not in given:
            light = light.model_copy(update={"attenuation": Attenuation(constant=0.0, linear=0.0, quadratic=1.0)})
        colours = [k for k in ("diffuse", "specular") if k not in given]
        if colours:
            i = _intensity(light, scene)
            light = light.model_copy(update={k: (i, i, i) for k in colours})
        out.append(light)
    return out


def resolve(scene: Any) -> Scene:
    """The scene with its implicit defaults made explicit, by the reference's own rules.
    ``scene``: a request dict, a validated :class:`Scene`, or a canonical one."""
    if isinstance(scene, dict):
        scene = Scene.model_validate(scene)
    mat = material(scene.material)
    update: dict[str, Any] = {"material": mat, "lights": lights(scene)}
    if scene.lighting == "cel":
        cel, table = cel_table(scene.cel, mat.diffuse)
        update["cel"] = cel.model_copy(update={"table": table, "bands": None})
    return scene.model_copy(update=update)
