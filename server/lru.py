"""A bounded least-recently-used map that hands each evicted value to a callback (for GL
objects, their ``release``), shared by the render process's caches (its GPU caches bounded
in bytes: server/gpu/memory.py) and the web process's PNG cache (bounded in bytes, by a
weight per value).

Entries that ``pinned`` names (a GPU cache's: those the job in progress draws with) are
never evicted; a value that cannot fit beside them is not kept, and its caller still owns it."""

from __future__ import annotations

from collections import OrderedDict
from typing import Callable, Generic, Hashable, Iterator, TypeVar

V = TypeVar("V")


class LRU(Generic[V]):
    def __init__(
        self, capacity: int, on_evict: Callable[[Hashable, V], None] | None = None,
        weigh: Callable[[V], int] | None = None, pinned: Callable[[Hashable], bool] | None = None,
    ) -> None:
        # capacity bounds the total weight: entries by default, bytes with weigh=len (say).
        self.capacity = capacity
        self.on_evict = on_evict
        self.weigh = weigh or (lambda _value: 1)
        self.pinned = pinned or (lambda _key: False)
        self.total = 0
        self._items: OrderedDict[Hashable, V] = OrderedDict()

    def get(self, key: Hashable) -> V | None:
        value = self._items.get(key)
        if value is not None:
            self._items.move_to_end(key)
        return value

    def peek(self, key: Hashable) -> V | None:
        """The value, leaving the order as it is."""
        return self._items.get(key)

    def get_or_make(self, key: Hashable, make: Callable[[], V]) -> V:
        value = self.get(key)
        if value is None:
            value = make()
            self.put(key, value)
        return value

    def put(self, key: Hashable, value: V) -> bool:
        """Keep ``value``, evicting the least recently used unpinned entries to make room;
        False (nothing evicted, nothing kept) when even they all would not make enough."""
        if key in self._items:
            self.total -= self.weigh(self._items.pop(key))
        weight = self.weigh(value)
        held = sum(self.weigh(v) for k, v in self._items.items() if self.pinned(k))
        if held + weight > self.capacity:
            return False
        for old_key in list(self._items):
            if self.total + weight <= self.capacity:
                break
            if not self.pinned(old_key):
                old = self._items.pop(old_key)
                self.total -= self.weigh(old)
                if self.on_evict is not None:
                    self.on_evict(old_key, old)
        self._items[key] = value
        self.total += weight
        return True

    def pop(self, key: Hashable) -> V | None:
        value = self._items.pop(key, None)
        if value is not None:
            self.total -= self.weigh(value)
        return value

    def keys(self) -> list[Hashable]:
        return list(self._items)

    def __contains__(self, key: Hashable) -> bool:
        return key in self._items

    def __len__(self) -> int:
        return len(self._items)

    def __iter__(self) -> Iterator[Hashable]:
        return iter(list(self._items))


def release(_key, obj) -> None:
    obj.release()
