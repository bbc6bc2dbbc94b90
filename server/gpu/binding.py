"""A scene's uniforms and textures into a linked program, for the render and the bake.

Decision: binding is functions of the GPU resources (server/gpu/resources.py),
not methods of the renderer, so that the bake binds a scene exactly as the render does
without reaching into a renderer.  The uniforms' values come from server/gpu/uniforms.py;
here they are written, and each sampler the program really reads gets a texture unit.
"""

from __future__ import annotations

import numpy as np

from server.gpu import interface
from server.gpu.glossy import prefilter_lod
from server.gpu.ibl import prefilter_levels
from server.gpu.resources import GPUResources
from server.gpu.uniforms import scene_uniforms, write_uniforms
from server.scene.schema import Scene
from server.shading.features import FeatureKey
from server.shading.uber import uber_uniforms

# Texture units, one per sampler a program may have; only the scene's own are bound.
TOON_LUT_UNIT, DIFFUSE_UNIT, NORMAL_UNIT, ENVIRONMENT_UNIT = 0, 1, 2, 3
# Image-based lighting's (GGX with an environment): after the units a dialect may take.
PREFILTERED_LO_UNIT, PREFILTERED_HI_UNIT, DFG_UNIT = 13, 14, 15
# A dialect's samplers take units from here on, in the order the program lists them.
DIALECT_UNITS = 4


def write_scene(gpu: GPUResources, scene: Scene, key: FeatureKey, program, uber: bool = False) -> dict[str, object]:
    """The scene's uniforms and textures into ``program``; returns the uniforms.  ``uber``:
    the program is the uber-shader, which also takes its feature switches."""
    uniforms = scene_uniforms(scene)
    write_uniforms(program, uniforms)
    if uber:
        write_uniforms(program, uber_uniforms(key, uniforms))
    _bind_textures(gpu, scene, key, program, uber)
    if key.environment == "prefiltered":
        face = gpu.cubemap(scene.environment.cubemap).size[0]
        write_uniforms(program, {"u_env_lod": prefilter_lod(scene.environment.reflect.roughness, face)})
    return uniforms


def write_student(gpu: GPUResources, plan: interface.Plan, program) -> None:
    """A checked student program's own values (a dialect's, then shader.uniforms) and its
    dialect's samplers."""
    write_uniforms(program, plan.uniforms)
    for unit, (name, sampler) in enumerate(plan.samplers.items(), start=DIALECT_UNITS):
        kind, source = sampler.kind, sampler.source
        if kind == "color":
            texture = gpu.constant(source)
        elif kind == "cube":
            texture = gpu.cubemap(source)
        elif kind == "bump":
            texture = gpu.bump_normals(*source)
        else:
            texture = gpu.image(source)
        texture.use(location=unit)
        program[name].value = unit


def _bind_textures(gpu: GPUResources, scene: Scene, key: FeatureKey, program, uber: bool) -> None:
    """Bind only the samplers the linked program really reads: the GLSL compiler drops
    one whose result cannot reach a pixel (a texture on a mesh with no lights, say)."""
    m = scene.material
    bound: set[str] = set()

    def bind(uniform: str, unit: int, texture) -> None:
        if uniform in program:
            texture().use(location=unit)
            program[uniform].value = unit
            bound.add(uniform)

    if key.environment == "ibl_split_sum":
        # First: prefiltering a cubemap the first time draws with texture unit 0.
        _bind_image_based(gpu, scene, program, bind)

    if scene.lighting == "cel":
        bind("u_toon_lut", TOON_LUT_UNIT, lambda: gpu.toon_lut(scene.cel.table))
    if key.diffuse_map:
        bind("u_diffuse_map", DIFFUSE_UNIT, lambda: gpu.image(m.diffuse_map))
    if key.normal_map:
        bind("u_normal_map", NORMAL_UNIT, lambda: (
            gpu.image(m.normal_map.texture) if m.normal_map is not None
            else gpu.bump_normals(m.bump_map.texture, m.bump_map.strength)
        ))
    if key.environment:
        bind("u_environment", ENVIRONMENT_UNIT, lambda: gpu.cubemap(scene.environment.cubemap))
    if uber:
        # The uber-shader's samplers are all active, whatever the scene: each needs a
        # unit of its own with a texture of its type, if only a 1×1 stand-in.
        for uniform, unit, kind in (
            ("u_toon_lut", TOON_LUT_UNIT, "2d"), ("u_diffuse_map", DIFFUSE_UNIT, "2d"),
            ("u_normal_map", NORMAL_UNIT, "2d"), ("u_environment", ENVIRONMENT_UNIT, "cube"),
        ):
            if uniform not in bound:
                bind(uniform, unit, lambda kind=kind: gpu.dummy(kind))


def _bind_image_based(gpu: GPUResources, scene: Scene, program, bind) -> None:
    """The split sum's textures: the prefiltered cubes on each side of the material's
    roughness (level 0 is the cubemap itself), the DFG table, and the irradiance."""
    asset_id = scene.environment.cubemap
    source = gpu.cubemap(asset_id)
    if not any(u in program for u in ("u_prefiltered_lo", "u_prefiltered_hi", "u_irradiance_sh")):
        return
    env = gpu.image_based(asset_id)
    lo, hi, _ = prefilter_levels(scene.material.roughness)
    level = [source, *env.levels]
    bind("u_prefiltered_lo", PREFILTERED_LO_UNIT, lambda: level[lo])
    bind("u_prefiltered_hi", PREFILTERED_HI_UNIT, lambda: level[hi])
    bind("u_dfg", DFG_UNIT, gpu.dfg)
    if "u_irradiance_sh" in program:
        program["u_irradiance_sh"].write(np.ascontiguousarray(env.sh, dtype="f4").tobytes())
