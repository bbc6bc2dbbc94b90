"""Recently rendered PNGs, keyed by ETag, bounded in bytes (least recently used goes first)."""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from typing import Any


@dataclass
class CachedPng:
    png: bytes
    meta: dict[str, Any]


class PngCache:
    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = max_bytes
        self.bytes = 0
        self._items: OrderedDict[str, CachedPng] = OrderedDict()

    def get(self, etag: str) -> CachedPng | None:
        item = self._items.get(etag)
        if item is not None:
            self._items.move_to_end(etag)
        return item

    def put(self, etag: str, png: bytes, meta: dict[str, Any]) -> None:
        if len(png) > self.max_bytes or etag in self._items:
            return
        self._items[etag] = CachedPng(png, meta)
        self.bytes += len(png)
        while self.bytes > self.max_bytes:
            _, old = self._items.popitem(last=False)
            self.bytes -= len(old.png)

    def __len__(self) -> int:
        return len(self._items)
