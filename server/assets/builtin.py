"""Built-in assets, generated procedurally on first use in each process (nothing is
downloaded or shipped but the teapot's 290 control points)."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from server.assets.bump import height_to_normal

BUILTIN = "builtin:"


@lru_cache(maxsize=None)
def checker(size: int = 256, squares: int = 8) -> np.ndarray:
    """An 8×8 checkerboard, light (230) and dark (40) squares; (0, 0) is dark."""
    idx = (np.arange(size) * squares) // size
    board = (idx[:, None] + idx[None, :]) % 2
    value = np.where(board == 1, 230, 40).astype(np.uint8)
    return np.repeat(value[..., None], 3, axis=2)


@lru_cache(maxsize=None)
def bricks_height(size: int = 256) -> np.ndarray:
    """Running-bond bricks, 4 courses × 2 bricks per tile: height 1 on a brick, 0 in the
    mortar, with a 3-texel bevel so the derived normals have slopes to show."""
    y, x = np.mgrid[0:size, 0:size].astype(np.float64)
    course_h, brick_w, mortar, bevel = size / 4, size / 2, size / 64, 3.0
    course = np.floor(y / course_h)
    xs = x + (course % 2) * brick_w / 2
    dy = np.minimum(y % course_h, course_h - y % course_h)
    dx = np.minimum(xs % brick_w, brick_w - xs % brick_w)
    d = np.minimum(dx, dy) - mortar / 2
    h = np.clip(d / bevel, 0.0, 1.0)
    value = np.round(h * 255).astype(np.uint8)
    return np.repeat(value[..., None], 3, axis=2)


@lru_cache(maxsize=None)
def bricks_normal(size: int = 256) -> np.ndarray:
    return height_to_normal(bricks_height(size), strength=4.0)


SUN = np.array([0.4, 0.55, -0.73]) / np.linalg.norm([0.4, 0.55, -0.73])
SUN_RADIUS_DEG = 4.0


def sky_radiance(d: np.ndarray) -> np.ndarray:
    """The sky's colour in direction d (..., 3): zenith blue to a pale horizon, a sun disc,
    and a brown ground below a sharp horizon.  Used to fill the cubemap and by tests."""
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    y = d[..., 1:2]
    zenith, horizon = np.array([0.20, 0.40, 0.85]), np.array([0.80, 0.85, 0.90])
    sky = horizon + (zenith - horizon) * np.sqrt(np.clip(y, 0, 1))
    ground = np.array([0.35, 0.28, 0.20]) * (1 - 0.5 * np.clip(-y, 0, 1))
    color = np.where(y >= 0, sky, ground)
    sun = (d @ SUN) >= math.cos(math.radians(SUN_RADIUS_DEG))
    return np.where(sun[..., None], np.array([1.0, 0.95, 0.80]), color)


def face_directions(size: int) -> np.ndarray:
    """(6, size, size, 3) unit directions through each texel centre, in OpenGL's cube-map
    convention (faces +X −X +Y −Y +Z −Z; row 0 is t = 0, the first row uploaded)."""
    c = (np.arange(size) + 0.5) / size * 2 - 1
    t, s = np.meshgrid(c, c, indexing="ij")
    one = np.ones_like(s)
    faces = [
        np.stack([one, -t, -s], -1),
        np.stack([-one, -t, s], -1),
        np.stack([s, one, t], -1),
        np.stack([s, -one, -t], -1),
        np.stack([s, -t, one], -1),
        np.stack([-s, -t, -one], -1),
    ]
    d = np.stack(faces)
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def cube_faces(radiance, size: int) -> np.ndarray:
    """(6, size, size, 3) uint8 faces of a cubemap made from a function of direction."""
    return np.round(np.clip(radiance(face_directions(size)), 0, 1) * 255).astype(np.uint8)


@lru_cache(maxsize=None)
def sky(size: int = 128) -> np.ndarray:
    return cube_faces(sky_radiance, size)


IMAGES = {"checker": checker, "bricks": bricks_height, "bricks-normal": bricks_normal}
CUBEMAPS = {"sky": sky}
MESHES = {"teapot"}


def kind_of(name: str) -> str | None:
    if name in IMAGES:
        return "image"
    if name in CUBEMAPS:
        return "cubemap"
    if name in MESHES:
        return "mesh"
    return None
