"""Uploaded bytes -> an asset's normalised arrays, or a 4xx naming what is wrong.

Meshes go through trimesh (OBJ, PLY, STL, GLB) and are checked on the float32 values the
store keeps (docs/uploads.md); images go through Pillow's PNG and JPEG parsers, their
declared size checked against the side limit from the header, before any pixel is
decoded.  Messages are written here for the student: a library's exception text (class
names, reprs) is logged, never sent.  Nothing here touches the store: a rejected upload
cannot leave anything behind.
"""

from __future__ import annotations

import io
import json
import logging

import numpy as np
from PIL import JpegImagePlugin, PngImagePlugin

from server.errors import ShadeplayError

log = logging.getLogger("shadeplay.assets")

MESH_FORMATS = {"obj", "ply", "stl", "glb"}
IMAGE_FORMATS = {"png": "PNG", "jpg": "JPEG", "jpeg": "JPEG"}
CUBE_FACES = ("px", "nx", "py", "ny", "pz", "nz")  # GL_TEXTURE_CUBE_MAP_POSITIVE_X + i

# The bounds on uploaded meshes (docs/uploads.md): those of scene numbers (docs/numerics.md).
COORD_BOUND = 1e9
MIN_EXTENT = 1e-9
ZERO_NORMAL = 1e-12  # a given normal shorter than this has no direction: recomputed
UNIT_TOLERANCE = 1e-3  # one whose length is off 1 by more is counted as renormalised
# A glTF's nodes, and how deep they nest: trimesh spends ~0.3 ms a node (20,000: 6-8 s of a
# CPU worker), and a model's hierarchy is tens of levels deep (a skeleton), not thousands.
MAX_GLTF_NODES = 50_000
MAX_GLTF_DEPTH = 1_000

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
JPEG_SIGNATURE = b"\xff\xd8\xff"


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
            if not isinstance(c, int) or isinstance(c, bool) or not 0 <= c < len(nodes):
                raise _bad(f"{field}: glTF node {i} has a child {json.dumps(c)[:40]} that is not a node index", [field])
            if c in parent or c == i:
                raise _bad(f"{field}: glTF node {c} has more than one parent or is its own child: the node graph must be a tree", [field])
            parent[c] = i
    if len(nodes) > MAX_GLTF_NODES:
        raise _bad(f"{field}: the glTF file has {len(nodes)} nodes, over the limit of {MAX_GLTF_NODES}; merge its "
                   "meshes before exporting", [field], status=413, kind="too_large")
    cycle, depth = walk_tree(parent, len(nodes))
    if cycle is not None:
        raise _bad(f"{field}: the glTF node graph has a cycle through node {cycle}", [field])
    if depth > MAX_GLTF_DEPTH:
        raise _bad(f"{field}: the glTF node hierarchy is {depth} levels deep, over the limit of {MAX_GLTF_DEPTH}; "
                   "flatten it before exporting", [field], status=413, kind="too_large")


def walk_tree(parent: dict[int, int], count: int, steps: list | None = None) -> tuple[int | None, int]:
    """(a node on a cycle of the parent links or None, the deepest node's depth): one pass,
    each node visited once (walking from every node to its root was quadratic on a chain:
    20,000 nodes, 34 s).  ``steps``, when given, gets the number of links followed."""
    ON_PATH, DONE = 1, 2
    state = bytearray(count)
    depth = [0] * count
    followed = deepest = 0
    for start in range(count):
        path, n = [], start
        while n is not None and not state[n]:
            state[n] = ON_PATH
            path.append(n)
            n = parent.get(n)
            followed += 1
        if n is not None and state[n] == ON_PATH:  # came back to this walk's own path
            return n, deepest
        d = depth[n] + 1 if n is not None else 0  # below a node already walked, or a root
        for m in reversed(path):
            state[m], depth[m] = DONE, d
            d += 1
        deepest = max(deepest, d - 1)
    if steps is not None:
        steps.append(followed)
    return None, deepest


def _first(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])


def _given_normals(mesh) -> np.ndarray | None:
    """The normals the file gave, or None.  trimesh computes vertex_normals lazily when a
    file has none; only its cache tells the two apart (there is no public flag)."""
    try:
        if "vertex_normals" in mesh._cache:
            return np.asarray(mesh._cache["vertex_normals"], dtype=np.float64)
    except Exception:  # a trimesh without that cache: treat the normals as computed
        pass
    return None


def _load_trimesh(data: bytes, fmt: str, field: str):
    import trimesh

    try:
        loaded = trimesh.load(io.BytesIO(data), file_type=fmt, process=False, force="scene" if fmt == "glb" else None)
        if isinstance(loaded, trimesh.Scene):
            meshes = [m for m in loaded.dump() if isinstance(m, trimesh.Trimesh)] if loaded.geometry else []
            loaded = (trimesh.util.concatenate(meshes) if len(meshes) > 1 else meshes[0]) if meshes else None
    except RecursionError:
        raise _bad(f"{field}: the mesh's node graph is nested too deeply (or recursive)", [field]) from None
    except IndexError:  # what trimesh raises for a face naming an element the file lacks
        log.info("an uploaded %s did not parse", fmt.upper(), exc_info=True)
        raise _bad(f"{field}: a face of the {fmt.upper()} file refers to a vertex, UV or normal that the file does not "
                   "have (an index out of range), or the file is damaged", [field]) from None
    except Exception:  # trimesh raises many kinds on malformed files; their text is not for students
        log.info("an uploaded %s did not parse", fmt.upper(), exc_info=True)
        raise _bad(f"{field}: the file could not be read as a{'n' if fmt in ('obj', 'stl') else ''} {fmt.upper()} mesh: "
                   f"it is damaged or in another format; export it again as .{fmt}", [field]) from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise _bad(f"{field}: the {fmt.upper()} file holds no triangles", [field])
    return loaded


def read_mesh(data: bytes, fmt: str, max_faces: int, field: str = "file") -> tuple[dict, dict]:
    """The stored arrays (float32 positions and unit normals, uint32 indices, float32 UVs)
    and metadata computed from them.  The bounds of docs/uploads.md are checked on the
    float32 values, since those are what the GPU gets."""
    if fmt not in MESH_FORMATS:
        what = f".{fmt[:16]}" if fmt else "a file without an extension"
        raise _bad(f"{field}: meshes are accepted as .obj, .ply, .stl or .glb, not {what}", [field])
    if fmt == "glb":
        check_gltf_nodes(data, field)
    mesh = _load_trimesh(data, fmt, field)
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
        raise _bad(f"{field}: the mesh has no triangles", [field])
    if len(faces) > max_faces:
        raise _bad(f"{field}: the mesh has {len(faces)} triangles, over the limit of {max_faces} (SHADEPLAY_MAX_MESH_FACES)",
                   [field], status=413, kind="too_large")
    out_of_range = (faces < 0) | (faces >= len(vertices))
    if out_of_range.any():
        t = _first(out_of_range.any(axis=1))
        raise _bad(f"{field}: triangle {t} (counting from 0) refers to vertex {faces[t][out_of_range[t]][0]}, but the mesh has "
                   f"{len(vertices)} vertices, so indices must lie in 0..{len(vertices) - 1}", [field])

    positions, flushed = _positions(vertices, field)
    p = positions.astype(np.float64)
    corner = p[faces[:, 0]]
    e1, e2 = p[faces[:, 1]] - corner, p[faces[:, 2]] - corner
    fn = np.cross(e1, e2)
    degenerate = _degenerate(e1, e2, fn)
    if degenerate.all():
        which = "the mesh's only triangle has" if len(faces) == 1 else f"all {len(faces)} triangles have"
        raise _bad(f"{field}: {which} zero area in float32 (corners that coincide or lie on one line), so the mesh "
                   "would draw nothing", [field])
    fn[degenerate] = 0.0

    given = _given_normals(mesh)
    if given is not None and given.shape != vertices.shape:
        given = None
    start = given
    if start is None:
        try:  # trimesh's angle-weighted normals, from the stored positions
            import trimesh

            start = np.asarray(trimesh.Trimesh(p, faces, process=False).vertex_normals, dtype=np.float64)
        except Exception:
            start = np.zeros_like(p)
    normals, normal_stats = _vertex_normals(fn, faces, start, given is not None)

    arrays = {"positions": positions, "normals": normals.astype(np.float32), "indices": faces.astype(np.uint32)}
    uvs_dropped = 0
    visual = getattr(mesh, "visual", None)
    uv = getattr(visual, "uv", None) if visual is not None else None
    if uv is not None:
        with np.errstate(over="ignore", invalid="ignore"):
            uv32 = np.asarray(uv, dtype=np.float64).astype(np.float32)
        if uv32.shape != (len(vertices), 2):
            uvs_dropped = len(vertices)
        else:
            bad = ~(np.isfinite(uv32) & (np.abs(uv32) <= COORD_BOUND)).all(axis=1)
            uvs_dropped = int(bad.sum())
            if not uvs_dropped:
                arrays["uvs"] = uv32
    lo, hi = positions.min(axis=0), positions.max(axis=0)
    meta = {"vertices": len(positions), "faces": len(arrays["indices"]), "has_uvs": "uvs" in arrays,
            "bounds": [lo.tolist(), hi.tolist()], "degenerate_faces": int(degenerate.sum()),
            "normals": normal_stats, "subnormals_flushed": flushed, "uvs_dropped": uvs_dropped}
    return arrays, meta


AXES = "xyz"


def _positions(vertices: np.ndarray, field: str) -> tuple[np.ndarray, int]:
    """float32 positions within the bounds, and how many subnormal coordinates became 0."""
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        positions = vertices.astype(np.float32)
        # Below float32's normal range llvmpipe flushes to 0; storing the 0 makes the GPU
        # and the reference see the same number.
        tiny = (vertices != 0) & (np.abs(vertices) < np.finfo(np.float32).tiny)
        positions[tiny] = 0.0
        bad = ~(np.isfinite(positions) & (np.abs(positions) <= COORD_BOUND))
    if bad.any():
        i = _first(bad.any(axis=1))
        c = _first(bad[i])
        v = vertices[i, c]
        why = ("is not a number" if np.isnan(v) else "is infinite" if np.isinf(v) else
               "overflows float32 (largest 3.4e38)" if not np.isfinite(positions[i, c]) else "is beyond ±1e9")
        raise _bad(f"{field}: vertex {i} (counting from 0) has {AXES[c]} = {float(v)!r}, which {why}: every coordinate must be "
                   f"finite and within ±1e9, the bound on scene numbers ({int(bad.any(axis=1).sum())} of "
                   f"{len(vertices)} vertices break it)", [field])
    extent = float((positions.max(axis=0).astype(np.float64) - positions.min(axis=0)).max())
    if extent < MIN_EXTENT:
        what = "0 (all its vertices are one point in float32)" if extent == 0 else f"{extent:.3g}"
        raise _bad(f"{field}: the mesh's extent (the longest side of its bounding box) is {what}, under the minimum of "
                   "1e-9; scale it up before exporting", [field])
    return positions, int(tiny.sum())


def _degenerate(e1: np.ndarray, e2: np.ndarray, fn: np.ndarray) -> np.ndarray:
    """Triangles whose float32 corners coincide or are collinear to float32 precision:
    |e1 × e2| ≤ 2⁻²³·|e1|·|e2| (the sine of their angle below float32's epsilon), squared
    (at most ~1e38 for coordinates within ±1e9: float64 holds it)."""
    def sq(v):
        return np.einsum("ij,ij->i", v, v)

    return sq(fn) <= float(np.finfo(np.float32).eps) ** 2 * sq(e1) * sq(e2)


def _unit_rows(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows made unit length, and their lengths, without overflow for components near
    1e308 (each row is divided by its largest component first)."""
    big = np.abs(v).max(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        scaled = np.where(big > 0, v / np.where(big > 0, big, 1.0), 0.0)
    length = np.linalg.norm(scaled, axis=1, keepdims=True)
    with np.errstate(over="ignore"):
        full = (big * length)[:, 0]
    return np.where(length > 0, scaled / np.where(length > 0, length, 1.0), 0.0), full


def _vertex_normals(fn: np.ndarray, faces: np.ndarray, start: np.ndarray, given: bool) -> tuple[np.ndarray, dict]:
    """Unit normals from ``start`` (the file's, or trimesh's computed ones):
    * finite and longer than ZERO_NORMAL: made unit, direction kept (counted as
      renormalised when the length was off 1 by more than UNIT_TOLERANCE);
    * zero or not finite: replaced by the area-weighted normal of the non-degenerate faces
      around the vertex (recomputed);
    * and where even that is zero (no such face): +z (defaulted)."""
    n = len(start)
    acc = np.stack([sum(np.bincount(faces[:, k], weights=fn[:, c], minlength=n) for k in range(3)) for c in range(3)], axis=1)
    finite = np.isfinite(start).all(axis=1)
    unit, length = _unit_rows(np.where(finite[:, None], start, 0.0))
    usable = finite & (length > ZERO_NORMAL)
    far = usable & (np.abs(length - 1.0) > UNIT_TOLERANCE)
    computed, acc_length = _unit_rows(acc)
    out = np.where(usable[:, None], unit, computed)
    defaulted = ~usable & ~(acc_length > 0)
    out[defaulted] = (0.0, 0.0, 1.0)
    stats = {"given": given,
             "renormalised": int(far.sum()) if given else 0,
             "recomputed": int((~usable & ~defaulted).sum()) if given else 0,
             "defaulted": int(defaulted.sum())}
    return out, stats


# --- images ---------------------------------------------------------------------


def read_image(data: bytes, field: str, max_side: int) -> np.ndarray:
    """(H, W, 3) uint8, row 0 at the top of the picture."""
    if data.startswith(PNG_SIGNATURE):
        fmt, parser = "PNG", PngImagePlugin.PngImageFile
    elif data.startswith(JPEG_SIGNATURE):
        fmt, parser = "JPEG", JpegImagePlugin.JpegImageFile
    else:
        raise _bad(f"{field}: not a PNG or JPEG image (it does not start with either's signature); "
                   "images are accepted as PNG or JPEG only", [field])
    try:
        # The format's own parser reads the header alone (Image.open would also run
        # Pillow's bomb check, which raises before the declared size can be reported).
        img = parser(io.BytesIO(data))
    except Exception:
        log.info("an uploaded %s header did not parse", fmt, exc_info=True)
        raise _bad(f"{field}: the {fmt} file's header is damaged or cut short; export the image again", [field]) from None
    w, h = img.size
    if w > max_side or h > max_side:
        raise _bad(f"{field}: the {fmt} header declares {w}×{h} pixels, over the side limit of {max_side} "
                   "(SHADEPLAY_MAX_TEXTURE_SIDE); nothing was decoded", [field], status=413, kind="too_large")
    if w == 0 or h == 0:
        raise _bad(f"{field}: the {fmt} header declares {w}×{h} pixels: the image is empty", [field])
    try:
        img.load()  # at most max_side² pixels, by the check above
        pixels = np.asarray(img.convert("RGB"), dtype=np.uint8)
    except Exception:
        log.info("an uploaded %s did not decode", fmt, exc_info=True)
        raise _bad(f"{field}: the {fmt} image data is truncated or damaged ({len(data)} bytes); export the image again",
                   [field]) from None
    return pixels


def read_cubemap_faces(faces: dict[str, bytes], max_side: int) -> np.ndarray:
    missing = [f for f in CUBE_FACES if f not in faces]
    extra = sorted(set(faces) - set(CUBE_FACES))
    if missing or extra:
        found = "; ".join(part for part in (f"missing {', '.join(missing)}" if missing else "",
                                            f"unexpected {', '.join(extra)}" if extra else "") if part)
        raise _bad(f"a cubemap needs six faces named {', '.join(CUBE_FACES)}; {found}", [(missing or extra)[0]])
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
