"""Uploaded bytes -> an asset's normalised arrays, or a 4xx naming what is wrong.

Meshes go through trimesh (OBJ, PLY, STL, GLB), images through Pillow (PNG and JPEG only,
with its decompression-bomb check and the configured side limit applied from the header,
before any pixel is decoded).  Nothing here touches the store: a rejected upload cannot
leave anything behind.
"""

from __future__ import annotations

import io
import warnings

import numpy as np
from PIL import Image

from server.errors import ShadeplayError

MESH_FORMATS = {"obj", "ply", "stl", "glb"}
IMAGE_FORMATS = {"png": "PNG", "jpg": "JPEG", "jpeg": "JPEG"}
CUBE_FACES = ("px", "nx", "py", "ny", "pz", "nz")  # GL_TEXTURE_CUBE_MAP_POSITIVE_X + i


def _bad(message: str, loc: list | None = None, status: int = 422, kind: str = "invalid_asset") -> ShadeplayError:
    return ShadeplayError(kind, message, status=status, loc=loc)


def extension(filename: str | None) -> str:
    name = (filename or "").lower()
    return name.rsplit(".", 1)[-1] if "." in name else ""


# --- meshes ---------------------------------------------------------------------


def check_gltf_nodes(data: bytes, field: str) -> None:
    """glTF requires the node hierarchy to be a set of disjoint strict trees: no node is
    its own ancestor and none has two parents.  A file breaking that is refused before
    any loader walks it."""
    import json
    import struct

    if len(data) < 20 or data[:4] != b"glTF":
        raise _bad(f"{field}: not a binary glTF (GLB) file", [field])
    length, kind = struct.unpack_from("<I4s", data, 12)
    if kind != b"JSON" or 20 + length > len(data):
        raise _bad(f"{field}: the GLB has no readable JSON chunk", [field])
    try:
        doc = json.loads(data[20:20 + length])
    except (ValueError, RecursionError):
        raise _bad(f"{field}: the GLB's JSON chunk does not parse", [field]) from None
    nodes = doc.get("nodes", []) if isinstance(doc, dict) else []
    if not isinstance(nodes, list):
        raise _bad(f"{field}: glTF 'nodes' is not a list", [field])
    parent: dict[int, int] = {}
    for i, node in enumerate(nodes):
        children = node.get("children", []) if isinstance(node, dict) else []
        for c in children if isinstance(children, list) else []:
            if not isinstance(c, int) or not 0 <= c < len(nodes):
                raise _bad(f"{field}: glTF node {i} has a child {c!r} that is not a node", [field])
            if c in parent or c == i:
                raise _bad(f"{field}: glTF node {c} has more than one parent or is its own child: the node graph must be a tree", [field])
            parent[c] = i
    for start in range(len(nodes)):
        seen, n = set(), start
        while n in parent:
            if n in seen:
                raise _bad(f"{field}: the glTF node graph has a cycle through node {n}", [field])
            seen.add(n)
            n = parent[n]


def read_mesh(data: bytes, fmt: str, max_faces: int, field: str = "file") -> tuple[dict, dict]:
    import trimesh

    if fmt not in MESH_FORMATS:
        raise _bad(f"{field}: mesh format {fmt!r} is not accepted; use one of {sorted(MESH_FORMATS)}", [field])
    if fmt == "glb":
        check_gltf_nodes(data, field)
    try:
        loaded = trimesh.load(io.BytesIO(data), file_type=fmt, process=False, force="scene" if fmt == "glb" else None)
        if isinstance(loaded, trimesh.Scene):
            meshes = list(loaded.dump()) if loaded.geometry else []
            if not meshes:
                raise ValueError("the file holds no triangles")
            mesh = trimesh.util.concatenate(meshes) if len(meshes) > 1 else meshes[0]
        else:
            mesh = loaded
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
        faces = np.asarray(mesh.faces, dtype=np.int64)
    except ShadeplayError:
        raise
    except RecursionError:
        raise _bad(f"{field}: the mesh's node graph is nested too deeply (or recursive)", [field]) from None
    except Exception as exc:  # trimesh raises many kinds on malformed files
        raise _bad(f"{field}: could not read the {fmt.upper()} mesh: {type(exc).__name__}: {exc}"[:300], [field]) from None
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
        raise _bad(f"{field}: the mesh has no triangles", [field])
    if len(faces) > max_faces:
        raise _bad(f"{field}: the mesh has {len(faces)} triangles, over the limit of {max_faces} (SHADEPLAY_MAX_MESH_FACES)",
                   [field], status=413, kind="too_large")
    if not np.isfinite(vertices).all():
        bad = int((~np.isfinite(vertices)).any(axis=1).sum())
        raise _bad(f"{field}: {bad} vertices have NaN or infinite coordinates", [field])
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise _bad(f"{field}: face indices must lie in [0, {len(vertices) - 1}]; found {faces.min()}..{faces.max()}", [field])
    try:
        given = mesh.vertex_normals
    except Exception:  # trimesh could not compute them (degenerate faces): ours will do
        given = None
    normals = _vertex_normals(vertices, faces, given)
    uvs = None
    visual = getattr(mesh, "visual", None)
    uv = getattr(visual, "uv", None) if visual is not None else None
    if uv is not None and len(uv) == len(vertices) and np.isfinite(uv).all():
        uvs = np.asarray(uv, dtype=np.float32)
    arrays = {
        "positions": vertices.astype(np.float32),
        "normals": normals.astype(np.float32),
        "indices": faces.astype(np.uint32),
    }
    if uvs is not None:
        arrays["uvs"] = uvs
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    meta = {"vertices": len(vertices), "faces": len(faces), "has_uvs": uvs is not None,
            "bounds": [lo.tolist(), hi.tolist()]}
    return arrays, meta


def _vertex_normals(vertices: np.ndarray, faces: np.ndarray, given) -> np.ndarray:
    """The file's normals (trimesh computes them when the file has none), with any of zero
    length or not finite replaced by the area-weighted normal of the faces around it; the
    rest are made unit length.  A vertex no face touches gets +z."""
    fn = np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]], vertices[faces[:, 2]] - vertices[faces[:, 0]])
    acc = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(acc, faces[:, k], fn)
    if given is not None:
        given = np.asarray(given, dtype=np.float64)
        if given.shape == vertices.shape:
            good = np.isfinite(given).all(axis=1, keepdims=True) & (np.linalg.norm(np.nan_to_num(given), axis=1, keepdims=True) > 1e-12)
            acc = np.where(good, np.nan_to_num(given), acc)
    length = np.linalg.norm(acc, axis=1, keepdims=True)
    return np.where(length > 1e-30, acc / np.maximum(length, 1e-300), [[0.0, 0.0, 1.0]])


# --- images ---------------------------------------------------------------------


def read_image(data: bytes, field: str, max_side: int) -> np.ndarray:
    """(H, W, 3) uint8, row 0 at the top of the picture."""
    Image.MAX_IMAGE_PIXELS = max_side * max_side
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            img = Image.open(io.BytesIO(data), formats=["PNG", "JPEG"])
            w, h = img.size
            if w > max_side or h > max_side:
                raise _bad(f"{field}: the image is {w}×{h}, over the side limit of {max_side} (SHADEPLAY_MAX_TEXTURE_SIDE)",
                           [field], status=413, kind="too_large")
            img.load()
            pixels = np.asarray(img.convert("RGB"), dtype=np.uint8)
    except ShadeplayError:
        raise
    except (Image.DecompressionBombError, Image.DecompressionBombWarning):
        raise _bad(f"{field}: the image declares more pixels than the limit of {max_side}² allows", [field],
                   status=413, kind="too_large") from None
    except Exception as exc:  # Pillow: UnidentifiedImageError, truncated data (OSError), ...
        raise _bad(f"{field}: not a readable PNG or JPEG image ({type(exc).__name__}: {exc})"[:300], [field]) from None
    return pixels


def read_cubemap_faces(faces: dict[str, bytes], max_side: int) -> np.ndarray:
    missing = [f for f in CUBE_FACES if f not in faces]
    extra = sorted(set(faces) - set(CUBE_FACES))
    if missing or extra:
        raise _bad(f"a cubemap needs six faces named {', '.join(CUBE_FACES)}; missing {missing}, unexpected {extra}", ["faces"])
    images = [read_image(faces[f], f, max_side) for f in CUBE_FACES]
    for name, img in zip(CUBE_FACES, images):
        if img.shape[0] != img.shape[1]:
            raise _bad(f"{name}: a cube face must be square; it is {img.shape[1]}×{img.shape[0]}", [name])
    size = images[0].shape[0]
    for name, img in zip(CUBE_FACES, images):
        if img.shape[0] != size:
            raise _bad(f"{name}: all faces must have the same size; px is {size}², {name} is {img.shape[0]}²", [name])
    return np.stack(images)


def split_cross(img: np.ndarray, field: str = "file") -> np.ndarray:
    """A horizontal cross (4s × 3s): row 1 holds −X +Z +X −Z, +Y above +Z, −Y below.
    Cut straight out, the cells are OpenGL's faces as they are (docs/scene.md)."""
    h, w = img.shape[:2]
    if w * 3 != h * 4:
        raise _bad(f"{field}: a horizontal-cross cubemap is 4:3 (4s × 3s pixels); this image is {w}×{h}", [field])
    s = h // 3
    cell = lambda col, row: img[row * s:(row + 1) * s, col * s:(col + 1) * s]  # noqa: E731
    return np.stack([cell(2, 1), cell(0, 1), cell(1, 0), cell(1, 2), cell(1, 1), cell(3, 1)])
