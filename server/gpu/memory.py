"""The one byte budget of a render process's GPU caches (SHADEPLAY_GPU_CACHE_MB).

Decision: textures, cubemaps, image-based lighting's levels, meshes and render
targets are entries of one least-recently-used cache bounded in bytes, not one cache per
kind bounded by count: a count let six 4096² cubemaps keep 5.8 GB in one process.  Each
entry's bytes are what was uploaded or allocated (``texture_bytes``, ``mesh_bytes``,
``target_bytes``); an evicted entry's GL objects are released at once, through the
release its cache gave (a mesh's takes its vertex arrays along).

What the job in progress draws with is pinned (never evicted under it: its textures are
bound, its buffers read).  An entry that cannot fit beside the pinned ones (a single one
larger than the whole cache, say) is used for its job and released when the job ends,
never kept, so that the total held between and during jobs never exceeds the limit.  (One
made outside any job, by a test calling the passes by hand, goes when the next job begins.)
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from typing import Callable, Hashable, Iterator, TypeVar

from server.lru import LRU

V = TypeVar("V")
# Bytes per texel component by moderngl dtype.
DTYPE_BYTES = {"f1": 1, "u1": 1, "i1": 1, "f2": 2, "u2": 2, "i2": 2, "f4": 4, "u4": 4, "i4": 4}


def stored_components(components: int) -> int:
    """Drivers store an RGB texture as RGBX (llvmpipe does: a 4096² RGB8 cubemap measured
    512 MiB of resident memory, 4 bytes a texel with its mipmaps)."""
    return 4 if components == 3 else components


def mip_texels(width: int, height: int, mipmaps: bool) -> int:
    """Texels of a level and, with ``mipmaps``, of its whole chain down to 1×1."""
    total, w, h = width * height, width, height
    while mipmaps and (w > 1 or h > 1):
        w, h = max(w // 2, 1), max(h // 2, 1)
        total += w * h
    return total


def texture_bytes(texture, faces: int = 1, mipmaps: bool = False) -> int:
    """A moderngl Texture's (faces=1) or TextureCube's (faces=6) bytes as uploaded."""
    w, h = texture.size
    per_texel = stored_components(texture.components) * DTYPE_BYTES[texture.dtype]
    return faces * mip_texels(w, h, mipmaps) * per_texel


def target_bytes(width: int, height: int, samples: int, color_bytes_per_texel: int) -> int:
    """A render target's attachments: colour and depth (4 bytes: 24-bit depth is stored in
    32, float depth is 32) at ``samples`` each, and the single-sampled resolve target."""
    layers = max(samples, 1)
    resolve = width * height * color_bytes_per_texel if samples else 0
    return width * height * layers * (color_bytes_per_texel + 4) + resolve


@dataclass
class _Entry:
    value: object
    nbytes: int
    release: Callable[[object], None]


class GpuCache:
    """Entries keyed (kind, key): "texture", "mesh", "environment", "target"."""

    def __init__(self, limit_bytes: int, max_entries: dict[str, int] | None = None) -> None:
        self.limit = int(limit_bytes)
        # A bound on the count of a kind too, where many tiny entries would pile up GL objects.
        self.max_entries = max_entries or {}
        self._lru: LRU[_Entry] = LRU(self.limit, self._evict, weigh=lambda e: e.nbytes, pinned=self._is_pinned)
        self._pinned: set[Hashable] = set()
        self._transient: list[_Entry] = []
        self._depth = 0
        self.evicted = 0  # entries released to make room
        self.not_kept = 0  # entries used by one job only: larger than the room beside its pins

    @property
    def total(self) -> int:
        """Bytes held now (the transient entries of the job in progress are not held)."""
        return self._lru.total

    def _is_pinned(self, key: Hashable) -> bool:
        return key in self._pinned

    def _evict(self, _key, entry: _Entry) -> None:
        self.evicted += 1
        entry.release(entry.value)

    def _release_transient(self) -> None:
        transient, self._transient = self._transient, []
        for entry in transient:
            entry.release(entry.value)

    @contextlib.contextmanager
    def job(self) -> Iterator[None]:
        """A job's span: what it touches stays until it ends; what it could not keep goes then."""
        if self._depth == 0:
            self._release_transient()  # made outside any job (by hand, in a test): used by now
        self._depth += 1
        try:
            yield
        finally:
            self._depth -= 1
            if self._depth == 0:
                self._pinned.clear()
                self._release_transient()

    def get_or_make(
        self, kind: str, key: Hashable, make: Callable[[], V], nbytes: Callable[[V], int], release: Callable[[V], None]
    ) -> V:
        full = (kind, key)
        entry = self._lru.get(full)
        if entry is None:
            value = make()
            entry = _Entry(value, int(nbytes(value)), release)
            if not self._lru.put(full, entry):
                self.not_kept += 1
                self._transient.append(entry)  # outside a job: until the next one begins
                return value
            self._trim(kind, full)
        if self._depth:
            self._pinned.add(full)
        return entry.value

    def _trim(self, kind: str, new: Hashable) -> None:
        most = self.max_entries.get(kind)
        if most is None:
            return
        for full in self._lru.keys():
            if self.count(kind) <= most:
                break
            if full[0] == kind and full != new and not self._is_pinned(full):
                self.evicted += 1
                self.pop(*full)

    def pop(self, kind: str, key: Hashable) -> None:
        """Release an entry now (a linked one whose owner went)."""
        entry = self._lru.pop((kind, key))
        if entry is not None:
            entry.release(entry.value)

    def values(self, kind: str) -> dict[Hashable, object]:
        """The values held of a kind, by key (the order left as it is)."""
        return {k[1]: self._lru.peek(k).value for k in self._lru.keys() if k[0] == kind}

    def keys(self, kind: str) -> list[Hashable]:
        return [k for (what, k) in self._lru.keys() if what == kind]

    def count(self, kind: str) -> int:
        return len(self.keys(kind))

    def bytes_of(self, kind: str) -> int:
        return sum(self._lru.peek(k).nbytes for k in self._lru.keys() if k[0] == kind)

    def __contains__(self, full_key) -> bool:
        return full_key in self._lru
