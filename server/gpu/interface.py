"""A student's program checked against what the service supplies, after linking.

Every active attribute must get a vertex buffer (by name, or by its declared location),
every fragment input must be written by the vertex stage before it, every active uniform
must get a value of its type from the scene, the dialect or ``shader.uniforms``, and every
``shader.uniforms`` entry must meet an active uniform of its type.  Anything else would
read undefined or zero values and come back as a plausible-looking wrong image, so it is a
422 ``shader_interface_error`` naming the stage, the name, the student's declaration line
and the closest name that is supplied; where another dialect declares the name, the entry's
``fix`` is that dialect, to merge into the request's ``shader`` (docs/api.md).
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, field

import moderngl
import numpy as np

from server.errors import ShadeplayError
from server.gpu.uniforms import scene_uniforms
from server.scene.schema import DirectionalLight, PointLight, Scene, SpotLight
from server.shading.compose import program_source, student_version
from server.shading.declarations import Declarations, parse
from server.shading.dialects import Dialect, Missing, Sampler, dialect_hint
from server.shading.dialects.tables import MAX_LIGHTS
from server.shading.features import FeatureKey

GL_TYPES = {
    5126: "float", 35664: "vec2", 35665: "vec3", 35666: "vec4", 5124: "int", 35667: "ivec2", 35668: "ivec3",
    35669: "ivec4", 35670: "bool", 35674: "mat2", 35675: "mat3", 35676: "mat4", 35678: "sampler2D",
    35680: "samplerCube", 35671: "bvec2", 35672: "bvec3", 35673: "bvec4", 5125: "uint", 36294: "uvec2",
    36295: "uvec3", 36296: "uvec4", 35685: "mat2x3", 35686: "mat2x4", 35687: "mat3x2", 35688: "mat3x4",
    35689: "mat4x2", 35690: "mat4x3", 35679: "sampler3D", 35682: "sampler2DShadow", 36289: "sampler2DArray",
}
SAMPLER_TYPES = {"sampler2D": "2d", "samplerCube": "cube"}


@dataclass
class Plan:
    """How to feed a checked student program."""

    attributes: dict[str, str]  # the program's attribute -> the mesh buffer it reads
    uniforms: dict[str, object]  # values written after the built-in scene uniforms
    samplers: dict[str, Sampler] = field(default_factory=dict)  # a dialect's samplers
    own_uniforms_only: bool = False  # a dialect program: no shadeplay uniforms at all

    @property
    def buffers(self) -> set[str]:
        return set(self.attributes.values())


def _value_type(value) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        return "float"
    if arr.ndim == 1:
        return f"vec{arr.shape[0]}"
    return f"mat{arr.shape[0]}"


def _pattern(name: str) -> str:
    """``pointLights[3].position`` -> ``pointLights[].position``: one name for every slot."""
    return re.sub(r"\[\d+\]", "[]", name)


def _base(name: str) -> str:
    return re.split(r"[\[.]", name, maxsplit=1)[0]


# --- what each dialect supplies -------------------------------------------------


def supplied(scene: Scene, key: FeatureKey) -> dict[str, object]:
    """Every uniform name (``#sampler`` for a sampler) the service fills for this scene and
    dialect: a value, a :class:`Sampler`, or :class:`Missing` with the reason.  A dialect
    that is not fed its own uniforms only reads the service's, which its table extends."""
    d = key.dialect_entry
    own = d.uniforms(scene, key)
    return own if d.own_uniforms_only else {**scene_uniforms(scene), **own}


# A light of each type, and how a student would write it, for asking which light a name
# the dialect knows would be filled from (the scene lacks it: say so, not "did you mean").
_PROBES = {
    "spot": (SpotLight(type="spot", position=(0, 0, 3), direction=(0, 0, -1)),
             '{"type": "spot", "position": [0, 0, 3], "direction": [0, 0, -1], "cutoff_deg": 20}'),
    "directional": (DirectionalLight(type="directional", direction=(-1, -1, -1)),
                    '{"type": "directional", "direction": [-1, -1, -1]}'),
    "point": (PointLight(type="point", position=(2, 2, 2)), '{"type": "point", "position": [2, 2, 2]}'),
}


class _LightProbes:
    """Why the dialect does not fill a name for this scene, where it would for another
    scene's lights: the light type the scene lacks, or the type its first light should be.
    The dialect's tables for those scenes are built once per check, at the first name that
    needs them (a shader may declare hundreds of names the service does not fill)."""

    def __init__(self, scene: Scene, key: FeatureKey) -> None:
        self.scene, self.key = scene, key
        self._tables: list[tuple[str, dict]] | None = None

    def _build(self) -> list[tuple[str, dict]]:
        scene, title = self.scene, self.key.dialect_entry.title
        lights = list(scene.lights)
        present = {light.type for light in lights}
        first = lights[0].type if lights else None
        tables = []
        for kind, (light, example) in _PROBES.items():
            if kind not in present:
                why = f"the {title} interface fills it from the scene's {kind} light, and the scene has none: " \
                      f"add one to lights, e.g. {example}"
                tables.append((why, lights + [light]))
        for kind, (light, example) in _PROBES.items():
            if kind != first:
                why = f"the {title} interface fills it from the scene's first light (lights[0]), a {first} light " \
                      f"here, which has no such field: make the first light a {kind} light, e.g. {example}"
                tables.append((why, [light] + lights))
        return [(why, supplied(scene.model_copy(update={"lights": probe}), self.key)) for why, probe in tables]

    def lacks(self, name: str) -> str | None:
        if self._tables is None:
            self._tables = self._build()
        for why, table in self._tables:
            entry = table.get(name)
            if entry is not None and not isinstance(entry, Missing):
                return why
        return None


def _kind(entry) -> str | None:
    """The GLSL type of a table entry (None: a name this scene cannot fill)."""
    if isinstance(entry, Missing):
        return None
    if isinstance(entry, Sampler):
        return "samplerCube" if entry.kind == "cube" else "sampler2D"
    return _value_type(entry)


# --- the check -------------------------------------------------------------------


class _Sources:
    """The student's stages, parsed once, for declaration lines."""

    def __init__(self, key: FeatureKey) -> None:
        self.stages: dict[str, Declarations] = {}
        for stage in ("vertex", "fragment"):
            src = key.custom_source(stage)
            if src is not None:
                self.stages[stage] = parse(src)

    def where(self, name: str, storage: tuple[str, ...], field_name: str | None = None) -> tuple[str | None, int | None, int | None]:
        """(stage, line, column) of the student's declaration of ``name`` (or of its struct's field)."""
        for stage in ("fragment", "vertex"):
            decls = self.stages.get(stage)
            decl = decls.find(name, storage) if decls else None
            if decl is None:
                continue
            if field_name is not None and decl.type in decls.structs:
                for _, fname, _, line, col in decls.structs[decl.type]:
                    if fname == field_name:
                        return stage, line, col
            return stage, decl.line, decl.column
        return None, None, None


def _fix(name: str, d: Dialect) -> dict | None:
    """What to merge into the request's ``shader`` to supply ``name``: the dialect whose name
    it is (the entry's ``fix``; the playground applies it with one click), or None."""
    hint = dialect_hint(_base(name), d)
    return hint[1] if hint is not None else None


def _suggest(name: str, d: Dialect, candidates: list[str]) -> str | None:
    hint = dialect_hint(_base(name), d)
    if hint is not None:
        return hint[0]
    close = difflib.get_close_matches(name, candidates, n=1, cutoff=0.6)
    if not close:
        close = difflib.get_close_matches(_pattern(name), [_pattern(c) for c in candidates], n=1, cutoff=0.6)
    return f"did you mean `{close[0]}`?" if close else None


def _error(errors: list, stage, name, line, column, message, suggestion, loc=None, fix=None) -> None:
    entry = {"stage": stage, "name": name, "line": line, "column": column, "message": message, "suggestion": suggestion}
    if loc is not None:
        entry["loc"] = loc
    if fix is not None:
        entry["fix"] = fix
    errors.append(entry)


def check_stages(key: FeatureKey) -> None:
    """Before compiling: every fragment input some vertex stage writes (GLSL ES makes a
    missing one a link error, desktop GLSL an undefined value; either way the student gets
    the name, the line and a suggestion)."""
    d = key.dialect_entry
    stage = key.custom_fragment if key.custom_fragment is not None else key.custom_vertex
    if not student_version(stage, d).es:
        return  # it links: plan() reports it with everything else
    errors: list[dict] = []
    _varyings(key, d, _Sources(key), errors)
    if errors:
        raise interface_error(errors)


def plan(program: moderngl.Program, key: FeatureKey, scene: Scene) -> Plan:
    """Check a linked student program against the interface; how to feed it, or a 422."""
    d = key.dialect_entry
    sources = _Sources(key)
    errors: list[dict] = []
    attributes = _attributes(program, key, d, sources, errors)
    _varyings(key, d, sources, errors)
    values, samplers = _uniforms(program, key, scene, d, sources, errors)
    if errors:
        raise interface_error(errors)
    if not d.own_uniforms_only:
        samplers = {}  # checked only: server/gpu/binding.py binds the service's own samplers
    return Plan(attributes, values, samplers, own_uniforms_only=d.own_uniforms_only)


def interface_error(errors: list[dict]) -> ShadeplayError:
    def one(e: dict) -> str:
        where = f"{e['stage']} shader line {e['line']}: " if e.get("line") else (f"{e['stage']} shader: " if e.get("stage") else "")
        hint = f" ({e['suggestion']})" if e.get("suggestion") else ""
        return f"{where}{e['message']}{hint}"

    loc = next((e["loc"] for e in errors if "loc" in e), None)
    return ShadeplayError(
        "shader_interface_error",
        "the shader uses names the service does not supply: " + "; ".join(one(e) for e in errors),
        loc=loc, errors=errors,
    )


def _attributes(program, key: FeatureKey, d: Dialect, sources: _Sources, errors: list) -> dict[str, str]:
    out: dict[str, str] = {}
    vertex = sources.stages.get("vertex")
    for name in program:
        member = program[name]
        if not isinstance(member, moderngl.Attribute) or name.startswith("gl_"):
            continue
        if name in d.attributes:
            out[name] = d.attributes[name]
            continue
        decl = vertex.find(name, ("in", "attribute")) if vertex else None
        if decl is not None and decl.location is not None and decl.location in d.locations:
            out[name] = d.locations[decl.location]  # layout(location = N): bound by location
            continue
        line = decl.line if decl else None
        names = ", ".join(f"{loc} {buf[2:]}" for loc, buf in sorted(d.locations.items()))
        _error(errors, "vertex", name, line, decl.column if decl else None,
               f"no vertex buffer is named `{name}`",
               _suggest(name, d, list(d.attributes)) or f"declare it with layout(location = N) ({names})", fix=_fix(name, d))
    return out


def _outputs(decls: Declarations, es_vertex: bool) -> dict[str, str]:
    return {g.name if not g.block else g.type: g.type for g in decls.of(("out", "varying") if es_vertex else ("out",))}


def _varyings(key: FeatureKey, d: Dialect, sources: _Sources, errors: list) -> None:
    vertex_src, fragment_src = program_source(key)
    vs = sources.stages.get("vertex") or parse(vertex_src.source)
    fs = sources.stages.get("fragment") or parse(fragment_src.source)
    written = {**_outputs(vs, True)}
    student_fragment = "fragment" in sources.stages
    for g in fs.of(("in", "varying")):
        name = g.type if g.block else g.name
        if name in written or (not g.block and not fs.used(g.name)):
            continue
        if student_fragment:
            where = "your vertex stage" if "vertex" in sources.stages else f"the built-in vertex stage ({key.shading} shading)"
            _error(errors, "fragment", name, g.line, g.column, f"`{name}` is read here but {where} does not write it",
                   _suggest(name, d, list(written)) or (f"it writes: {', '.join(sorted(written))}" if written else None),
                   fix=_fix(name, d))
        else:
            _error(errors, "vertex", name, None, None,
                   f"the built-in fragment stage reads `{name}` ({g.type}), which your vertex stage does not write",
                   f"declare `out {g.type} {name};` and set it (docs/shader-interface.md)")


def _uniforms(program, key: FeatureKey, scene: Scene, d: Dialect, sources: _Sources, errors: list):
    table = supplied(scene, key)
    own = dict(scene.shader.uniforms or {}) if scene.shader else {}
    values: dict[str, object] = {}
    samplers: dict[str, Sampler] = {}
    # A suggestion names a uniform of the same GLSL type (a vec3 is never "did you mean" a mat4).
    # A name may be both (LearnOpenGL's material.diffuse: a vec3, or a sampler2D map).
    kinds: dict[str, set] = {}
    for n, v in [*table.items(), *own.items()]:
        kinds.setdefault(n.removesuffix("#sampler"), set()).add(_kind(v))
    probes = _LightProbes(scene, key)
    active: dict[str, str] = {}
    slots = {_pattern(n) for n in table if "[" in n}
    for name in program:
        member = program[name]
        if isinstance(member, moderngl.UniformBlock):
            stage, line, col = sources.where(name, ("uniform",))
            _error(errors, stage, name, line, col,
                   f"uniform block `{name}` is not filled by the service: it would stay 0",
                   "declare plain uniforms, or a `uniform struct ... Name;`")
            continue
        if not isinstance(member, moderngl.Uniform):
            continue
        gl_type = GL_TYPES.get(member.gl_type, f"GL type {member.gl_type:#x}")
        active[name] = gl_type
        field_name = name.rsplit(".", 1)[1] if "." in name else None
        stage, line, col = sources.where(_base(name), ("uniform",), field_name)
        if member.array_length > 1 and gl_type not in SAMPLER_TYPES:
            if name in own or name not in table:
                _error(errors, stage, name, line, col,
                       f"`{name}` is an array of {member.array_length} {gl_type}s; the service fills only single values and struct fields",
                       "declare one uniform per value")
            continue
        if name in own:
            continue  # checked below, against the value given
        entry = table.get(f"{name}#sampler") if gl_type in SAMPLER_TYPES else table.get(name)
        if entry is None and _pattern(name) in slots:
            _error(errors, stage, name, line, col,
                   f"`{name}` is past the interface's {MAX_LIGHTS} slots of `{_base(name)}`",
                   f"declare `{_base(name)}[{MAX_LIGHTS}]` (or fewer) and loop to the scene's light count")
        elif entry is None and (lacks := probes.lacks(name)) is not None:
            _error(errors, stage, name, line, col, f"`{name}` ({gl_type}) cannot be filled for this scene: {lacks}", None)
        elif entry is None:
            same_kind = [c for c, k in kinds.items() if gl_type in k]
            _error(errors, stage, name, line, col,
                   f"`{name}` ({gl_type}) is not supplied by the {d.title} interface: it would stay 0",
                   _suggest(name, d, same_kind) or f'give it a value in shader.uniforms["{name}"]', fix=_fix(name, d))
        elif isinstance(entry, Missing):
            _error(errors, stage, name, line, col, f"`{name}` cannot be filled for this scene: {entry.reason}", None)
        elif isinstance(entry, Sampler):
            if gl_type != ("samplerCube" if entry.kind == "cube" else "sampler2D"):
                _error(errors, stage, name, line, col, f"`{name}` is {gl_type} here; the interface binds a "
                       f"{'samplerCube' if entry.kind == 'cube' else 'sampler2D'}", None)
            else:
                samplers[name] = entry
        else:
            expected = _value_type(entry)
            if expected != gl_type:
                _error(errors, stage, name, line, col,
                       f"`{name}` is declared {gl_type}; the interface supplies it as {expected}",
                       f"declare it as `{expected}`")
            else:
                values[name] = entry
    for name, value in own.items():
        loc = ["shader", "uniforms", name]
        stage, line, col = sources.where(_base(name), ("uniform",), name.rsplit(".", 1)[1] if "." in name else None)
        if name not in active:
            _error(errors, stage, name, line, col,
                   f"shader.uniforms gives `{name}`, but the shader has no active uniform of that name (declared and used)",
                   _suggest(name, d, list(active)), loc=loc)
            continue
        ok, converted = _convert(value, active[name])
        if not ok:
            _error(errors, stage, name, line, col,
                   f"shader.uniforms.{name} is {_value_type(value)} but `{name}` is declared {active[name]}",
                   converted, loc=loc)
        else:
            values[name] = converted
    return values, samplers


def _convert(value, gl_type: str) -> tuple[bool, object]:
    """A shader.uniforms value as the uniform's type wants it, or (False, a hint)."""
    arr = np.asarray(value, dtype=np.float64)
    if gl_type in ("int", "bool"):
        if arr.ndim == 0 and float(arr).is_integer():
            return True, bool(arr) if gl_type == "bool" else int(arr)
        return False, f"give a whole number for an {gl_type}"
    if gl_type in SAMPLER_TYPES:
        return False, "samplers are bound by the service, not set by value"
    if gl_type == "float" and arr.ndim == 0:
        return True, float(arr)
    if gl_type.startswith("vec") and arr.ndim == 1 and arr.shape[0] == int(gl_type[3]):
        return True, arr
    if gl_type.startswith("mat") and len(gl_type) == 4 and arr.ndim == 2 and arr.shape == (int(gl_type[3]),) * 2:
        return True, arr
    shape = {"float": "a number", "mat2": "2 rows of 2", "mat3": "3 rows of 3", "mat4": "4 rows of 4"}
    return False, f"give {shape.get(gl_type, f'{gl_type[3:]} numbers' if gl_type.startswith('vec') else gl_type)}"


def check_buffers(plan: Plan, buffers: dict) -> None:
    """The mesh has every buffer the program reads (UVs and tangents need a mesh with UVs)."""
    errors: list[dict] = []
    for name, buffer in plan.attributes.items():
        if buffer not in buffers:
            what = {"a_uv": "texture coordinates", "a_tangent": "tangents (made from its UVs)",
                    "a_face_center": "face centres (flat shading only)"}.get(buffer, buffer)
            _error(errors, "vertex", name, None, None, f"`{name}` reads the mesh's {what}, and this mesh has none",
                   "use a mesh with UVs (every primitive has them)" if buffer in ("a_uv", "a_tangent") else None)
    if errors:
        raise interface_error(errors)
