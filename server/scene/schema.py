"""The scene contract (``shared/design/SCENE.md``, version 1) as pydantic v2 models.

Every model forbids unknown fields and rejects NaN and ±Infinity.  The checks that
involve two fields (eye == target, near >= far, ...) are field validators on the later
field, so that the error's ``loc`` names the field a student has to change.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Literal, Union

from pydantic import (
    AfterValidator,
    AllowInfNan,
    BeforeValidator,
    Discriminator,
    Tag,
    Strict as StrictMode,
    BaseModel,
    ConfigDict,
    Field,
    TypeAdapter,
    ValidationError,
    ValidationInfo,
    WrapValidator,
    field_validator,
    model_validator,
)

from server.scene.presets import MATERIAL_PRESETS

# Strict numbers: JSON true/false and "1.5" are not numbers here.  Every number is within
# ±1e9: the GPU computes in float32, where d² and sums of lights must stay far below its
# largest value, 3.4e38 (docs/numerics.md).
MAX_MAGNITUDE = 1e9


def _within_magnitude(v: float) -> float:
    if abs(v) > MAX_MAGNITUDE:
        raise ValueError(f"{v:g} is beyond ±{MAX_MAGNITUDE:g}, the largest magnitude a scene may hold (float32 on the GPU)")
    return v


# A validator, not Field(ge, le): the fields' own bounds (le=90, ...) must still apply.
FiniteFloat = Annotated[float, AllowInfNan(False), StrictMode(), AfterValidator(_within_magnitude)]
NonNegative = Annotated[FiniteFloat, Field(ge=0)]
Int = Annotated[int, StrictMode()]


def _numbers_of(*values: int):
    """One of these numbers.  Python's False == 0 and True == 1: a bare Literal of numbers
    would take JSON false as 0."""

    def not_a_bool(v: object) -> object:
        if isinstance(v, bool):
            raise ValueError(f"{str(v).lower()} is not a number; one of {', '.join(map(str, values))}")
        return v

    return Annotated[Literal[values], BeforeValidator(not_a_bool)]


Samples = _numbers_of(0, 2, 4, 8)
Bits = _numbers_of(8, 16)
Unit = Annotated[FiniteFloat, Field(ge=0, le=1)]
Vec3 = tuple[FiniteFloat, FiniteFloat, FiniteFloat]
# Linear RGB; components may exceed 1 (a bright light) but never go below 0.
Color = tuple[NonNegative, NonNegative, NonNegative]


class Strict(BaseModel):
    # validate_default: a check that compares two fields (eye vs target, near vs far)
    # must also run when one of them is left at its default.
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True, validate_default=True)


def _length(v: Vec3) -> float:
    return math.sqrt(sum(c * c for c in v))


def _nonzero_direction(v: Vec3) -> Vec3:
    if _length(v) == 0.0:
        raise ValueError("must not be the zero vector: a direction needs a length")
    return v


# --- mesh -----------------------------------------------------------------------


class SphereMesh(Strict):
    primitive: Literal["sphere"] = "sphere"
    subdivisions: Int = Field(5, ge=0, le=7, description="icosphere subdivision level")

    @property
    def face_count(self) -> int:
        return 20 * 4**self.subdivisions


class CubeMesh(Strict):
    primitive: Literal["cube"]

    @property
    def face_count(self) -> int:
        return 12


class PlaneMesh(Strict):
    primitive: Literal["plane"]
    # Extension: a grid, so that Gouraud shading under a point light has vertices to use.
    segments: Int = Field(16, ge=1, le=512, description="grid cells along each side")

    @property
    def face_count(self) -> int:
        return 2 * self.segments**2


class TorusMesh(Strict):
    primitive: Literal["torus"]
    # Extension: the default torus fits in the unit sphere like the other primitives.
    major_radius: FiniteFloat = Field(0.7, gt=0, le=100)
    minor_radius: FiniteFloat = Field(0.3, gt=0, le=100)
    major_sections: Int = Field(64, ge=3, le=1024)
    minor_sections: Int = Field(32, ge=3, le=1024)

    @property
    def face_count(self) -> int:
        return 2 * self.major_sections * self.minor_sections


AssetId = Annotated[
    str,
    Field(
        pattern=r"^(sha256:[0-9a-f]{64}|builtin:[a-z0-9-]{1,32})$",
        description="an id from POST /v1/assets, or builtin:NAME",
        examples=["builtin:teapot", "builtin:checker"],
    ),
]


class AssetMesh(Strict):
    """An uploaded mesh, or builtin:teapot."""

    asset: AssetId

    @property
    def face_count(self) -> int:
        return 0  # checked against the limit when it was uploaded


def _mesh_tag(value) -> str | None:
    if isinstance(value, dict):
        return "asset" if "asset" in value else value.get("primitive", "sphere")
    return "asset" if isinstance(value, AssetMesh) else getattr(value, "primitive", None)


Mesh = Annotated[
    Union[
        Annotated[SphereMesh, Tag("sphere")],
        Annotated[CubeMesh, Tag("cube")],
        Annotated[PlaneMesh, Tag("plane")],
        Annotated[TorusMesh, Tag("torus")],
        Annotated[AssetMesh, Tag("asset")],
    ],
    Discriminator(_mesh_tag),
]


# --- model, camera --------------------------------------------------------------


# Below it, squared lengths of float32 positions fall out of float32's normal range.
MIN_SCALE = 1e-9


class Model(Strict):
    translate: Vec3 = (0.0, 0.0, 0.0)
    rotate_deg: Vec3 = Field((0.0, 0.0, 0.0), description="[rx, ry, rz]; M = T·Rz·Ry·Rx·S")
    scale: Vec3 = (1.0, 1.0, 1.0)

    @field_validator("scale")
    @classmethod
    def _invertible(cls, v: Vec3) -> Vec3:
        if any(c == 0.0 for c in v):
            raise ValueError("no scale component may be 0: the model matrix would be singular")
        if any(abs(c) < MIN_SCALE for c in v):
            raise ValueError(f"a scale component's magnitude must be at least {MIN_SCALE:g}: float32 positions lose their length below it")
        return v


class Camera(Strict):
    eye: Vec3 = (0.0, 0.0, 3.0)
    target: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    # Below 0.001° the projection's 1/tan(fov/2) leaves float64 (docs/scene.md).
    fov_y_deg: FiniteFloat = Field(45.0, ge=0.001, lt=180)
    near: FiniteFloat = Field(0.1, gt=0)
    far: FiniteFloat = 100.0

    @field_validator("target")
    @classmethod
    def _target_differs_from_eye(cls, v: Vec3, info: ValidationInfo) -> Vec3:
        eye = info.data.get("eye")
        if eye is not None and tuple(eye) == tuple(v):
            raise ValueError("target must differ from eye: the view direction would be undefined")
        return v

    @field_validator("up")
    @classmethod
    def _up_not_parallel(cls, v: Vec3, info: ValidationInfo) -> Vec3:
        _nonzero_direction(v)
        eye, target = info.data.get("eye"), info.data.get("target")
        if eye is not None and target is not None:
            f = [t - e for t, e in zip(target, eye)]
            cross = (f[1] * v[2] - f[2] * v[1], f[2] * v[0] - f[0] * v[2], f[0] * v[1] - f[1] * v[0])
            # Relative test: parallel up leaves no sideways axis for the camera.
            if _length(cross) <= 1e-9 * _length(f) * _length(v):
                raise ValueError("up must not be parallel to the view direction (eye -> target)")
        return v

    @field_validator("far")
    @classmethod
    def _far_beyond_near(cls, v: float, info: ValidationInfo) -> float:
        near = info.data.get("near")
        if near is not None and not v > near:
            raise ValueError(f"far must be greater than near ({near})")
        return v


# --- material ------------------------------------------------------------------


class NormalMap(Strict):
    texture: AssetId
    space: Literal["tangent", "object"] = "tangent"
    strength: FiniteFloat = Field(1.0, ge=0, le=10, description="scales the map's tilt (tangent) or blends it in (object)")


class BumpMap(Strict):
    texture: AssetId
    strength: FiniteFloat = Field(4.0, ge=0, le=256, description="height of a black-to-white step, in texels")


class Material(Strict):
    """k_a, k_d, k_s and the shininess n; or a preset, optionally with overrides."""

    preset: str | None = Field(None, description="a name from GET /v1/materials")
    ambient: Color = (0.0, 0.0, 0.0)
    diffuse: Color = (0.5, 0.2, 0.7)
    specular: Color = (0.7, 0.7, 0.7)
    shininess: NonNegative = 200.0
    # For lighting "ggx" (Filament's parametrisation); other models ignore them.
    roughness: Unit = Field(0.5, description="perceptual roughness; alpha = roughness², floored at 0.045")
    metallic: Unit = 0.0
    reflectance: Unit = Field(0.5, description="dielectric f0 = 0.16 · reflectance²")
    f0: tuple[Unit, Unit, Unit] | None = Field(None, description="explicit f0, overriding metallic/reflectance")
    # Surface detail (per-fragment shading only).
    diffuse_map: AssetId | None = Field(None, description="an image whose texels multiply k_d")
    normal_map: NormalMap | None = None
    bump_map: BumpMap | None = Field(None, description="a height map, converted to a normal map once")

    @model_validator(mode="after")
    def _one_normal_source(self) -> "Material":
        if self.normal_map is not None and self.bump_map is not None:
            raise ValueError("give normal_map or bump_map, not both")
        return self

    @field_validator("preset")
    @classmethod
    def _known_preset(cls, v: str | None) -> str | None:
        if v is not None and v not in MATERIAL_PRESETS:
            raise ValueError(f"unknown preset {v!r}; known: {', '.join(sorted(MATERIAL_PRESETS))}")
        return v


# --- lights --------------------------------------------------------------------


class Attenuation(Strict):
    """f_a = min(1 / (c1 + c2·d + c3·d²), 1)."""

    constant: NonNegative = 1.0
    linear: NonNegative = 0.0
    quadratic: NonNegative = 0.0

    @model_validator(mode="after")
    def _not_all_zero(self) -> "Attenuation":
        if self.constant == 0 and self.linear == 0 and self.quadratic == 0:
            raise ValueError("c1 = c2 = c3 = 0 divides by zero: give at least one a positive value")
        return self

    @property
    def is_identity(self) -> bool:
        """True when f_a is 1 at every distance, so the shader needs no attenuation code."""
        return self.constant <= 1.0 and self.linear == 0.0 and self.quadratic == 0.0 and self.constant > 0.0


class LectureFalloff(Strict):
    """The lecture's f_a = min(1 / (c1 + c2·d + c3·d²), 1), with the light's ``attenuation``."""

    form: Literal["lecture"]


class WindowedFalloff(Strict):
    """Filament's punctual lights: f = clamp(1 − (d/r)⁴, 0, 1)² / max(d², 10⁻⁴), zero from d = r on."""

    form: Literal["windowed"]
    range: FiniteFloat = Field(gt=0, description="r: the distance at which the light's influence ends")


# d^decay of the largest distance a scene can hold (positions within ±1e9: d < 3.5e9) stays
# below float32's largest value (3.4e38) for decay ≤ 4.
MAX_DECAY = 4.0


class DecayFalloff(Strict):
    """three.js's lights: f = 1 / max(d^decay, 0.01), times clamp(1 − (d/distance)⁴, 0, 1)²
    when distance > 0."""

    form: Literal["decay"]
    distance: NonNegative = Field(0.0, description="the cutoff distance; 0: none (three.js's PointLight.distance)")
    decay: FiniteFloat = Field(2.0, ge=0, le=MAX_DECAY, description="the exponent of d (2: the inverse square)")


Falloff = Annotated[Union[LectureFalloff, WindowedFalloff, DecayFalloff], Field(discriminator="form")]


def _falloff_or_attenuation(v, info: ValidationInfo):
    """A windowed or decay falloff has its own constants: the lecture's attenuation beside it
    would be a second falloff."""
    constants = info.data.get("attenuation")
    if v is not None and v.form != "lecture" and constants is not None and constants != Attenuation():
        raise ValueError(f'a "{v.form}" falloff replaces attenuation (the lecture\'s c1 + c2·d + c3·d²): give one of them')
    return v


class LightBase(Strict):
    ambient: Color = (0.0, 0.0, 0.0)
    diffuse: Color = (1.0, 1.0, 1.0)
    specular: Color = (1.0, 1.0, 1.0)


class DirectionalLight(LightBase):
    type: Literal["directional"]
    direction: Vec3 = Field((-1.0, -1.0, -1.0), description="the direction the light travels")

    _check_direction = field_validator("direction")(_nonzero_direction)


class PointLight(LightBase):
    type: Literal["point"]
    position: Vec3 = (100.0, 100.0, 100.0)
    attenuation: Attenuation = Attenuation()
    falloff: Falloff | None = Field(None, description="how the light dims with distance; the lecture's form by default")

    _check_falloff = field_validator("falloff")(_falloff_or_attenuation)


class SpotLight(LightBase):
    type: Literal["spot"]
    position: Vec3 = (0.0, 0.0, 5.0)
    direction: Vec3 = Field((0.0, 0.0, -1.0), description="the cone axis D")
    cutoff_deg: FiniteFloat = Field(30.0, gt=0, le=90, description="the cone's half-angle")
    exponent: NonNegative = 1.0
    # Extension (LearnOpenGL's soft edge): f_spot is also multiplied by
    # clamp((cos θ − cos cutoff) / (cos inner − cos cutoff), 0, 1).
    inner_cutoff_deg: FiniteFloat | None = Field(
        None, ge=0, lt=90, description="a soft edge from this half-angle out to cutoff_deg (LearnOpenGL's cutOff)"
    )
    attenuation: Attenuation = Attenuation()
    falloff: Falloff | None = Field(None, description="how the light dims with distance; the lecture's form by default")

    _check_direction = field_validator("direction")(_nonzero_direction)
    _check_falloff = field_validator("falloff")(_falloff_or_attenuation)

    @field_validator("inner_cutoff_deg")
    @classmethod
    def _inner_inside_cutoff(cls, v: float | None, info: ValidationInfo) -> float | None:
        cutoff = info.data.get("cutoff_deg")
        if v is not None and cutoff is not None and not v < cutoff:
            raise ValueError(f"inner_cutoff_deg must be less than cutoff_deg ({cutoff:g}): the soft edge runs from inner out to cutoff")
        return v


Light = Annotated[Union[DirectionalLight, PointLight, SpotLight], Field(discriminator="type")]


# --- cel shading ---------------------------------------------------------------

# The lecture's colour table: the bytes 0x44, 0x88, 0xCC, 0xFF of red.
LECTURE_TOON_TABLE = ((68 / 255, 0.0, 0.0), (136 / 255, 0.0, 0.0), (204 / 255, 0.0, 0.0), (1.0, 0.0, 0.0))


class Outline(Strict):
    """Border detection by an inverted hull: back faces pushed out by width_px pixels."""

    width_px: FiniteFloat = Field(2.0, gt=0, le=64)
    color: Color = (0.0, 0.0, 0.0)


class Cel(Strict):
    """Quantised lighting: pow(max(N·L, 0), exponent) indexes a colour table (nearest)."""

    table: list[Color] | None = Field(None, min_length=1, max_length=256)
    bands: Int | None = Field(None, ge=1, le=256, description="a table of k_d · (i + 1) / bands (k_d · i / bands with quantize floor)")
    quantize: Literal["ceil", "floor"] = Field(
        "ceil", description="bands' values: ceil, k_d · (i + 1) / bands (the brightest band is k_d); floor, "
                            "k_d · i / bands, the GLSL Cookbook's toon shader floor(x · bands) / bands (the first band black)")
    exponent: NonNegative = 5.0
    gradient: bool = Field(True, description="multiply by tc · 0.8 + 0.2, the lecture's enhancement")
    outline: Outline | None = None

    @model_validator(mode="after")
    def _table_or_bands(self) -> "Cel":
        if self.table is not None and self.bands is not None:
            raise ValueError("give either table or bands, not both")
        if self.quantize != "ceil" and self.bands is None:
            raise ValueError(f'quantize "{self.quantize}" sets the values of bands: give bands (a table gives its own colours)')
        return self


# --- environment ----------------------------------------------------------------


class Reflect(Strict):
    """Reflection of the environment: mix(lit, tint ⊙ env_r(reflect(−V, N)), strength), where
    env_r is the environment seen through a glossy lobe of the given roughness (0: a mirror).
    With lighting "ggx" it is image-based lighting instead: the environment, times tint and
    strength, lights the surface through GGX's own roughness and Fresnel (docs/models.md);
    roughness must then be left at 0."""

    tint: Color = (1.0, 1.0, 1.0)
    strength: Unit = 1.0
    roughness: Unit = Field(
        0.0, description="0 is a mirror; above it, a Phong lobe of exponent 2/r⁴ − 2 around the mirror direction"
    )


class Environment(Strict):
    cubemap: AssetId
    skybox: bool = True
    reflect: Reflect | None = None


# --- student shaders -----------------------------------------------------------

MAX_SHADER_BYTES = 64 * 1024
_INCLUDE_LINE = re.compile(r"^[ \t]*#[ \t]*include\b", re.MULTILINE)


def _student_source(v: str | None, info: ValidationInfo) -> str | None:
    if v is None:
        return v
    if len(v.encode()) > MAX_SHADER_BYTES:
        raise ValueError(f"the {info.field_name} shader is {len(v.encode())} bytes, over the limit of {MAX_SHADER_BYTES}")
    m = _INCLUDE_LINE.search(v)
    if m:
        line = v.count("\n", 0, m.start()) + 1
        raise ValueError(f"line {line}: #include is not available; paste the code in (docs/shader-interface.md)")
    if "\x00" in v:
        raise ValueError("the source contains a NUL character")
    return v


# Whose names a student's shader may use; each has its module in server/shading/dialects/,
# whose registry checks it names these, in this order.  A shader that names none uses ours.
DIALECTS = ("shadeplay", "learnopengl", "glsl_cookbook", "webgl", "threejs")
DEFAULT_DIALECT = DIALECTS[0]
MAX_CUSTOM_UNIFORMS = 64
# A uniform's name as a program lists it: a GLSL identifier, with array indices and struct
# fields (``lights[0].position``).
_UNIFORM_NAME = r"^[A-Za-z_][A-Za-z0-9_]{0,63}(\[[0-9]{1,3}\])?(\.[A-Za-z_][A-Za-z0-9_]{0,63}(\[[0-9]{1,3}\])?)*$"
UniformName = Annotated[str, Field(pattern=_UNIFORM_NAME, max_length=200)]
UNIFORM_SHAPES = "a number, a vector of 2 to 4 numbers, or a matrix of 2 to 4 rows of 2 to 4 numbers each (all rows the same length)"
_FINITE = TypeAdapter(FiniteFloat)


def _uniform_number(v: object, where: str) -> float:
    try:
        return _FINITE.validate_python(v)
    except ValidationError as exc:
        msg = exc.errors(include_url=False)[0]["msg"].removeprefix("Value error, ")
        raise ValueError(f"{where}{msg}") from None


def _uniform_value(v: object, handler) -> object:
    """The shape checked here, in words: pydantic's union would answer with its members'
    internal names, and let a ragged matrix through to the renderer (once a 502)."""
    if not isinstance(v, list):
        kind = {bool: "true or false", str: "a string", dict: "an object", type(None): "null"}.get(type(v))
        if kind:
            raise ValueError(f"{kind} is not a uniform value: give {UNIFORM_SHAPES}")
        _uniform_number(v, "")
    elif not 2 <= len(v) <= 4:
        raise ValueError(f"a list of {len(v)} is neither a vector nor a matrix: give {UNIFORM_SHAPES}")
    elif all(not isinstance(x, list) for x in v):
        for i, x in enumerate(v):
            _uniform_number(x, f"entry {i}: ")
    elif all(isinstance(x, list) for x in v):
        for i, row in enumerate(v):
            if not 2 <= len(row) <= 4:
                raise ValueError(f"row {i} has {len(row)} number{'s' * (len(row) != 1)}: give {UNIFORM_SHAPES}")
            if len(row) != len(v[0]):
                raise ValueError(f"row {i} has {len(row)} numbers and row 0 has {len(v[0])}: a matrix's rows are all the same length")
            for j, x in enumerate(row):
                _uniform_number(x, f"row {i}, column {j}: ")
    else:
        raise ValueError(f"numbers and lists mixed: give {UNIFORM_SHAPES}")
    return handler(v)


# A number, a vector (2–4) or a matrix (2×2 to 4×4, given as rows, as numpy writes it).
UniformValue = Annotated[
    Union[
        FiniteFloat,
        Annotated[list[FiniteFloat], Field(min_length=2, max_length=4)],
        Annotated[list[Annotated[list[FiniteFloat], Field(min_length=2, max_length=4)]], Field(min_length=2, max_length=4)],
    ],
    WrapValidator(_uniform_value),
]


class Shader(Strict):
    """A student's GLSL for either stage; the built-in one runs for the other.  The
    interface is docs/shader-interface.md: the names a ``dialect``'s tutorials use are
    declared and filled from the scene."""

    vertex: str | None = None
    fragment: str | None = None
    dialect: Literal[DIALECTS] = Field(
        DEFAULT_DIALECT, description="whose names the shader uses: ours, or a tutorial family's"
    )
    uniforms: dict[UniformName, UniformValue] | None = Field(
        None, max_length=MAX_CUSTOM_UNIFORMS,
        description="your own uniforms by name (number, vector, or matrix as rows), written after the interface's",
    )

    _check = field_validator("vertex", "fragment")(_student_source)

    @model_validator(mode="after")
    def _at_least_one(self) -> "Shader":
        if self.vertex is None and self.fragment is None:
            raise ValueError("give a vertex or a fragment shader (or both)")
        if self.fragment is None and self.dialect != DEFAULT_DIALECT:
            # The built-in fragment stage reads shadeplay's names, not the dialect's.
            raise ValueError(
                f'dialect "{self.dialect}" needs your fragment shader too: the built-in fragment stage '
                'reads shadeplay\'s names (use dialect "shadeplay" for a vertex stage alone)'
            )
        return self


# --- conventions ------------------------------------------------------------------


class Conventions(Strict):
    """Where tutorials and SCENE.md's lighting equation part ways; the defaults are SCENE.md's
    (docs/shader-interface.md, "Conventions")."""

    specular_gate: bool = Field(True, description="no highlight where N·L ≤ 0 (LearnOpenGL has none)")
    attenuate_ambient: bool = Field(
        False, description="ambient is dimmed by f_spot · f_a as well (LearnOpenGL's point and spot lights)"
    )
    clamp_attenuation: bool = Field(True, description="f_a = min(1 / (c1 + c2·d + c3·d²), 1); false drops the min")


# SCENE.md's conventions: what a scene without a ``conventions`` block gets.
DEFAULT_CONVENTIONS = Conventions()


def conventions_of(scene: "Scene") -> Conventions:
    """The scene's conventions, SCENE.md's where it gives none."""
    return DEFAULT_CONVENTIONS if scene.conventions is None else scene.conventions


# --- quality knobs ---------------------------------------------------------------


class Quality(Strict):
    """What a render spends to be accurate (docs/tradeoff.md).  MSAA (`msaa`), shading
    frequency (`shading`) and tessellation (`mesh.subdivisions`, ...) have their own fields."""

    supersample: Int = Field(1, ge=1, le=4, description="render at s× width and height, then average s×s blocks")
    precision: Literal["rgba8", "rgba16f", "rgba32f"] = Field("rgba8", description="the render target's format")
    png_bits: Bits = Field(8, description="bits per channel of the PNG; 16 needs a float target")
    depth: Literal["unorm24", "reversed_float"] = Field(
        "unorm24", description="the depth buffer: 24-bit fixed point, or 32-bit float with reversed Z"
    )
    environment: Literal["prefiltered", "monte_carlo"] = Field(
        "prefiltered", description="glossy reflection: a mipmap level of the cubemap, or importance sampling its lobe"
    )
    environment_samples: Int = Field(64, ge=1, le=1024, description="samples per fragment for monte_carlo")

    @field_validator("png_bits")
    @classmethod
    def _sixteen_bits_need_float(cls, v: int, info: ValidationInfo) -> int:
        if v == 16 and info.data.get("precision") == "rgba8":
            raise ValueError('png_bits 16 needs precision "rgba16f" or "rgba32f": an rgba8 target holds 8 bits')
        return v


# --- output --------------------------------------------------------------------

# The transforms a pixel's radiance can go through before it is clamped and written.
OUTPUT_TRANSFORMS = ("none", "srgb", "aces")


class Output(Strict):
    """What happens to a pixel's radiance L before it is written (docs/scene.md, "Output"):
    c = transform(2^exposure · L), clamped to [0, 1].  Left out (or at its defaults) the
    output is SCENE.md's: linear, clamped, no curve."""

    exposure: FiniteFloat = Field(0.0, ge=-20, le=20, description="stops: the radiance is multiplied by 2^exposure")
    transform: Literal[OUTPUT_TRANSFORMS] = Field(
        "none",
        description='"none": linear; "srgb": the sRGB encoding (IEC 61966-2-1); "aces": Narkowicz\'s ACES filmic '
        "fit (2016), then the sRGB encoding",
    )


# --- the scene -----------------------------------------------------------------

CLASSIC_MODELS = ("lambert", "phong", "blinn_phong")
# Models with physical units: point and spot lights fall off with the inverse square.
PHYSICAL_MODELS = ("normalized_phong", "normalized_blinn_phong", "ggx")
# Their default attenuation model: c = (0, 0, 1), f_a = min(1/d², 1) (docs/models.md,
# "Radiometry and units"; SCENE.md's default c = (1, 0, 0) stays the other models').
INVERSE_SQUARE = Attenuation(constant=0.0, linear=0.0, quadratic=1.0)


def default_attenuation(lighting: str, light: "Light") -> Attenuation | None:
    """The attenuation a light gets in place of the schema's default, or None: with a
    physically based model a point or spot light's colour is a radiant intensity, so one that
    sets neither ``attenuation`` nor a falloff form (the lecture's form is none) falls off as
    1/d².  parse.py applies it (``resolve_lights``)."""
    positional = isinstance(light, (PointLight, SpotLight))
    lecture = positional and (light.falloff is None or light.falloff.form == "lecture")
    if lighting in PHYSICAL_MODELS and lecture and "attenuation" not in light.model_fields_set:
        return INVERSE_SQUARE
    return None


# A supersampled target may hold this many times the configured pixel limit.
SUPERSAMPLE_PIXEL_FACTOR = 4


def _default_lights() -> list:
    return [PointLight(type="point", position=(100.0, 100.0, 100.0))]


class Scene(Strict):
    mesh: Mesh = Field(default_factory=SphereMesh)
    model: Model = Model()
    camera: Camera = Camera()
    material: Material = Material()
    lights: list[Light] = Field(default_factory=_default_lights, max_length=8)
    shading: Literal["flat", "gouraud", "phong"] = "phong"
    # "unlit": the colour is k_d times the diffuse map, no lights (a baked map: /v1/bake).
    lighting: Literal[
        "lambert", "phong", "blinn_phong", "cel", "normalized_phong", "normalized_blinn_phong", "ggx", "unlit"
    ] = "blinn_phong"
    space: Literal["eye", "world"] = "eye"
    width: Int = Field(512, ge=1)
    height: Int = Field(512, ge=1)
    msaa: Samples = 4
    background: Color = (0.1, 0.1, 0.1)
    cel: Cel | None = Field(None, description='settings of lighting "cel" (defaults: the lecture\'s)')
    environment: Environment | None = None
    shader: Shader | None = Field(None, description="student GLSL replacing a built-in stage")
    conventions: Conventions | None = Field(None, description="SCENE.md's lighting equation, or a tutorial's variant of it")
    quality: Quality = Quality()
    output: Output | None = Field(None, description="exposure and a display transform (default: SCENE.md's linear output)")

    # The configured limits come in through the validation context (server.scene.parse).
    @field_validator("width", "height")
    @classmethod
    def _size_within_limits(cls, v: int, info: ValidationInfo) -> int:
        limits = (info.context or {}).get("limits")
        if limits is not None:
            limit = limits.max_width if info.field_name == "width" else limits.max_height
            if v > limit:
                raise ValueError(f"{info.field_name} {v} is over the limit of {limit} pixels")
        return v

    @field_validator("height")
    @classmethod
    def _pixels_within_limit(cls, v: int, info: ValidationInfo) -> int:
        limits = (info.context or {}).get("limits")
        width = info.data.get("width")
        if limits is not None and width is not None and width * v > limits.max_pixels:
            raise ValueError(f"width × height = {width * v} pixels is over the limit of {limits.max_pixels}")
        return v

    @field_validator("mesh")
    @classmethod
    def _faces_within_limit(cls, v, info: ValidationInfo):
        limits = (info.context or {}).get("limits")
        if limits is not None and v.face_count > limits.max_mesh_faces:
            raise ValueError(f"the mesh has {v.face_count} triangles, over the limit of {limits.max_mesh_faces}")
        return v

    @field_validator("quality")
    @classmethod
    def _supersampled_within_limit(cls, v: Quality, info: ValidationInfo):
        limits = (info.context or {}).get("limits")
        width, height = info.data.get("width"), info.data.get("height")
        if limits is not None and width is not None and height is not None and v.supersample > 1:
            rendered = width * height * v.supersample**2
            if rendered > SUPERSAMPLE_PIXEL_FACTOR * limits.max_pixels:
                raise ValueError(
                    f"supersample {v.supersample} renders {rendered} pixels, over the limit of "
                    f"{SUPERSAMPLE_PIXEL_FACTOR * limits.max_pixels} ({SUPERSAMPLE_PIXEL_FACTOR} × max pixels)"
                )
        return v

    @field_validator("cel")
    @classmethod
    def _cel_only_for_cel(cls, v, info: ValidationInfo):
        if v is not None and info.data.get("lighting", "cel") != "cel":
            raise ValueError('cel settings apply only with lighting: "cel"')
        return v

    @field_validator("output")
    @classmethod
    def _output_of_a_built_in_fragment_stage(cls, v, info: ValidationInfo):
        shader = info.data.get("shader")
        if v is not None and v != Output() and shader is not None and shader.fragment is not None:
            raise ValueError(
                "your fragment shader writes the final colour itself: the output transform applies to the "
                "built-in fragment stage only (apply exposure and the curve in your shader, or leave output out)"
            )
        return v

    @field_validator("lights")
    @classmethod
    def _lights_within_limit(cls, v: list, info: ValidationInfo) -> list:
        limits = (info.context or {}).get("limits")
        if limits is not None and len(v) > limits.max_lights:
            raise ValueError(f"{len(v)} lights is over the limit of {limits.max_lights}")
        return v
