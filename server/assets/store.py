"""Content-addressed asset storage on disk.

An asset is a few numpy arrays in its normalised form (what the renderer uses) plus a
little metadata.  Its id is ``sha256:<hex>`` of that normalised content, so the same mesh
or image uploaded twice — in any file format that decodes to the same arrays — has one id.
Each asset is one ``<hex>.npz`` file, its arrays deflated (an image or cubemap is
stored as its 8-bit pixels, compressed: a 344 KiB cubemap upload once stored 288 MiB as
raw pixels), written to a temporary file in the same directory and renamed into place: a
crash or a full disk leaves either the whole asset or nothing.  np.load reads it exactly.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from server.assets.owners import Owners
from server.errors import ShadeplayError
from server.lru import LRU

PREFIX = "sha256:"
TEMP_PREFIXES = (".upload-", ".body-")  # a write in progress; an upload's body for a CPU worker
STALE_S = 3600.0


# Pixel arrays are stored as their 2-D difference (each texel less its upper and left
# neighbours, plus the upper-left: mod 256), which deflate then shrinks as PNG's filters
# let it: a ramp PNG of 2 KB stored 95 KB as raw pixels deflated (48×), 2 KB as differences.
DIFFERENCED = "@d2"


def difference(a: np.ndarray) -> np.ndarray:
    """(…, H, W, C) uint8 -> its 2-D difference, mod 256 (exactly invertible: undifference)."""
    d = a.copy()
    d[..., 1:, :, :] -= a[..., :-1, :, :]
    d[..., :, 1:, :] -= d[..., :, :-1, :].copy()
    return d


def undifference(d: np.ndarray) -> np.ndarray:
    return np.cumsum(np.cumsum(d, axis=-2, dtype=np.uint8), axis=-3, dtype=np.uint8)


def _pixels(a: np.ndarray) -> bool:
    return a.dtype == np.uint8 and a.ndim >= 3 and a.shape[-1] in (3, 4)


def content_id(kind: str, arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256(kind.encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"|{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return PREFIX + h.hexdigest()


def image_asset(pixels: np.ndarray) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """An image's arrays and metadata as the store keeps them: (H, W, 3) uint8, its size."""
    return {"pixels": pixels}, {"width": int(pixels.shape[1]), "height": int(pixels.shape[0])}


def cubemap_asset(faces: np.ndarray) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """A cubemap's arrays and metadata: (6, S, S, 3) uint8 faces, their side."""
    return {"faces": faces}, {"face_size": int(faces.shape[1])}


def too_large_stored(size: int, max_bytes: int) -> ShadeplayError:
    return ShadeplayError("too_large", f"file: stored, the decoded upload would take {size} bytes, over the limit of "
                          f"{max_bytes} bytes for a file of its size ({AMPLIFICATION}× the upload, or "
                          f"{FLOOR_BYTES // (1024 * 1024)} MiB); send a smaller image or mesh", status=413, loc=["file"])


# Stored bytes per uploaded byte, at most (or FLOOR_BYTES, for small files): what an
# upload can cost the disk.  Measured worst among real content: 19× (a noisy JPEG at quality 10).
AMPLIFICATION = 32
FLOOR_BYTES = 4 * 1024 * 1024


def stored_limit(uploaded: int) -> int:
    return max(AMPLIFICATION * uploaded, FLOOR_BYTES)


def unknown(asset_id: str, loc: list | None = None) -> ShadeplayError:
    return ShadeplayError("unknown_asset", f"no asset {asset_id!r}: upload it to POST /v1/assets first", status=404 if loc is None else 422, loc=loc)


CACHE_BYTES = 256 * 1024 * 1024  # decoded assets a process keeps in memory


def _array_bytes(entry: tuple[dict, dict[str, np.ndarray]]) -> int:
    return sum(a.nbytes for a in entry[1].values())


class AssetStore:
    def __init__(self, root: str | Path, cache_bytes: int = CACHE_BYTES) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        self._clear_stale()
        # Bounded by bytes, not count: 32 decoded 4096² cubemaps were 1.7 GB of a render
        # process (a texture, once on the GPU, is read from here again only when evicted there).
        self._cache: LRU[tuple[dict, dict[str, np.ndarray]]] = LRU(cache_bytes, weigh=_array_bytes)
        self._meta: LRU[dict] = LRU(1024)
        self.owners = Owners(self.root)

    def _clear_stale(self) -> None:
        """Temporary files a killed process left (a write's, an upload body's): an hour old,
        no live write of any replica sharing the directory still owns them."""
        cutoff = time.time() - STALE_S
        for p in self.root.glob(".*-*"):
            if p.name.startswith(TEMP_PREFIXES):
                with contextlib.suppress(OSError):
                    if p.stat().st_mtime < cutoff:
                        p.unlink()

    def _path(self, asset_id: str) -> Path:
        if not asset_id.startswith(PREFIX):
            raise unknown(asset_id)
        hexpart = asset_id[len(PREFIX):]
        if len(hexpart) != 64 or any(c not in "0123456789abcdef" for c in hexpart):
            raise unknown(asset_id)
        return self.root / f"{hexpart}.npz"

    def put(self, kind: str, arrays: dict[str, np.ndarray], meta: dict[str, Any],
            max_bytes: int | None = None, owner: str | None = None, shared: bool = False,
            name: str | None = None) -> tuple[str, bool]:
        """Store; returns (id, created).  Storing existing content again changes nothing but
        its owners.  ``max_bytes``: a file that would be larger is not kept (413: the upload's
        amplification bound, docs/uploads.md).  ``owner`` (with ``shared``, and ``name``: the
        file name they uploaded it under) owns it once it is stored (server/assets/owners.py)."""
        for key, a in arrays.items():  # ingest's checks make this unreachable from input
            if a.dtype.kind == "f" and not np.isfinite(a).all():
                raise ValueError(f"refusing to store non-finite values in {kind} array {key}")
        asset_id = content_id(kind, arrays)  # of the arrays themselves: ids never depend on the file format
        path = self._path(asset_id)
        meta = dict(meta, id=asset_id, kind=kind)
        created = not path.exists()
        if created:
            self._write(path, arrays, meta, max_bytes)
        if owner is not None:
            self.owners.add(asset_id, owner, shared, name)
            # A last owner's delete in another process may have removed the file before
            # this owner was recorded (never after: it would have seen this owner).
            if not path.exists():
                self._write(path, arrays, meta, max_bytes)
                created = True
        return asset_id, created

    @staticmethod
    def _write(path: Path, arrays: dict[str, np.ndarray], meta: dict[str, Any], max_bytes: int | None) -> None:
        payload = {(name + DIFFERENCED if _pixels(a) else name): (difference(a) if _pixels(a) else a)
                   for name, a in arrays.items()}
        payload["_meta"] = np.frombuffer(json.dumps(meta, allow_nan=False).encode(), dtype=np.uint8)
        fd, tmp = tempfile.mkstemp(prefix=".upload-", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez_compressed(f, **payload)  # deflated; np.load reads it exactly
                f.flush()
                size = f.tell()
                if max_bytes is not None and size > max_bytes:
                    raise too_large_stored(size, max_bytes)
                os.fsync(f.fileno())
            os.replace(tmp, path)  # atomic on POSIX: the asset appears whole or not at all
        except BaseException:  # ENOSPC included: the temporary file goes, nothing half-written stays
            Path(tmp).unlink(missing_ok=True)
            raise

    def exists(self, asset_id: str) -> bool:
        try:
            return self._path(asset_id).exists()
        except ShadeplayError:
            return False

    def _existing(self, asset_id: str) -> Path:
        path = self._path(asset_id)
        if not path.exists():
            raise unknown(asset_id)
        return path

    @staticmethod
    def _read_meta(z, path: Path) -> dict:
        meta = json.loads(bytes(z["_meta"]).decode())
        meta["bytes"] = path.stat().st_size
        return meta

    def load(self, asset_id: str) -> tuple[dict, dict[str, np.ndarray]]:
        hit = self._cache.get(asset_id)
        if hit is not None:
            return hit
        path = self._existing(asset_id)
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files if k != "_meta"}
            meta = self._read_meta(z, path)
        for k in [k for k in arrays if k.endswith(DIFFERENCED)]:  # back to the pixels, exactly
            arrays[k[:-len(DIFFERENCED)]] = undifference(arrays.pop(k))
        self._cache.put(asset_id, (meta, arrays))
        return meta, arrays

    def meta(self, asset_id: str) -> dict:
        """The metadata alone: validating a scene must not read a 20 MiB mesh into the web
        process (np.load reads an .npz member only when it is asked for)."""
        hit = self._cache.get(asset_id)
        if hit is not None:
            return hit[0]
        cached = self._meta.get(asset_id)
        if cached is not None:
            return cached
        path = self._existing(asset_id)
        with np.load(path, allow_pickle=False) as z:
            meta = self._read_meta(z, path)
        self._meta.put(asset_id, meta)
        return meta

    def ids(self) -> list[str]:
        return sorted(PREFIX + p.stem for p in self.root.glob("*.npz"))

    def remove(self, asset_id: str) -> None:
        """The asset's file goes (the owners table decides when: :meth:`Owners.release`);
        this process's caches forget it."""
        self._path(asset_id).unlink(missing_ok=True)
        self._cache.pop(asset_id)
        self._meta.pop(asset_id)
