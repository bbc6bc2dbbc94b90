"""Textures and cubemaps of the assets a scene uses, uploaded once per render process.

2D images are uploaded bottom row first, so that v = 0 is the bottom of the picture (the
OBJ/OpenGL UV convention); cube faces are uploaded as they are (OpenGL's cube-map
convention, row 0 first).  Both are mipmapped with trilinear filtering; 2D textures repeat.
They are entries of the render process's byte-bounded GPU cache (server/gpu/memory.py),
each weighed by its texels, faces and mip chain.
"""

from __future__ import annotations

import moderngl
import numpy as np

from server.gpu.memory import GpuCache, texture_bytes

KIND = "texture"


def _release(texture) -> None:
    texture.release()


class TextureCache:
    def __init__(self, ctx: moderngl.Context, cache: GpuCache) -> None:
        self.ctx = ctx
        self.cache = cache

    def _keep(self, key: tuple, make, faces: int = 1, mipmaps: bool = True):
        return self.cache.get_or_make(KIND, key, make, lambda t: texture_bytes(t, faces, mipmaps), _release)

    def _texture_2d(self, pixels: np.ndarray) -> moderngl.Texture:
        h, w = pixels.shape[:2]
        data = np.ascontiguousarray(pixels[::-1, :, :3], dtype=np.uint8)
        tex = self.ctx.texture((w, h), 3, data, alignment=1)  # the array itself: no copy of it
        tex.build_mipmaps()
        tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        tex.repeat_x = tex.repeat_y = True
        return tex

    def image(self, assets, asset_id: str) -> moderngl.Texture:
        return self._keep(("image", asset_id), lambda: self._texture_2d(assets.image(asset_id)))

    def adopt(self, asset_id: str, pixels: np.ndarray) -> moderngl.Texture:
        """An image made in this process (a baked map) under its asset id, with no store read."""
        return self._keep(("image", asset_id), lambda: self._texture_2d(pixels))

    def bump_normals(self, assets, asset_id: str, strength: float) -> moderngl.Texture:
        return self._keep(
            ("bump", asset_id, strength), lambda: self._texture_2d(assets.normal_from_height(asset_id, strength))
        )

    def constant(self, rgb) -> moderngl.Texture:
        """A 1×1 float texture of one colour: a dialect's sampler the scene gives no map."""
        key = tuple(float(c) for c in rgb)
        return self._keep(
            ("color", key), lambda: self.ctx.texture((1, 1), 3, np.asarray(key, dtype="f4").tobytes(), dtype="f4"), mipmaps=False
        )

    def cubemap(self, assets, asset_id: str) -> moderngl.TextureCube:
        def make():
            faces = np.ascontiguousarray(assets.cubemap(asset_id), dtype=np.uint8)
            size = faces.shape[1]
            tex = self.ctx.texture_cube((size, size), 3, faces, alignment=1)  # no copy: 288 MiB at 4096²
            tex.build_mipmaps()
            tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
            return tex

        return self._keep(("cube", asset_id), make, faces=6)

    def __len__(self) -> int:
        return self.cache.count(KIND)

    def __contains__(self, key: tuple) -> bool:
        return (KIND, key) in self.cache
