"""Vertex buffers of the meshes a scene uses, uploaded once per render process.

Only the attributes the program reads are uploaded: UVs when a texture is sampled,
tangents when a tangent-space normal map is, face centres for flat shading.  Meshes are
entries of the render process's byte-bounded GPU cache (server/gpu/memory.py), weighed
by their vertex and index buffers.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from server.geometry.primitives import TriangleMesh, build
from server.geometry.tangents import vertex_tangents
from server.gpu.memory import GpuCache

KIND = "mesh"


@dataclass
class GpuMesh:
    buffers: dict[str, tuple[moderngl.Buffer, str]]  # attribute name -> (buffer, format)
    index_buffer: moderngl.Buffer | None
    vertex_count: int  # vertices drawn (indices when indexed)
    face_count: int
    # With UVs: their bounding box ((u0, v0), (u1, v1)) and the triangles' total area in UV
    # space, for baking (server/gpu/bake.py: which UV tiles to draw, whether UVs overlap).
    uv_bounds: tuple[tuple[float, float], tuple[float, float]] | None = None
    uv_area: float = 0.0

    @property
    def nbytes(self) -> int:
        index = self.index_buffer.size if self.index_buffer is not None else 0
        return sum(b.size for b, _ in self.buffers.values()) + index

    def release(self) -> None:
        for b, _ in self.buffers.values():
            b.release()
        if self.index_buffer is not None:
            self.index_buffer.release()


def _f4(a: np.ndarray) -> bytes:
    return np.ascontiguousarray(a, dtype="f4").tobytes()


def upload(ctx: moderngl.Context, mesh: TriangleMesh, flat: bool, uv: bool = False, tangents: bool = False) -> GpuMesh:
    if flat:
        # Unindexed: each corner carries its triangle's normal and centre.
        corners = mesh.positions[mesh.indices].reshape(-1, 3)
        normals = np.repeat(mesh.face_normals(), 3, axis=0)
        centers = np.repeat(mesh.face_centers(), 3, axis=0)
        buffers = {
            "a_position": (ctx.buffer(_f4(corners)), "3f"),
            "a_normal": (ctx.buffer(_f4(normals)), "3f"),
            "a_face_center": (ctx.buffer(_f4(centers)), "3f"),
        }
        return GpuMesh(buffers, None, corners.shape[0], mesh.face_count)
    buffers = {
        "a_position": (ctx.buffer(_f4(mesh.positions)), "3f"),
        "a_normal": (ctx.buffer(_f4(mesh.normals)), "3f"),
    }
    uv_bounds, uv_area = None, 0.0
    if uv and mesh.uvs is not None:
        buffers["a_uv"] = (ctx.buffer(_f4(mesh.uvs)), "2f")
        uv_bounds = (tuple(mesh.uvs.min(axis=0).tolist()), tuple(mesh.uvs.max(axis=0).tolist()))
        a, b, c = (mesh.uvs[mesh.indices[:, i]] for i in range(3))
        e, f = b - a, c - a
        uv_area = float(0.5 * np.abs(e[:, 0] * f[:, 1] - e[:, 1] * f[:, 0]).sum())
    if tangents and mesh.uvs is not None:
        buffers["a_tangent"] = (ctx.buffer(_f4(vertex_tangents(mesh))), "4f")
    ibo = ctx.buffer(np.ascontiguousarray(mesh.indices, dtype="u4").tobytes())
    return GpuMesh(buffers, ibo, mesh.indices.size, mesh.face_count, uv_bounds, uv_area)


class MeshCache:
    """Uploaded meshes in the GPU cache, keyed by the mesh's scene JSON and the buffers."""

    def __init__(self, ctx: moderngl.Context, cache: GpuCache, assets=None) -> None:
        self.ctx, self.cache, self.assets = ctx, cache, assets
        self.on_evict = None  # called with a mesh's key before its buffers are released

    def _releaser(self, key):
        def release(mesh: GpuMesh) -> None:
            if self.on_evict is not None:
                self.on_evict(key)
            mesh.release()

        return release

    def get(self, mesh_spec, flat: bool, uv: bool = False, tangents: bool = False) -> tuple[tuple, GpuMesh]:
        key = (mesh_spec.model_dump_json(), flat, uv, tangents)
        make = lambda: upload(self.ctx, build(mesh_spec, self.assets), flat, uv, tangents)  # noqa: E731
        return key, self.cache.get_or_make(KIND, key, make, lambda m: m.nbytes, self._releaser(key))

    def uploaded(self) -> dict[tuple, GpuMesh]:
        """The meshes held, by key (for the tests: which buffers an upload made)."""
        return self.cache.values(KIND)

    def __len__(self) -> int:
        return self.cache.count(KIND)

    def __contains__(self, key: tuple) -> bool:
        return (KIND, key) in self.cache
