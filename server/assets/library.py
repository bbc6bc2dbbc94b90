"""One way in to every asset, uploaded (the store) or built in (``builtin:NAME``)."""

from __future__ import annotations

import os

import numpy as np

from server.assets import builtin
from server.assets.bump import height_to_normal
from server.assets.store import AssetStore, image_asset, unknown
from server.geometry.primitives import TriangleMesh
from server.lru import LRU


DERIVED_BYTES = 128 * 1024 * 1024


class Assets:
    """The routes' and renderers' one door to assets: built-ins, and the store's uploads."""

    def __init__(self, store: AssetStore) -> None:
        self.store = store
        # Derived maps (a bump map's normals), bounded by bytes like the store's cache.
        self._derived: LRU[np.ndarray] = LRU(DERIVED_BYTES, weigh=lambda a: a.nbytes)

    @property
    def root(self) -> str:
        """The store's directory, absolute: where a CPU worker writes an upload or a bake
        (server/assets/upload.py) and where the free-space floor is measured."""
        return os.path.abspath(self.store.root)

    def put(self, kind: str, arrays: dict, meta: dict) -> tuple[str, bool]:
        """Store an upload (content-addressed): its id, and whether it is new."""
        return self.store.put(kind, arrays, meta)

    def put_image(self, pixels) -> tuple[str, bool]:
        """Store an image made here (a baked map: (H, W, 3) uint8, row 0 at the top) as an
        upload of it would be: its id, and whether it is new."""
        return self.put("image", *image_asset(pixels))

    def ids(self) -> list[str]:
        """The uploaded assets' ids."""
        return self.store.ids()

    def meta(self, asset_id: str) -> dict:
        if asset_id.startswith(builtin.BUILTIN):
            name = asset_id[len(builtin.BUILTIN):]
            kind = builtin.kind_of(name)
            if kind is None:
                raise unknown(asset_id)
            meta = {"id": asset_id, "kind": kind, "builtin": True}
            if kind == "image":
                h, w = builtin.IMAGES[name]().shape[:2]
                meta.update(width=w, height=h)
            elif kind == "cubemap":
                meta.update(face_size=builtin.CUBEMAPS[name]().shape[1])
            else:
                mesh = self.mesh(asset_id)
                meta.update(vertices=len(mesh.positions), faces=mesh.face_count, has_uvs=mesh.has_uvs)
            return meta
        return self.store.meta(asset_id)

    def _arrays(self, asset_id: str) -> dict:
        return self.store.load(asset_id)[1]

    def image(self, asset_id: str) -> np.ndarray:
        if asset_id.startswith(builtin.BUILTIN):
            return builtin.IMAGES[asset_id[len(builtin.BUILTIN):]]()
        return self._arrays(asset_id)["pixels"]

    def cubemap(self, asset_id: str) -> np.ndarray:
        if asset_id.startswith(builtin.BUILTIN):
            return builtin.CUBEMAPS[asset_id[len(builtin.BUILTIN):]]()
        return self._arrays(asset_id)["faces"]

    def mesh(self, asset_id: str) -> TriangleMesh:
        if asset_id == "builtin:teapot":
            from server.geometry.teapot import teapot

            return teapot()
        a = self._arrays(asset_id)
        uvs = a["uvs"].astype(np.float64) if "uvs" in a else None
        return TriangleMesh(a["positions"].astype(np.float64), a["normals"].astype(np.float64), a["indices"], uvs)

    def normal_from_height(self, asset_id: str, strength: float) -> np.ndarray:
        """The bump map converted once per (map, strength) and kept."""
        return self._derived.get_or_make((asset_id, strength), lambda: height_to_normal(self.image(asset_id), strength))
