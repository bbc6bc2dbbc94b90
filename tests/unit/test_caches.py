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
