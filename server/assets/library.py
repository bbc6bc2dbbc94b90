"""One way in to every asset, uploaded (the store) or built in (``builtin:NAME``)."""

from __future__ import annotations

import os

import numpy as np

from server.assets import builtin
from server.assets.bump import height_to_normal
from server.assets.store import AssetStore, image_asset, unknown
from server.errors import ShadeplayError, invalid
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

    def put(self, kind: str, arrays: dict, meta: dict, owner: str | None = None) -> tuple[str, bool]:
        """Store an upload (content-addressed), ``owner``'s: its id, and whether it is new."""
        return self.store.put(kind, arrays, meta, owner=owner)

    def put_image(self, pixels, owner: str | None = None) -> tuple[str, bool]:
        """Store an image made here (a baked map: (H, W, 3) uint8, row 0 at the top) as an
        upload of it would be: its id, and whether it is new."""
        return self.put("image", *image_asset(pixels), owner=owner)

    def released(self) -> list[str]:
        """Uploads no owner holds, their files kept only because a stored job named them."""
        return self.store.owners.kept_for_jobs()

    def drop_released(self, asset_ids) -> int:
        """The files of those released uploads (:meth:`released`) no stored job needs any
        more, and their rows; returns how many went."""
        return self.store.owners.drop(asset_ids, self.store.remove)

    def visible_to(self, identity) -> Assets:
        """What ``identity`` (server.auth.identity.Identity) may see, with this interface:
        the built-ins, the uploads it owns and the shared ones; an admin sees every upload."""
        return Visible(self, identity)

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


class Visible(Assets):
    """The assets one caller (``identity``) may see; an admin sees all.  An upload
    it may not see is ``unknown`` here exactly as an id that was never stored, so a scene
    parsed with this view (server/scene/parse.py: check_assets) gets the one 422 of an
    unknown id, and a route the one 404.  The render processes read through the unscoped
    Assets: they resolve ids a scene was checked with, and need no identity."""

    def __init__(self, assets: Assets, identity) -> None:
        self.store, self._derived, self._all, self.identity = assets.store, assets._derived, assets, identity
        # Whose uploads are visible: None for an admin (every one).
        self.owner: str | None = None if identity.at_least("admin") else identity.name

    def can_see(self, asset_id: str) -> bool:
        if asset_id.startswith(builtin.BUILTIN):
            return builtin.kind_of(asset_id[len(builtin.BUILTIN):]) is not None
        # The file is looked for first: another process may have removed it (this one's
        # caches would still answer).
        if not self.store.exists(asset_id):
            return False
        return self.owner is None or self.store.owners.visible(asset_id, self.owner)

    def _visible(self, asset_id: str) -> str:
        if not self.can_see(asset_id):
            raise unknown(asset_id)
        return asset_id

    def put(self, kind: str, arrays: dict, meta: dict, owner: str | None = None) -> tuple[str, bool]:
        """Stored as this caller's (an admin's too)."""
        return self._all.put(kind, arrays, meta, owner=owner or self.identity.name)

    def claim(self, asset_id: str) -> None:
        """A map made for this caller by a render process (a trade-off's bake) is theirs."""
        if self.store.exists(asset_id):
            self.store.owners.add(asset_id, self.identity.name)

    def owns(self, asset_id: str) -> bool:
        return self.store.owners.owns(asset_id, self.identity.name)

    def delete(self, asset_id: str, in_use: bool) -> bool:
        """This caller stops owning a visible upload (an admin: every owner does); its file
        goes with its last owner unless a stored job needs it (``in_use``).  Returns whether
        the file went.  404 for a built-in; 403 for an upload the caller sees but does not own."""
        # The contract's 403; imported here, as only the web process deletes.
        from server.auth.http import forbidden

        self._visible(asset_id)
        if asset_id.startswith(builtin.BUILTIN):  # 404, as under auth off no operation answers 403
            raise ShadeplayError("unknown_asset", f"no uploaded asset {asset_id!r}: built-in assets cannot be deleted",
                                 status=404)
        if self.owner is not None and not self.owns(asset_id):
            raise forbidden(f"{asset_id} is shared with you, not yours: only its owners delete it")
        return self.store.owners.release(asset_id, self.owner, in_use, lambda: self.store.remove(asset_id))

    def ids(self) -> list[str]:
        """The uploads this caller may see: its own and the shared ones (an admin: all)."""
        if self.owner is None:
            return self.store.ids()
        return sorted(i for i in self.store.owners.visible_ids(self.owner) if self.store.exists(i))

    def meta(self, asset_id: str) -> dict:
        return self._all.meta(self._visible(asset_id))

    def described(self, asset_id: str) -> dict:
        """The metadata as GET /v1/assets/{id} answers it: with ``name``, what this caller
        calls an upload (their file name for it, else the name it was shared under), where
        there is one.  (Not in meta(): scenes read that, and need no name.)"""
        meta = self.meta(asset_id)
        if not asset_id.startswith(builtin.BUILTIN):
            name = self.store.owners.name_for(asset_id, self.owner)
            if name is not None:
                meta = dict(meta, name=name)
        return meta

    def _arrays(self, asset_id: str) -> dict:
        return self._all._arrays(self._visible(asset_id))

    def mesh(self, asset_id: str) -> TriangleMesh:
        return self._all.mesh(self._visible(asset_id))

    def require_named(self, value) -> None:
        """Every uploaded id (a ``sha256:`` string) anywhere in a decoded JSON request is
        one this caller may see, else the unknown id's 422 naming where it is.  For work
        checked now and run later on the unscoped Assets (an async grade)."""
        if self.owner is None:
            return
        for loc, asset_id in _asset_ids(value, []):
            if not self.can_see(asset_id):
                raise invalid(loc, f"no asset {asset_id!r}; upload it to POST /v1/assets first")


def _asset_ids(value, loc: list):
    if isinstance(value, str):
        if value.startswith("sha256:"):
            yield loc, value
    elif isinstance(value, dict):
        for k, v in value.items():
            yield from _asset_ids(v, loc + [k])
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _asset_ids(v, loc + [i])
