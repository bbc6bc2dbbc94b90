"""Recently rendered PNGs, keyed by ETag, bounded in bytes (least recently used goes first)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from server.lru import LRU


@dataclass
class CachedPng:
    png: bytes
    meta: dict[str, Any]


class PngCache:
    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = max_bytes
        self._items: LRU[CachedPng] = LRU(max_bytes, weigh=lambda item: len(item.png))

    @property
    def bytes(self) -> int:
        return self._items.total

    def get(self, etag: str) -> CachedPng | None:
        return self._items.get(etag)

    def put(self, etag: str, png: bytes, meta: dict[str, Any]) -> None:
        # A PNG larger than the whole cache is not kept; an ETag names the same bytes.
        if len(png) > self.max_bytes or etag in self._items:
            return
        self._items.put(etag, CachedPng(png, meta))

    def __len__(self) -> int:
        return len(self._items)
