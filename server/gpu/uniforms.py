"""A scene's uniform values, computed on the CPU in float64.

Lighting happens in one space, world or eye (``scene.space``).  Everything the shader
needs is brought into that space here: the model matrix, its normal matrix (the inverse
transpose, never computed in a shader), light positions and directions, and the eye.
"""

from __future__ import annotations

import math

import numpy as np

from server.geometry.transforms import look_at, model_matrix, normal_matrix, perspective, perspective_reversed_z
from server.scene.schema import DirectionalLight, PointLight, Scene, SpotLight, conventions_of
from server.gpu.glossy import lobe_exponent
from server.gpu.ibl import DFG_SIZE, prefilter_levels
from server.scene.parse import DECAY_EPSILON, WINDOWED_EPSILON


# Filament's floor for perceptual roughness at float32 ("highp"): alpha = 0.045² keeps
# alpha² ≈ 4.1e-6, so D_GGX stays ≤ 1/(pi alpha²) ≈ 7.8e4 and its denominator never flushes.
MIN_ROUGHNESS = 0.045


def specular_normalization(lighting: str, n: float) -> float:
    if lighting == "normalized_phong":
        return (n + 2.0) / (2.0 * math.pi)
    if lighting == "normalized_blinn_phong":
        return (n + 2.0) * (n + 4.0) / (8.0 * math.pi * (2.0 ** (-n / 2.0) + n))
    raise ValueError(lighting)


def pbr_material(material) -> dict[str, object]:
    """f0 = mix(f0_dielectric, base, f0_metal_weight) in the shader, so that a diffuse map
    (which multiplies the base colour) tints a metal's f0 too."""
    if material.f0 is not None:
        f0_dielectric, weight = np.asarray(material.f0, dtype=np.float64), 0.0
    else:
        f0_dielectric, weight = np.full(3, 0.16 * material.reflectance**2), material.metallic
    return {
        "base_color": material.diffuse,
        "metallic": material.metallic,
        "f0_dielectric": f0_dielectric,
        "f0_metal_weight": weight,
        "alpha": max(material.roughness, MIN_ROUGHNESS) ** 2,
    }


def material_uniforms(lighting: str, material) -> dict[str, object]:
    """u_material.* (and the normalised lobes' factor) for a lighting model; cel's material
    is k_a alone, its colours come from the table."""
    u: dict[str, object] = {"u_material.ambient": material.ambient}
    if lighting == "ggx":
        u.update({f"u_material.{k}": v for k, v in pbr_material(material).items()})
    elif lighting != "cel":
        u["u_material.diffuse"] = material.diffuse
        u["u_material.specular"] = material.specular
        u["u_material.shininess"] = material.shininess
        if lighting.startswith("normalized_"):
            u["u_specular_normalization"] = specular_normalization(lighting, material.shininess)
    return u


def unit_scaled(m: np.ndarray) -> np.ndarray:
    """m divided by its largest entry.  The shaders renormalise every normal, so a scalar
    factor changes nothing but keeps float32 normals of a 1e-9 or 1e9 model far from
    underflow and overflow (docs/numerics.md)."""
    return m / np.max(np.abs(m))


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def _soft_edge(name: str, light: SpotLight) -> dict[str, float]:
    """The soft edge of a spot's inner_cutoff_deg in versines (light_spot_soft_edge.glsl):
    1 − cos inner, and 1 / (cos inner − cos cutoff) = 1 / (2 sin((o+i)/2) sin((o−i)/2)), exact
    in float64 for narrow cones too; a spot without one gets scale 0, no edge."""
    if light.inner_cutoff_deg is None:
        return {f"{name}.versine_inner": 0.0, f"{name}.edge_scale": 0.0}
    inner, outer = math.radians(light.inner_cutoff_deg), math.radians(light.cutoff_deg)
    return {
        f"{name}.versine_inner": 2.0 * math.sin(inner / 2.0) ** 2,
        f"{name}.edge_scale": 1.0 / (2.0 * math.sin((outer + inner) / 2.0) * math.sin((outer - inner) / 2.0)),
    }


def falloff_uniforms(light, clamp: bool) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(c, falloff) of a point or spot light for chunks/pbr/attenuation_falloff.glsl's
    f_a = w(d)² / max(c1 + c2 d + c3 d^k, e), falloff = (1/range, k, e)."""
    form = light.falloff.form if light.falloff is not None else "lecture"
    if form == "windowed":
        return (0.0, 0.0, 1.0), (1.0 / light.falloff.range, 2.0, WINDOWED_EPSILON)
    if form == "decay":
        cutoff = light.falloff.distance
        return (0.0, 0.0, 1.0), (1.0 / cutoff if cutoff > 0 else 0.0, light.falloff.decay, DECAY_EPSILON)
    a = light.attenuation
    # min(1/x, 1) = 1/max(x, 1): the lecture's clamp is the floor e = 1.
    return (a.constant, a.linear, a.quadratic), (0.0, 2.0, 1.0 if clamp else 0.0)


def scene_uniforms(scene: Scene) -> dict[str, object]:
    """Uniform name -> value (float64 arrays; matrices row-major as in numpy)."""
    cam = scene.camera
    model = model_matrix(scene.model)
    view = look_at(cam.eye, cam.target, cam.up)
    projection = perspective_reversed_z if scene.quality.depth == "reversed_float" else perspective
    proj = projection(cam.fov_y_deg, scene.width / scene.height, cam.near, cam.far)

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
        "u_normal_matrix": unit_scaled(normal_matrix(model_to_lighting)),
        "u_lighting_to_clip": lighting_to_clip,
        "u_eye": np.asarray(cam.eye, dtype=np.float64),
        **material_uniforms(scene.lighting, scene.material),
    }
    if scene.lighting == "cel":
        u["u_toon_exponent"] = scene.cel.exponent
        if scene.cel.outline is not None:
            u["u_viewport"] = (scene.width, scene.height)
            u["u_outline_width_px"] = scene.cel.outline.width_px
            u["u_outline_color"] = scene.cel.outline.color
    m = scene.material
    if m.normal_map is not None:
        u["u_normal_strength"] = m.normal_map.strength
    elif m.bump_map is not None:
        u["u_normal_strength"] = 1.0  # the bump map's strength is baked into its normal map
    env = scene.environment
    if env is not None:
        u["u_lighting_to_world"] = np.linalg.inv(to_lighting)[:3, :3]
        u["u_inverse_view_projection"] = np.linalg.inv(proj @ view)
        # Where the skybox's triangle sits: the far plane's NDC depth.
        u["u_far_ndc_z"] = 0.0 if scene.quality.depth == "reversed_float" else 1.0
        if env.reflect is not None:
            u["u_reflect_tint"] = env.reflect.tint
            u["u_reflect_strength"] = env.reflect.strength
            u["u_env_lobe_exponent"] = lobe_exponent(env.reflect.roughness)
            u["u_env_samples"] = scene.quality.environment_samples
            if scene.lighting == "ggx":
                # The split sum's lookups (chunks/pbr/environment_ibl_split_sum_pars.glsl).
                u["u_prefiltered_mix"] = prefilter_levels(scene.material.roughness)[2]
                u["u_ibl_roughness"] = max(scene.material.roughness, MIN_ROUGHNESS)
                u["u_dfg_texel"] = ((DFG_SIZE - 1) / DFG_SIZE, 0.5 / DFG_SIZE)
    if scene.output is not None:
        u["u_exposure"] = 2.0 ** scene.output.exposure

    counts = {"directional": 0, "point": 0, "spot": 0}
    clamp = conventions_of(scene).clamp_attenuation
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
            # The lecture's constants; a program with falloff code reads the general form's.
            c, falloff = falloff_uniforms(light, clamp)
            u[f"{name}.attenuation"] = c
            u[f"{name}.falloff"] = falloff
        if isinstance(light, SpotLight):
            u[f"{name}.direction"] = direction(light.direction)
            u[f"{name}.cos_cutoff"] = math.cos(math.radians(light.cutoff_deg))
            u[f"{name}.sin_cutoff"] = math.sin(math.radians(light.cutoff_deg))
            u[f"{name}.exponent"] = light.exponent
            u.update(_soft_edge(name, light))
    if scene.shader is not None:
        # A student's shader reads the classic material and loops over the light counts.
        u.update(material_uniforms("phong", m))
        u.update({f"u_num_{kind}_lights": n for kind, n in counts.items()})
    return u


def write_uniforms(program, values: dict[str, object]) -> int:
    """Upload the values the program uses (inactive uniforms are skipped); returns how many."""
    written = 0
    for name, value in values.items():
        if name not in program:
            continue
        if isinstance(value, int):
            program[name].value = value  # an int uniform (light counts)
            written += 1
            continue
        arr = np.asarray(value, dtype=np.float64)
        if arr.ndim == 2:
            arr = arr.T  # GLSL matrices are column-major
        program[name].write(np.ascontiguousarray(arr, dtype="f4").tobytes())
        written += 1
    return written
