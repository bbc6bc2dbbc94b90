"""A scene reduced to the few facts that decide its shader program.

Two scenes with the same :class:`FeatureKey` run the same GLSL; everything else about them
(colours, positions, sizes) is uniforms.  A template's ``#include <name>`` names a chunk file
(``chunks/name.glsl``) or a *slot*: :data:`SLOTS` has, for each slot, the rule that picks the
chunk file a key needs there, or none.  The composed source thus holds only what the scene
needs (three.js's ``USE_*`` prefix, done by omission instead of ``#ifdef``), and ``defines()``
emits only what a chunk reads (the light counts, ``CEL_GRADIENT``).

The other programs' keys live here too (the uber-shader's in server/shading/uber.py): the
bake's and the GLSL harness's (FeatureKeys with a rule or templates of their own), and the
fixed programs' (the cel outline, the skybox, image-based lighting's prefilter).
"""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass, fields
from typing import Any, Callable, ClassVar, Literal, Mapping, Protocol, runtime_checkable

from server.scene.schema import Attenuation, DirectionalLight, PointLight, Scene, SpotLight, conventions_of
from server.shading.dialects import DEFAULT as DEFAULT_DIALECT
from server.shading.dialects import Dialect, dialect
from server.shading.fold import Constants, constants_of

Stage = Literal["vertex", "fragment"]
Define = tuple[str, "str | None"]  # (name, value); None: ``#define NAME`` alone


@runtime_checkable
class ProgramKey(Protocol):
    """What ``compose()`` and ``ProgramCache`` need of a program's key.  It is hashable (the
    caches' key) and says: its two template files (vertex, fragment), whose names a student's
    stages use (``dialect``, the name; ``dialect_entry``, the registry's entry for it,
    resolved once with the key), a student's own source for a stage (None: the built-in one),
    the ``#define``s of its prologue, the chunk an ``#include <name>`` means, and itself as
    JSON (responses show it)."""

    @property
    def templates(self) -> tuple[str, str]: ...

    @property
    def dialect(self) -> str: ...

    @property
    def dialect_entry(self) -> Dialect: ...

    @property
    def custom(self) -> bool: ...

    def custom_source(self, stage: Stage) -> str | None: ...

    def defines(self) -> list[Define]: ...

    def chunk_for(self, name: str, stage: Stage) -> str | None: ...

    def to_dict(self) -> dict: ...


# A slot's rule: the chunk file (without .glsl, under chunks/) for a key and stage, or None.
Rule = Callable[[Any, Stage], "str | None"]


class _Slotted:
    """``chunk_for`` by the class's slot table; an include that is no slot names its file."""

    slots: ClassVar[Mapping[str, Rule]] = {}

    def chunk_for(self, name: str, stage: Stage) -> str | None:
        """The chunk file (without .glsl) that ``#include <name>`` means here, or None."""
        rule = self.slots.get(name)
        return name if rule is None else rule(self, stage)


def _own(when: Callable[[Any], object], *names: str) -> dict[str, Rule]:
    """Slots that are their own chunk file, included when ``when(key)`` holds."""
    return {name: (lambda k, stage, name=name: name if when(k) else None) for name in names}


# The output transform's slots (FeatureKey's and SkyboxKey's: a key with ``output``,
# ``lighting_stage`` and ``image_based``).  ``lighting_return`` ends shade(): clamped
# (SCENE.md), the radiance itself where the fragment stage transforms it after the environment
# (Phong shading), or the transformed colour where lighting is per vertex (flat, Gouraud:
# SCENE.md clamps each vertex's colour; here that colour is the output's).  ``output_fragment``
# transforms a fragment's colour, or only clamps it after image-based lighting added to it.
OUTPUT_SLOTS: dict[str, Rule] = {
    "lighting_return": lambda k, stage: (
        "lighting_return_clamped" if not k.output
        else "pbr/lighting_return_hdr" if k.lighting_stage == "fragment" else "pbr/lighting_return_output"),
    "output_pars": lambda k, stage: f"pbr/output_{k.output}" if k.output else None,
    "srgb_encode": lambda k, stage: "pbr/srgb_encode" if k.output in ("srgb", "aces") else None,
    "output_fragment": lambda k, stage: (
        "pbr/output_fragment" if k.output and k.lighting_stage == "fragment"
        else "pbr/clamp_fragment" if k.image_based and not k.output else None),
}


def _lighting(slot_stage: Stage) -> Rule:
    """shade() in the stage that lights (``lighting_stage``), nothing in the other."""
    return lambda k, stage: ("lighting_unlit" if k.lighting == "unlit" else "lighting") if k.lighting_stage == slot_stage else None


def _distance_factor(k: FeatureKey) -> str | None:
    """f_a's code for the scene's positional lights: the general form where one has a falloff
    form, none where every f_a is 1, else the lecture's (clamped unless the conventions say)."""
    if not (k.point_lights or k.spot_lights):
        return None
    if k.falloff:
        return "pbr/attenuation_falloff"
    if not k.attenuates:
        return "attenuation_none"
    return "attenuation" if k.clamp_attenuation else "attenuation_unclamped"


def _environment_fragment(k: FeatureKey) -> str | None:
    if not k.environment:
        return None
    if k.image_based:
        return "pbr/environment_ibl"
    return "environment_mirror" if k.environment == "mirror" else "environment_glossy"


def _environment_mode_pars(k: FeatureKey) -> str | None:
    if k.image_based:
        return f"pbr/environment_{k.environment}_pars"
    return f"environment_{k.environment}_pars" if k.environment in ("prefiltered", "monte_carlo") else None


_MATERIAL_FAMILY = {"cel": "cel", "ggx": "ggx"}  # every other model: the classic material

# FeatureKey's slots.  A light kind's loop and uniforms only with a light of that kind; the
# conventions' variants (docs/conventions.md) where the key's bit asks for them.
SLOTS: dict[str, Rule] = {
    **OUTPUT_SLOTS,
    "lighting_vertex": _lighting("vertex"),
    "lighting_fragment": _lighting("fragment"),
    "shading_vertex": lambda k, stage: f"shading_{k.shading}_{stage}",
    "shading_fragment": lambda k, stage: f"shading_{k.shading}_{stage}",
    "view": lambda k, stage: f"view_{k.space}",
    "material_pars": lambda k, stage: f"material_pars_{_MATERIAL_FAMILY.get(k.lighting, 'phong')}",
    "reflection": lambda k, stage: f"reflection_{k.lighting}" + ("" if k.specular_gate else "_ungated"),
    "attenuation": lambda k, stage: _distance_factor(k),
    "light_point": lambda k, stage: (
        None if not k.point_lights
        else "light_point_attenuate_ambient" if k.attenuate_ambient and (k.attenuates or k.falloff) else "light_point"),
    "light_spot": lambda k, stage: (
        None if not k.spot_lights else "light_spot_attenuate_ambient" if k.attenuate_ambient else "light_spot"),
    **_own(lambda k: k.directional_lights, "light_directional", "light_directional_pars"),
    **_own(lambda k: k.point_lights, "light_point_pars"),
    **_own(lambda k: k.spot_lights, "light_spot_pars"),
    **_own(lambda k: k.falloff, "light_point_falloff_pars", "light_spot_falloff_pars"),
    **_own(lambda k: k.spot_soft_edge, "light_spot_soft_edge_pars", "light_spot_soft_edge"),
    **_own(lambda k: k.uv, "uv_pars_vertex", "uv_vertex", "uv_pars_fragment"),
    **_own(lambda k: k.normal_map == "tangent", "tangent_pars_vertex", "tangent_vertex"),
    "normal_map_pars": lambda k, stage: f"normal_map_{k.normal_map}_pars" if k.normal_map else None,
    "normal_map_fragment": lambda k, stage: f"normal_map_{k.normal_map}" if k.normal_map else None,
    **_own(lambda k: k.diffuse_map, "diffuse_map_pars", "diffuse_map_fragment"),
    **_own(lambda k: k.environment, "environment_pars"),
    "environment_fragment": lambda k, stage: _environment_fragment(k),
    "environment_mode_pars": lambda k, stage: _environment_mode_pars(k),
}


@dataclass(frozen=True)
class FeatureKey(_Slotted):
    shading: str
    lighting: str
    space: str
    directional_lights: int
    point_lights: int
    spot_lights: int
    # Whether some point or spot light of the lecture's form dims with distance: False when
    # each has f_a = 1 at all distances (a light with a falloff form: see ``falloff``).
    attenuates: bool
    # Cel shading only: the gradient enhancement, and the inverted-hull outline pass.
    cel_gradient: bool = False
    outline: bool = False
    # Surface detail: UVs (any texture), a diffuse map, a normal map ("tangent" also for
    # bump maps, "object", or ""), reflection of the environment ("mirror", glossy by a
    # "prefiltered" mip level or by "monte_carlo" sampling, or ""), and a skybox pass.
    uv: bool = False
    diffuse_map: bool = False
    normal_map: str = ""
    environment: str = ""
    skybox: bool = False
    # A student's own source for a stage (None: the built-in one).
    custom_vertex: str | None = None
    custom_fragment: str | None = None
    # Whose names a student's shader uses (docs/shader-interface.md); the built-in stage
    # beside it is that dialect's.  The name: the key's hash and JSON; ``dialect_entry`` is
    # the registry's Dialect for it, looked up once, when the key is made.
    dialect: str = DEFAULT_DIALECT.name
    # Conventions (docs/conventions.md), SCENE.md's unless the scene's ``conventions`` says
    # otherwise.  Each is set only where it changes what a pixel can be, so a scene that does
    # not use one composes no code for it: no highlight where N.L <= 0 (phong, blinn_phong;
    # the physically based models' N.L factor makes it zero either way), k_a I_a dimmed by
    # f_spot f_a (scenes with a spot or an attenuating point light), f_a's min(..., 1) (with
    # attenuation code), and the soft edge of a spot's inner_cutoff_deg.
    specular_gate: bool = True
    attenuate_ambient: bool = False
    clamp_attenuation: bool = True
    spot_soft_edge: bool = False
    # A point or spot light with a windowed (Filament) or decay (three.js) falloff: every
    # positional light's f_a is then the general form of chunks/pbr/attenuation_falloff.glsl.
    falloff: bool = False
    # The output transform (docs/scene.md, "Output"): "" for SCENE.md's linear, clamped output
    # (no code), else "none" (exposure only), "srgb" or "aces".  The lighting then stays
    # unclamped until the transform.
    output: str = ""
    # A student's light-count uniforms and the scene's counts, folded into the student's
    # stages as constants (server/shading/fold.py: a loop to a constant bound runs 3× faster
    # on llvmpipe).  Part of the key, as the source it compiles; left out of to_dict(), whose
    # names are pinned for clients (the counts are there already).
    folded: Constants = ()

    templates = ("mesh.vert", "mesh.frag")
    slots = SLOTS

    def __post_init__(self) -> None:
        # Not a field: equality, the hash and to_dict() see the name only.
        object.__setattr__(self, "dialect_entry", dialect(self.dialect))

    @classmethod
    def of(cls, scene: Scene) -> "FeatureKey":
        # Unlit scenes draw no light: none is declared, uploaded or looped over.
        lights = [] if scene.lighting == "unlit" else scene.lights
        m, env = scene.material, scene.environment
        positional = [l for l in lights if isinstance(l, (PointLight, SpotLight))]
        spots = [l for l in lights if isinstance(l, SpotLight)]
        conv = conventions_of(scene)
        formed = [l for l in positional if l.falloff is not None and l.falloff.form != "lecture"]
        attenuates = any(not _constant_one(l.attenuation, conv.clamp_attenuation) for l in positional if l not in formed)
        distance_dimmed = attenuates or bool(formed)
        return cls(
            shading=scene.shading,
            lighting=scene.lighting,
            space=scene.space,
            directional_lights=sum(isinstance(l, DirectionalLight) for l in lights),
            point_lights=sum(isinstance(l, PointLight) for l in lights),
            spot_lights=sum(isinstance(l, SpotLight) for l in lights),
            attenuates=attenuates,
            cel_gradient=scene.lighting == "cel" and scene.cel is not None and scene.cel.gradient,
            outline=scene.lighting == "cel" and scene.cel is not None and scene.cel.outline is not None,
            uv=bool(m.diffuse_map or m.normal_map or m.bump_map),
            diffuse_map=m.diffuse_map is not None,
            normal_map=m.normal_map.space if m.normal_map else ("tangent" if m.bump_map else ""),
            environment=_environment_mode(scene),
            skybox=env is not None and env.skybox,
            custom_vertex=scene.shader.vertex if scene.shader else None,
            custom_fragment=scene.shader.fragment if scene.shader else None,
            dialect=scene.shader.dialect if scene.shader else DEFAULT_DIALECT.name,
            specular_gate=conv.specular_gate or scene.lighting not in ("phong", "blinn_phong"),
            attenuate_ambient=conv.attenuate_ambient and bool(spots or (positional and distance_dimmed)),
            clamp_attenuation=conv.clamp_attenuation or not attenuates,
            spot_soft_edge=any(l.inner_cutoff_deg is not None for l in spots),
            falloff=bool(formed),
            output=_output_mode(scene),
            folded=constants_of(scene),
        )

    def to_dict(self) -> dict:
        d = asdict(self)
        del d["folded"]
        for stage in ("custom_vertex", "custom_fragment"):  # a digest, not the whole source
            if d[stage] is not None:
                d[stage] = "sha256:" + hashlib.sha256(d[stage].encode()).hexdigest()
        return d

    @property
    def custom(self) -> bool:
        return self.custom_vertex is not None or self.custom_fragment is not None

    def custom_source(self, stage: Stage) -> str | None:
        return self.custom_vertex if stage == "vertex" else self.custom_fragment

    @property
    def lighting_stage(self) -> Stage:
        """Phong shading lights each fragment; flat and Gouraud light vertices."""
        return "fragment" if self.shading == "phong" else "vertex"

    def defines(self) -> list[Define]:
        """Only what a chunk reads: the light arrays' sizes and the cel gradient's #ifdef
        (tests/unit/test_slots.py holds every define to being read by some GLSL file)."""
        out: list[Define] = [("CEL_GRADIENT", None)] if self.cel_gradient else []
        for name, count in (
            ("NUM_DIRECTIONAL_LIGHTS", self.directional_lights),
            ("NUM_POINT_LIGHTS", self.point_lights),
            ("NUM_SPOT_LIGHTS", self.spot_lights),
        ):
            if count:
                out.append((name, str(count)))
        return out

    @property
    def image_based(self) -> bool:
        """GGX lit by its environment (docs/models.md, "Image-based lighting")."""
        return self.environment.startswith("ibl_")


def _constant_one(a: Attenuation, clamped: bool) -> bool:
    """f_a = 1 at every distance: c2 = c3 = 0 and c1 ≤ 1 with SCENE.md's min(…, 1), c1 = 1
    exactly without it."""
    return a.is_identity if clamped else (a.constant == 1.0 and a.linear == 0.0 and a.quadratic == 0.0)


def _environment_mode(scene: Scene) -> str:
    env = scene.environment
    if env is None or env.reflect is None:
        return ""
    if scene.lighting == "ggx":
        # Image-based lighting: the split sum ("prefiltered"), or Monte Carlo over the BRDF.
        return "ibl_split_sum" if scene.quality.environment == "prefiltered" else "ibl_monte_carlo"
    if env.reflect.roughness == 0.0:
        return "mirror"  # a mirror needs no lobe, whatever the quality block says
    return scene.quality.environment


def _output_mode(scene: Scene, surface: bool = True) -> str:
    """"" for SCENE.md's output, else the transform.  An unlit surface's colour is a display
    colour already (a baked map holds the output it was baked with): no transform."""
    out = scene.output
    if out is None or (surface and scene.lighting == "unlit") or (out.exposure == 0.0 and out.transform == "none"):
        return ""
    return out.transform


class FixedProgram(_Slotted):
    """A program with no features: its templates, no defines, every include as named (unless
    a subclass's ``slots`` say otherwise), no student stage."""

    templates: tuple[str, str] = ("", "")
    name = ""
    dialect = DEFAULT_DIALECT.name
    dialect_entry = DEFAULT_DIALECT
    custom = False

    def custom_source(self, stage: Stage) -> str | None:
        return None

    def to_dict(self) -> dict:
        return {"program": self.name}

    def defines(self) -> list[Define]:
        return []


@dataclass(frozen=True)
class OutlineKey(FixedProgram):
    """The cel outline's own small program (shaders/outline.*)."""

    templates = ("outline.vert", "outline.frag")
    name = "outline"


@dataclass(frozen=True)
class CoverageKey(FixedProgram):
    """The coverage pass's program (shaders/coverage.*): alpha 1 where the depth test says a
    fragment was drawn, after a student's fragment stage (server/gpu/passes.py)."""

    templates = ("coverage.vert", "coverage.frag")
    name = "coverage"


@dataclass(frozen=True)
class SkyboxKey(FixedProgram):
    """The skybox's own program (shaders/skybox.*); the sky is a radiance like the surface's,
    so it goes through the scene's output transform too (``output`` as in FeatureKey, in the
    fragment stage, with no image-based lighting to clamp after)."""

    templates = ("skybox.vert", "skybox.frag")
    name = "skybox"
    slots = OUTPUT_SLOTS
    lighting_stage = "fragment"
    image_based = False
    output: str = ""

    def to_dict(self) -> dict:
        return {"program": self.name, "output": self.output}


def skybox_key(scene: Scene) -> SkyboxKey:
    """The skybox's program for a scene: its output transform, unlit scenes' too (the sky of a
    baked scene is drawn live)."""
    return SkyboxKey(output=_output_mode(scene, surface=False))


@dataclass(frozen=True)
class PrefilterKey(FixedProgram):
    """Image-based lighting's prefilter, which renders a cubemap's glossy levels
    (shaders/ibl_prefilter.*; server/gpu/ibl.py)."""

    templates = ("ibl_prefilter.vert", "ibl_prefilter.frag")
    name = "ibl_prefilter"


@dataclass(frozen=True)
class BakeKey(FeatureKey):
    """A scene's program with its vertex stage in UV space (server/gpu/bake.py)."""

    def chunk_for(self, name: str, stage: Stage) -> str | None:
        if name == "shading_vertex":
            return "shading_bake_vertex"
        return super().chunk_for(name, stage)


def bake_key(scene: Scene) -> BakeKey:
    """Per fragment whatever the scene's shading, with UVs; the outline and skybox are
    passes of the view, not of the surface, and stay out."""
    base = FeatureKey.of(scene)
    values = {f.name: getattr(base, f.name) for f in fields(base)}
    return BakeKey(**values | {"shading": "phong", "uv": True, "outline": False, "skybox": False})


# The chunk functions the GLSL unit-test harness runs (server/gpu/harness.py).
HARNESS_FUNCTIONS = ("reflect", "distance_factor", "spot", "numerics")


@dataclass(frozen=True)
class HarnessKey(FeatureKey):
    """A FeatureKey whose templates are the harness's; ``function`` picks what is tested."""

    function: str = "reflect"
    templates = ("harness.vert", "harness.frag")

    def defines(self) -> list[Define]:
        return super().defines() + [(f"HARNESS_{self.function.upper()}", None)]


def harness_key(lighting: str, function: str) -> HarnessKey:
    return HarnessKey(
        shading="phong", lighting=lighting, space="eye",
        directional_lights=0, point_lights=0, spot_lights=1, attenuates=True, function=function,
    )
