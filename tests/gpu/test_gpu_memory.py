"""The render process's GPU memory (docs/reliability.md, "GPU memory and GL state"): its
caches bounded in bytes (server/gpu/memory.py), and render targets checked against the
GL's limits and the render memory before they are allocated (server/gpu/limits.py).

Real renders on llvmpipe; each image is compared byte for byte with a fresh renderer's
(a renderer whose cache never had to evict anything)."""

from __future__ import annotations

import numpy as np
import pytest

from server.assets.store import cubemap_asset, image_asset
from server.errors import ShadeplayError
from server.gpu.memory import mip_texels, target_bytes, texture_bytes
from server.gpu.renderer import Renderer
from server.scene.schema import Scene
from tests.support import scene

CUBE = 32  # a face's side: 6 · 32² · 4 bytes · 4/3 (mipmaps) = 32,760 bytes a cubemap
CUBE_BYTES = 6 * mip_texels(CUBE, CUBE, True) * 4
IMAGE = 64


@pytest.fixture(scope="module")
def distinct(assets):
    """Six distinct cubemaps and six distinct images, uploaded once."""
    rng = np.random.default_rng(25)
    cubes = [assets.put("cubemap", *cubemap_asset(rng.integers(0, 256, (6, CUBE, CUBE, 3), dtype=np.uint8)))[0]
             for _ in range(6)]
    images = [assets.put("image", *image_asset(rng.integers(0, 256, (IMAGE, IMAGE, 3), dtype=np.uint8)))[0]
              for _ in range(6)]
    return cubes, images


@pytest.fixture(scope="module")
def fresh(assets):
    return Renderer(assets=assets, cache_bytes=1 << 30)


def _released(value) -> bool:
    """Whether a cache entry's GL objects are all released (moderngl swaps each one's handle
    for an InvalidObject)."""
    objects = (
        [b for b, _ in value.buffers.values()] if hasattr(value, "buffers")  # a mesh
        else value.levels if hasattr(value, "levels")  # image-based lighting's levels
        else [value.color] if hasattr(value, "color")  # a render target
        else [value]
    )
    return all(type(o.mglo).__name__ == "InvalidObject" for o in objects)


def _bytes(kind: str, key, value) -> int:
    """An entry's bytes, from its GL objects themselves (not from the cache's own count)."""
    if kind == "texture":
        return texture_bytes(value, faces=6 if key[0] == "cube" else 1, mipmaps=key[0] != "color")
    if kind == "mesh":
        return sum(b.size for b, _ in value.buffers.values()) + (value.index_buffer.size if value.index_buffer else 0)
    if kind == "environment":
        return sum(texture_bytes(t, faces=6) for t in value.levels)
    width, height, samples, dtype, _ = key
    return target_bytes(width, height, samples, 4 * {"f1": 1, "f2": 2, "f4": 4}[dtype])


def _scenes(cubes, images) -> list:
    shown = []
    for i, (cube, image) in enumerate(zip(cubes, images)):
        env = {"cubemap": cube, "skybox": True, "reflect": {"strength": 0.6}}
        if i % 2:  # image-based lighting too: its levels are entries of their own
            shown.append(scene(lighting="ggx", width=24, height=24, msaa=0, environment=env, material={"diffuse_map": image}))
        else:
            shown.append(scene(width=24, height=24, msaa=0, environment=env, material={"diffuse_map": image}))
    return shown


def test_a_small_cache_never_holds_more_than_its_bytes_and_renders_stay_exact(assets, distinct, fresh):
    """Room for the sphere (583 kB of buffers) and one scene's textures (55 kB), not for a
    cubemap's image-based lighting beside them (547 kB): every render evicts, each evicted
    object is released, nothing in use is evicted under its render (the levels are then
    used and not kept), and the images are byte for byte those of a renderer that kept
    everything, in a second pass too (each texture uploaded again)."""
    limit = 700_000
    small = Renderer(assets=assets, cache_bytes=limit)
    cache = small.cache
    shown = _scenes(*distinct)
    kinds = ("texture", "mesh", "environment", "target")
    held: dict = {}
    gone = set()
    for s in shown + shown[::-1]:
        rendered = small.render(s)
        assert cache.total <= limit, (cache.total, limit)
        assert np.array_equal(rendered.pixels, fresh.render(s).pixels)
        now = {(kind, k): v for kind in kinds for k, v in cache.values(kind).items()}
        assert sum(_bytes(kind, k, v) for (kind, k), v in now.items()) <= limit
        for key, value in held.items():
            if now.get(key) is not value:  # evicted (perhaps made again since): released
                assert _released(value), key
                gone.add(key)
        held = now
    assert cache.evicted >= 6 and small.info["gpu_cache"]["bytes"] == cache.total
    assert len([k for k in gone if k[0] == "texture"]) >= 6  # cubemaps and images went, released


def test_an_entry_larger_than_the_whole_cache_is_used_for_its_render_and_not_kept(assets, distinct, fresh):
    cubes, images = distinct
    tiny = Renderer(assets=assets, cache_bytes=CUBE_BYTES // 2)
    s = scene(width=24, height=24, msaa=0, environment={"cubemap": cubes[0], "skybox": True, "reflect": {}})
    for _ in range(2):
        assert np.array_equal(tiny.render(s).pixels, fresh.render(s).pixels)
        assert tiny.cache.total <= tiny.cache.limit and ("cube", cubes[0]) not in tiny.cache.keys("texture")
    assert tiny.cache.not_kept >= 2


def test_a_target_over_the_gl_limits_is_a_422_naming_the_field_before_anything_is_allocated(renderer):
    """GL_MAX_RENDERBUFFER_SIZE is 16384 on llvmpipe: 4097 × supersample 4 is over it
    (validated without the service's size limits, which would refuse it first)."""
    side = renderer.info["limits"]["GL_MAX_RENDERBUFFER_SIZE"]
    before = renderer.resources()
    s = Scene.model_validate({"width": side // 4 + 1, "height": 4, "msaa": 0, "quality": {"supersample": 4}})
    with pytest.raises(ShadeplayError) as info:
        renderer.render(s)
    assert info.value.type == "validation_error" and info.value.loc == ["quality", "supersample"]
    assert f"limit of {side} (GL_MAX_RENDERBUFFER_SIZE)" in info.value.message
    assert renderer.resources()["framebuffers"] == before["framebuffers"]


def test_a_target_over_the_render_memory_is_refused_before_it_is_allocated(assets):
    r = Renderer(assets=assets, memory_bytes=256 * 2**20)
    s = scene(width=1024, height=1024, msaa=0, quality={"supersample": 4, "precision": "rgba32f"})
    with pytest.raises(ShadeplayError) as info:
        r.render(s)
    e = info.value
    assert e.type == "render_memory_exceeded" and e.status == 422 and e.loc == ["quality", "supersample"]
    assert "256 MiB (SHADEPLAY_RENDER_MEMORY_MB)" in e.message
    assert r.resources()["framebuffers"] == 0


def test_4096_with_msaa_2_supersample_2_and_rgba32f_is_a_422_and_the_renderer_goes_on(renderer, fresh):
    """Within every limit llvmpipe announces (8192² ≤ 16384, 2 ≤ 4 samples) and the render
    memory, but llvmpipe completes no multisampled attachment over 512 MiB a sample: the
    refused framebuffer is a 422 naming the field, its half-made objects released, and the
    next render is exact (once a 502 INCOMPLETE_ATTACHMENT)."""
    s = scene(width=4096, height=4096, msaa=2, quality={"supersample": 2, "precision": "rgba32f"})
    with pytest.raises(ShadeplayError) as info:
        renderer.render(s)
    e = info.value
    assert e.type == "render_memory_exceeded" and e.status == 422 and e.loc == ["quality", "supersample"], e.message
    assert "the 8192 × 8192 rgba32f target with 2 samples" in e.message and "INCOMPLETE_ATTACHMENT" in e.message
    small = scene(width=32, height=32, msaa=2, quality={"precision": "rgba32f"})
    assert np.array_equal(renderer.render(small).pixels, fresh.render(small).pixels)


def test_the_gl_limits_reach_the_renderers_info(renderer):
    limits = renderer.info["limits"]
    for name in ("GL_MAX_RENDERBUFFER_SIZE", "GL_MAX_TEXTURE_SIZE", "GL_MAX_VIEWPORT_DIMS", "GL_MAX_SAMPLES",
                 "GL_MAX_COLOR_TEXTURE_SAMPLES", "GL_MAX_INTEGER_SAMPLES"):
        assert name in limits, name
    assert set(limits["samples_by_format"]) >= {"rgba8", "rgba16f", "rgba32f", "unorm24", "reversed_float"}
    assert renderer.info["gpu_cache"]["limit_bytes"] > 0 and renderer.info["render_memory_bytes"] > 0
