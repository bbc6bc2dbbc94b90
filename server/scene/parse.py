"""Request bytes -> a validated, canonical :class:`Scene`.

Python's ``json`` module accepts ``NaN`` and ``Infinity`` (not JSON) by default.  They are
let through to pydantic as floats here, so that the rejection carries the field's ``loc``;
the models have ``allow_inf_nan=False``.  An integer of more digits than Python converts
(``sys.get_int_max_str_digits()``, 4300) is refused while parsing, saying where it is.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import sys
from typing import Any

from pydantic import ValidationError

from server.config import Settings, get_settings
from server.errors import ShadeplayError, invalid
from server.scene.presets import MATERIAL_PRESETS
from server.scene.schema import (
    LECTURE_TOON_TABLE,
    AssetMesh,
    PHYSICAL_MODELS,
    Cel,
    DEFAULT_CONVENTIONS,
    DirectionalLight,
    Material,
    Output,
    PointLight,
    Scene,
    SpotLight,
    conventions_of,
    default_attenuation,
)

_LIGHT_TAGS = {"directional", "point", "spot"}
_MESH_TAGS = {"sphere", "cube", "plane", "torus", "asset"}
_FALLOFF_TAGS = {"lecture", "windowed", "decay"}


def _clean_loc(loc: tuple) -> list[str | int]:
    """Drop the tag pydantic inserts for a discriminated union, leaving a JSON path."""
    out: list[str | int] = []
    for i, part in enumerate(loc):
        prev = loc[i - 1] if i else None
        if part in _LIGHT_TAGS and isinstance(prev, int) and "lights" in loc[:i]:
            continue
        if part in _MESH_TAGS and prev == "mesh":
            continue
        if part in _FALLOFF_TAGS and prev == "falloff":
            continue
        out.append(part)
    return out


def validation_error(exc: ValidationError, prefix: tuple = ()) -> ShadeplayError:
    errors = []
    for e in exc.errors(include_url=False, include_context=False, include_input=False):
        loc = list(prefix) + _clean_loc(e["loc"])
        msg = e["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, ") :]
        errors.append({"loc": loc, "message": msg, "type": e["type"]})
    first = errors[0]
    where = ".".join(str(p) for p in first["loc"]) or "scene"
    more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
    return ShadeplayError(
        "validation_error", f"{where}: {first['message']}{more}", loc=first["loc"], errors=errors
    )


# A JSON string or a number, to find a number by its position (strings skipped whole).
_TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|-?[0-9]+(?:\.[0-9]+)?(?:[eE][-+]?[0-9]+)?', re.DOTALL)


class _LongInteger(Exception):
    pass


def _parse_int(text: str) -> int:
    limit = sys.get_int_max_str_digits()
    if len(text) > limit and len(text.lstrip("-")) > limit:
        raise _LongInteger(text)
    return int(text)


def _long_integer(raw: bytes | str, limit: int) -> ShadeplayError:
    text = raw.decode("utf-8", "replace") if isinstance(raw, (bytes, bytearray)) else raw
    where = ""
    for m in _TOKEN.finditer(text):
        token = m.group()
        if token[0] != '"' and token.lstrip("-").isdigit() and len(token.lstrip("-")) > limit:
            line = text.count("\n", 0, m.start()) + 1
            where = f" at line {line} column {m.start() - (text.rfind(chr(10), 0, m.start()) + 1) + 1}"
            break
    return ShadeplayError(
        "invalid_json", f"the body's JSON has an integer of more than {limit} digits{where}: over the limit of "
                        f"{limit} digits (Python's integer-string conversion limit); no field takes a number near that size")


def loads(raw: bytes | str) -> Any:
    """Parse JSON; a syntax error is the client's and gets a 422 saying where."""
    try:
        # parse_int: Python's own int() refuses (ValueError) past its digit limit, which
        # surfaced as a 500.
        return json.loads(raw, parse_constant=float, parse_int=_parse_int)
    except _LongInteger:
        raise _long_integer(raw, sys.get_int_max_str_digits()) from None
    except json.JSONDecodeError as exc:
        raise ShadeplayError(
            "invalid_json", f"the body is not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        ) from None
    except RecursionError:
        raise ShadeplayError("invalid_json", "the body's JSON is nested too deeply") from None
    except UnicodeDecodeError:
        raise ShadeplayError("invalid_json", "the body is not UTF-8 text") from None


def parse_scene(data: Any, settings: Settings | None = None, *, prefix: tuple = (), assets=None) -> Scene:
    """Validate a decoded JSON value against the contract and the configured limits, and,
    given the asset library, the assets it refers to."""
    settings = settings or get_settings()
    if not isinstance(data, dict):
        raise ShadeplayError("validation_error", "a scene is a JSON object", loc=list(prefix))
    try:
        scene = Scene.model_validate(data, context={"limits": settings})
    except ValidationError as exc:
        raise validation_error(exc, prefix) from None
    env = scene.environment
    if scene.lighting == "ggx" and env is not None and env.reflect is not None and env.reflect.roughness > 0:
        raise invalid(
            list(prefix) + ["environment", "reflect", "roughness"],
            'with lighting "ggx" the environment lights the surface through the material\'s own roughness and '
            "Fresnel (image-based lighting, docs/models.md): leave reflect.roughness out and set material.roughness",
        )
    if assets is not None:
        check_assets(scene, assets, prefix)
    return canonical(scene)


def _a(noun: str) -> str:
    return ("an " if noun[0] in "aeiou" else "a ") + noun


def asset_meta(assets, asset_id: str, kind: str, loc: list) -> dict:
    """The metadata of the asset a request names at ``loc``, which must exist and be a ``kind``."""
    try:
        meta = assets.meta(asset_id)
    except ShadeplayError:
        raise invalid(loc, f"no asset {asset_id!r}; upload it to POST /v1/assets first") from None
    if meta["kind"] != kind:
        raise invalid(loc, f"{asset_id} is {_a(meta['kind'])}, not {_a(kind)}")
    return meta


def check_assets(scene: Scene, assets, prefix: tuple = ()) -> None:
    """Every id exists and is of the right kind; textures need UVs and per-fragment shading."""
    pre = list(prefix)

    has_uvs = True
    if isinstance(scene.mesh, AssetMesh):
        has_uvs = bool(asset_meta(assets, scene.mesh.asset, "mesh", pre + ["mesh", "asset"]).get("has_uvs"))
    m = scene.material
    for field, asset_id in (
        (["diffuse_map"], m.diffuse_map),
        (["normal_map", "texture"], m.normal_map.texture if m.normal_map else None),
        (["bump_map", "texture"], m.bump_map.texture if m.bump_map else None),
    ):
        if asset_id is None:
            continue
        loc = pre + ["material"] + field
        asset_meta(assets, asset_id, "image", loc)
        if not has_uvs:
            raise invalid(loc, "the mesh has no UVs to map a texture by")
        if scene.shading != "phong":
            raise invalid(loc, f'textures are sampled per fragment: they need shading "phong", not "{scene.shading}"')
    if scene.environment is not None:
        asset_meta(assets, scene.environment.cubemap, "cubemap", pre + ["environment", "cubemap"])


def resolve_material(material: Material) -> Material:
    """A preset's values, overridden by any field the scene sets itself."""
    if material.preset is None:
        return material
    values = {k: v for k, v in MATERIAL_PRESETS[material.preset].items() if k != "source"}
    values.update({k: getattr(material, k) for k in material.model_fields_set if k != "preset"})
    return Material(**values)


def resolve_cel(scene: Scene, material: Material) -> Cel | None:
    """The cel settings with the table spelled out (the lecture's reds by default)."""
    if scene.lighting != "cel":
        return None
    cel = scene.cel or Cel()
    if cel.bands is not None:
        n, first = cel.bands, (0 if cel.quantize == "floor" else 1)  # the band's lower or upper edge
        table = [tuple(c * (i + first) / n for c in material.diffuse) for i in range(n)]
    else:
        table = cel.table if cel.table is not None else [tuple(c) for c in LECTURE_TOON_TABLE]
    return cel.model_copy(update={"table": [tuple(c) for c in table], "bands": None})


# The irradiance (W/m²) a physically based model's light delivers, by default, to the model's
# centre: a white Lambertian surface facing it there has radiance E/π = 1, the lecture's image.
DEFAULT_IRRADIANCE = math.pi
# Below this the default intensity π / f stops growing, so that intensity · f_a stays well
# inside float32 for the farthest lights a scene can hold (docs/models.md).
MIN_DEFAULT_FALLOFF = 1e-20
# Filament's and three.js's floors under d² and d^decay.
WINDOWED_EPSILON, DECAY_EPSILON = 1e-4, 0.01


def falloff_at(light, d: float, clamp: bool = True) -> float:
    """f(d) of a point or spot light by its falloff form (docs/models.md, "Light falloff")."""
    form = light.falloff.form if light.falloff is not None else "lecture"
    if form == "lecture":
        a = light.attenuation
        total = a.constant + a.linear * d + a.quadratic * d * d
        f = 1.0 / total if total > 0 else math.inf
        return min(f, 1.0) if clamp else f
    reach = light.falloff.range if form == "windowed" else light.falloff.distance
    window = max(1.0 - (d / reach) ** 4, 0.0) ** 2 if reach > 0 else 1.0
    if form == "windowed":
        return window / max(d * d, WINDOWED_EPSILON)
    return window / max(d**light.falloff.decay, DECAY_EPSILON)  # 0^0 = 1


def default_intensity(light, centre, clamp: bool = True) -> float:
    """A physically based model's colour for a light that leaves ``diffuse`` or ``specular``
    unset: I = π / f(d_c) W/sr, d_c the distance from the light to the model's centre, so the
    centre receives E = π; a directional light's E = π W/m².  Where f(d_c) = 0 (beyond a
    windowed light's range) it stays π."""
    if isinstance(light, DirectionalLight):
        return DEFAULT_IRRADIANCE
    f = falloff_at(light, math.dist(light.position, centre), clamp)
    return DEFAULT_IRRADIANCE / max(f, MIN_DEFAULT_FALLOFF) if f > 0 else DEFAULT_IRRADIANCE


def resolve_lights(scene: Scene) -> list:
    """With the physically based models a point or spot light's colour is a radiant
    intensity, so a light that does not set its attenuation falls off as 1/d² (the schema's
    ``default_attenuation``), and a light that does not set its colours gets the default
    intensity (``default_intensity``).  A falloff of the lecture's form is no falloff field
    (one scene, one program)."""
    physical = scene.lighting in PHYSICAL_MODELS
    clamp = conventions_of(scene).clamp_attenuation
    out = []
    for light in scene.lights:
        positional = isinstance(light, (PointLight, SpotLight))
        if positional and light.falloff is not None and light.falloff.form == "lecture":
            fields = set(light.model_fields_set) - {"falloff"}
            light = light.model_copy(update={"falloff": None})
            light.model_fields_set.intersection_update(fields)
        default = default_attenuation(scene.lighting, light)
        if default is not None:
            light = light.model_copy(update={"attenuation": default})
            light.model_fields_set.add("attenuation")
        if physical:
            unset = [k for k in ("diffuse", "specular") if k not in light.model_fields_set]
            if unset:
                i = default_intensity(light, scene.model.translate, clamp)
                light = light.model_copy(update={k: (i, i, i) for k in unset})
                light.model_fields_set.update(unset)
        out.append(light)
    return out


def canonical(scene: Scene) -> Scene:
    """Defaults filled and presets resolved: two scenes that render alike compare equal."""
    material = resolve_material(scene.material)
    # SCENE.md's own conventions, spelled out or not, are one scene (one ETag, one program).
    conventions = None if scene.conventions == DEFAULT_CONVENTIONS else scene.conventions
    # Likewise SCENE.md's output (no exposure, no curve) spelled out.
    output = None if scene.output == Output() else scene.output
    return scene.model_copy(
        update={
            "material": material, "cel": resolve_cel(scene, material), "lights": resolve_lights(scene),
            "conventions": conventions, "output": output,
        }
    )


def canonical_json(scene: Scene) -> str:
    # Floats go through repr (shortest round trip), so the text is stable across runs.
    return json.dumps(scene.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))


def scene_hash(scene: Scene) -> str:
    return hashlib.sha256(canonical_json(scene).encode()).hexdigest()
