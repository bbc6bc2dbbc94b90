"""The shared LRU, bounded in entries or by weight, and the PNG cache built on it."""

from __future__ import annotations

from server.lru import LRU
from server.png_cache import PngCache


def test_lru_evicts_the_least_recently_used_through_the_callback():
    evicted = []
    cache = LRU(2, lambda key, value: evicted.append((key, value)))
    cache.put("a", 1)
    cache.put("b", 2)
    assert cache.get("a") == 1  # a is now the most recent
    cache.put("c", 3)
    assert evicted == [("b", 2)] and list(cache) == ["a", "c"] and cache.total == 2


def test_lru_bounded_by_weight_counts_replacements_once():
    cache = LRU(10, weigh=len)
    cache.put("a", "xxxx")
    cache.put("a", "xxxxxx")  # replaced: 6, not 4 + 6
    cache.put("b", "xxxx")
    assert cache.total == 10 and len(cache) == 2
    cache.put("c", "x")
    assert "a" not in cache and cache.total == 5
    assert cache.pop("b") == "xxxx" and cache.total == 1


def test_png_cache_is_bounded_in_bytes_and_keeps_no_png_larger_than_itself():
    cache = PngCache(10)
    cache.put("e1", b"12345", {"n": 1})
    cache.put("e2", b"123456", {"n": 2})  # 11 bytes in all: e1 goes
    assert cache.get("e1") is None and cache.get("e2").meta == {"n": 2} and cache.bytes == 6
    cache.put("e2", b"other", {})  # an ETag names its bytes: the first stays
    assert cache.get("e2").png == b"123456"
    cache.put("big", b"x" * 11, {})
    assert cache.get("big") is None and len(cache) == 1
    off = PngCache(0)
    off.put("e", b"1", {})
    assert len(off) == 0


# --- pins, and the render process's GPU cache (server/gpu/memory.py) ----------------------


def test_lru_never_evicts_a_pinned_entry_and_keeps_no_value_that_cannot_fit_beside_them():
    evicted = []
    pinned = {"a"}
    cache = LRU(10, lambda key, value: evicted.append(key), weigh=len, pinned=pinned.__contains__)
    assert cache.put("a", "x" * 6) and cache.put("b", "x" * 3)
    assert cache.put("c", "x" * 4)  # b goes, a is pinned
    assert evicted == ["b"] and list(cache) == ["a", "c"] and cache.total == 10
    assert not cache.put("d", "x" * 5)  # 6 pinned + 5 > 10: nothing evicted, d not kept
    assert evicted == ["b"] and "d" not in cache and cache.total == 10
    assert not cache.put("e", "x" * 11) and cache.total == 10


class _Object:
    """A stand-in for a GL object: what the cache does with it is count and release it."""

    def __init__(self, nbytes: int) -> None:
        self.nbytes, self.released = nbytes, False

    def release(self) -> None:
        assert not self.released, "released twice"
        self.released = True


def _get(cache, key, nbytes, made=None):
    return cache.get_or_make(
        "texture", key, lambda: (made.append(key) if made is not None else None) or _Object(nbytes),
        lambda o: o.nbytes, _Object.release,
    )


def test_the_gpu_cache_holds_at_most_its_bytes_and_releases_what_it_evicts():
    from server.gpu.memory import GpuCache

    cache = GpuCache(100)
    objects = {k: _get(cache, k, 40) for k in "abc"}  # c evicts a
    assert cache.total == 80 and objects["a"].released and not objects["b"].released
    assert cache.keys("texture") == ["b", "c"] and cache.evicted == 1 and cache.bytes_of("texture") == 80


def test_what_a_job_uses_stays_until_it_ends_and_what_cannot_fit_is_released_then():
    from server.gpu.memory import GpuCache

    cache = GpuCache(100)
    with cache.job():
        a, b = _get(cache, "a", 60), _get(cache, "b", 30)
        c = _get(cache, "c", 30)  # a and b are pinned: c is used, not kept
        assert not (a.released or b.released or c.released) and cache.total == 90 and "c" not in cache.keys("texture")
        huge = _get(cache, "huge", 1000)  # larger than the whole cache
        assert not huge.released and cache.total <= cache.limit
    assert c.released and huge.released and not a.released and cache.not_kept == 2
    made = []
    with cache.job():
        d = _get(cache, "d", 50, made)  # nothing pinned now: a (least recent) makes room
    assert a.released and not b.released and not d.released and made == ["d"] and cache.total == 80


def test_outside_a_job_a_value_that_cannot_be_kept_is_released_when_the_next_job_begins():
    from server.gpu.memory import GpuCache

    cache = GpuCache(10)
    big = _get(cache, "big", 11)
    assert not big.released and cache.total == 0  # its caller (by hand, outside a job) uses it
    with cache.job():
        assert big.released


def test_a_kind_can_be_bounded_in_count_too():
    from server.gpu.memory import GpuCache

    cache = GpuCache(1000, max_entries={"texture": 2})
    first = [_get(cache, k, 1) for k in "abc"]
    assert first[0].released and cache.keys("texture") == ["b", "c"]


def test_bytes_of_textures_targets_and_their_mip_chains():
    from server.gpu.memory import mip_texels, target_bytes

    assert mip_texels(4, 4, True) == 16 + 4 + 1 and mip_texels(4, 1, True) == 4 + 2 + 1 and mip_texels(5, 3, False) == 15
    # A 4096² RGB8 cubemap with mipmaps: RGB stored as RGBX, 4 bytes a texel (measured RSS: 512 MiB).
    assert 6 * mip_texels(4096, 4096, True) * 4 == 536_870_904
    # 4096² rgba32f, 2 samples: colour and depth per sample, and the resolve target.
    assert target_bytes(4096, 4096, 2, 16) == 4096 * 4096 * (2 * (16 + 4) + 16)
    assert target_bytes(8, 8, 0, 4) == 8 * 8 * 8


def test_a_target_past_a_limit_is_refused_naming_the_field_and_the_limit():
    """server/gpu/limits.py's checks with a GL's limits as a dict: llvmpipe offers 4 samples for
    every format, so the per-format refusal is checked here with a GL that offers fewer."""
    import pytest

    from server.errors import ShadeplayError
    from server.gpu.limits import TargetSpec, check_target

    limits = {"GL_MAX_RENDERBUFFER_SIZE": 8192, "GL_MAX_TEXTURE_SIZE": 16384, "GL_MAX_VIEWPORT_DIMS": [16384, 4096],
              "GL_MAX_SAMPLES": 8, "samples_by_format": {"rgba8": 8, "rgba32f": 2, "unorm24": 8}}
    cases = [
        (TargetSpec(8192 + 4, 16, 0, "rgba8", "unorm24", 4), ["quality", "supersample"], "GL_MAX_RENDERBUFFER_SIZE"),
        (TargetSpec(8193, 16, 0, "rgba8", "unorm24", 1), ["width"], "GL_MAX_RENDERBUFFER_SIZE"),
        (TargetSpec(16, 4097, 0, "rgba8", "unorm24", 1), ["height"], "GL_MAX_VIEWPORT_DIMS"),
        (TargetSpec(16, 16, 4, "rgba32f", "unorm24", 1), ["msaa"], "GL_SAMPLES"),
    ]
    for spec, loc, limit in cases:
        with pytest.raises(ShadeplayError) as info:
            check_target(limits, spec, None)
        assert info.value.type == "validation_error" and info.value.loc == loc and limit in info.value.message, spec
    check_target(limits, TargetSpec(16, 16, 2, "rgba32f", "unorm24", 1), None)
    with pytest.raises(ShadeplayError) as info:
        check_target(limits, TargetSpec(2048, 2048, 0, "rgba32f", "unorm24", 2), 64 * 2**20)
    assert info.value.type == "render_memory_exceeded" and info.value.loc == ["quality", "supersample"]
    assert "64 MiB" in info.value.message and "SHADEPLAY_RENDER_MEMORY_MB" in info.value.message


def test_the_asset_stores_cache_is_bounded_by_bytes(tmp_path):
    """Decoded assets a process keeps are bounded by bytes (32 decoded 4096² cubemaps were
    1.7 GB of a render process when the bound was a count): loads stay exact past it."""
    import numpy as np

    from server.assets.store import AssetStore, image_asset

    limit = 3 * 64 * 64 * 3  # room for three 64² images
    store = AssetStore(tmp_path, cache_bytes=limit)
    rng = np.random.default_rng(7)
    images = [rng.integers(0, 256, (64, 64, 3), dtype=np.uint8) for _ in range(6)]
    ids = [store.put("image", *image_asset(img))[0] for img in images]
    for _ in range(2):
        for asset_id, img in zip(ids, images):
            assert np.array_equal(store.load(asset_id)[1]["pixels"], img)
            assert store._cache.total <= limit
    assert len(store._cache) == 3
