"""Textures, normal maps, cubemaps, the skybox and environment reflection, against the
float64 reference evaluating the same maps as functions, and against exact identities."""

from __future__ import annotations

import math

import numpy as np
import pytest

from server.assets import builtin
from server.assets.store import cubemap_asset, image_asset
from server.reference import reference_image
from server.scene.parse import parse_scene
from tests.support import errors_255, interior, smooth_sky

SIZE = 256
LIGHTS = [{"type": "point", "position": [2, 3, 4]}, {"type": "directional", "direction": [1, -0.3, -1], "diffuse": [0.3, 0.3, 0.3]}]


def _scene(assets, **fields):
    return parse_scene(fields, assets=assets)


def texture_from(fn, size=256):
    """An 8-bit image of fn(uv) sampled at texel centres, row 0 at the top (v = 1)."""
    c = (np.arange(size) + 0.5) / size
    u, v = np.meshgrid(c, c[::-1])
    return np.round(np.clip(fn(np.stack([u, v], -1)), 0, 1) * 255).astype(np.uint8)


def store_image(assets, pixels):
    return assets.store.put("image", *image_asset(pixels))[0]


def store_cubemap(assets, faces):
    return assets.store.put("cubemap", *cubemap_asset(faces))[0]


def smooth_colors(uv):
    """A low-frequency, seam-continuous texture (periodic in u)."""
    u, v = uv[..., 0], uv[..., 1]
    return np.stack([0.5 + 0.4 * np.cos(2 * np.pi * u), 0.5 + 0.4 * np.sin(np.pi * v), 0.6 + 0.3 * np.cos(2 * np.pi * (u + v))], -1)


def bumpy_normals(uv):
    """A tangent-space normal map tilting ±0.35 in a periodic pattern, encoded in [0, 1]."""
    u, v = uv[..., 0], uv[..., 1]
    # The phase keeps the pattern from being (anti)symmetric about u = 0.5 (see the mirror test).
    n = np.stack([0.35 * np.sin(4 * np.pi * u + 1.0), 0.35 * np.sin(3 * np.pi * v), np.ones_like(u)], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return (n * 127.0 + 128.0) / 255.0


def _away_from_poles_and_seam(ref, obj_mask=None):
    y = ref.normals[..., 1]
    # The sphere's UVs crowd and distort near the poles, and u wraps at −z.
    return ref.mask & (np.abs(y) < 0.85)


def test_diffuse_texture_matches_reference(renderer, assets):
    tex = store_image(assets, texture_from(smooth_colors))
    s = _scene(assets, material={"diffuse_map": tex, "diffuse": [1, 0.9, 0.8], "shininess": 40}, lights=LIGHTS, width=SIZE, height=SIZE)
    result = renderer.render(s)
    ref = reference_image(s, textures={tex: smooth_colors})
    mask = interior(ref.mask, result.coverage) & _away_from_poles_and_seam(ref)
    worst, rms = errors_255(result.pixels, ref.quantized(), mask)
    # Measured: max 2/255, RMS 0.42/255 (8-bit texels, bilinear filtering, UVs interpolated
    # linearly on the triangles).  Tolerance: max 3/255 (one level over the measured 2: a
    # driver's filter may round a blended texel the other way), RMS 0.6/255.
    assert worst <= 3 and rms <= 0.6, (worst, rms)


def test_tangent_normal_map_matches_reference(renderer, assets):
    tex = store_image(assets, texture_from(bumpy_normals))
    s = _scene(assets, material={"normal_map": {"texture": tex}, "shininess": 30}, lights=LIGHTS, width=SIZE, height=SIZE,
               model={"rotate_deg": [0, 20, 0], "scale": [1, 1, 1]})
    result = renderer.render(s)
    ref = reference_image(s, textures={tex: bumpy_normals})
    mask = interior(ref.mask, result.coverage) & _away_from_poles_and_seam(ref)
    worst, rms = errors_255(result.pixels, ref.quantized(), mask)
    # Measured: max 7/255, RMS 0.65/255.  Two sources the core tolerance does not have: the
    # mesh's tangents come from its triangles' UV derivatives (up to 3.4° from the analytic
    # ∂P/∂u away from the poles), and the map is 8-bit.  Tolerance: max 8/255 (one level over
    # the measured 7), RMS 0.8/255 (was 1.0; 0.65 measured, deterministic).
    assert worst <= 8 and rms <= 0.8, (worst, rms)
    # The map does something: against the unmapped sphere the difference is large.
    plain = reference_image(_scene(assets, material={"shininess": 30}, lights=LIGHTS, width=SIZE, height=SIZE,
                                   model={"rotate_deg": [0, 20, 0]}))
    assert errors_255(result.pixels, plain.quantized(), mask)[1] > 5


def test_flat_normal_map_changes_nothing(renderer, assets):
    """(128, 128, 255) decodes to exactly (0, 0, 1): the render is the unmapped one, bit for bit."""
    flat = np.zeros((64, 64, 3), dtype=np.uint8) + np.array([128, 128, 255], dtype=np.uint8)
    tex = store_image(assets, flat)
    common = dict(lights=LIGHTS, width=SIZE, height=SIZE, model={"rotate_deg": [10, 30, 0]})
    mapped = renderer.render(_scene(assets, material={"normal_map": {"texture": tex}}, **common)).pixels
    plain = renderer.render(_scene(assets, **common)).pixels
    assert np.array_equal(mapped, plain)


def sphere_normals_map(uv):
    """An object-space map holding the unit sphere's own normals at each uv."""
    phi, lat = (uv[..., 0] - 0.5) * 2 * np.pi, (uv[..., 1] - 0.5) * np.pi
    n = np.stack([np.cos(lat) * np.sin(phi), np.sin(lat), np.cos(lat) * np.cos(phi)], -1)
    return (n * 127.0 + 128.0) / 255.0


def test_object_space_map_of_the_spheres_own_normals(renderer, assets):
    """Object space: a map of the sphere's own normals, under a non-uniform scale, renders
    as the unmapped sphere within the map's 8-bit precision, and matches the reference
    evaluating the map as a function.  Measured: max 8/255, RMS 1.03 against both (the
    reference evaluating this map as a function gives the sphere's own normals, so its
    image is the unmapped one).  The error is the map's: an 8-bit component is ±0.5/127
    off, ≈ 0.2° of normal, which a shininess-30 highlight turns into several levels where
    it is steepest.  Tolerance: max 9/255 (one level over 8), RMS 1.2/255 (17 % over 1.03,
    deterministic; kept rather than cut to 1.1 because the 0.2° a component is off is
    what the highlight amplifies, and a driver's filtering decides which way it rounds)."""
    tex = store_image(assets, texture_from(sphere_normals_map, 512))
    common = dict(lights=LIGHTS, width=SIZE, height=SIZE, model={"rotate_deg": [10, 30, 0], "scale": [1, 0.8, 1.1]},
                  material={"shininess": 30})
    s = _scene(assets, **{**common, "material": {"shininess": 30, "normal_map": {"texture": tex, "space": "object"}}})
    mapped = renderer.render(s)
    plain = reference_image(_scene(assets, **common))
    mask = interior(plain.mask, mapped.coverage) & _away_from_poles_and_seam(plain)
    worst, rms = errors_255(mapped.pixels, plain.quantized(), mask)
    assert worst <= 9 and rms <= 1.2, (worst, rms)
    ref = reference_image(s, textures={tex: sphere_normals_map})
    worst, rms = errors_255(mapped.pixels, ref.quantized(), mask)
    assert worst <= 9 and rms <= 1.2, (worst, rms)


def test_tangent_space_map_moves_with_the_mesh(renderer, assets):
    """Rotate mesh, light and camera together by 90° about y: the image must not change.
    (Tangents left in object space, not moved by the model matrix, would break this.)"""
    tex = store_image(assets, texture_from(bumpy_normals))

    def rotated(deg):
        c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
        rot = lambda p: [c * p[0] + s * p[2], p[1], -s * p[0] + c * p[2]]  # noqa: E731
        return _scene(
            assets, material={"normal_map": {"texture": tex}, "shininess": 20},
            model={"rotate_deg": [0, deg, 0]}, camera={"eye": rot([0.5, 0.8, 3])},
            lights=[{"type": "point", "position": rot([2, 3, 4])}], width=SIZE, height=SIZE,
        )

    a = renderer.render(rotated(0))
    b = renderer.render(rotated(90))
    mask = interior(a.coverage >= 0.999) & interior(b.coverage >= 0.999)
    diff = np.abs(a.pixels.astype(int) - b.pixels.astype(int))[mask]
    assert diff.max() <= 2 and diff.mean() < 0.2, (diff.max(), diff.mean())


def test_mirrored_uvs_keep_the_bumps_right(renderer, assets):
    """Handedness: a plane whose u runs right-to-left, with the normal map mirrored to
    match (texels flipped, x tilt negated), is the same surface and must render the same.
    Its tangents have w = −1; a shader ignoring w would flip the bumps' x tilt."""
    import trimesh

    from server.assets.ingest import read_mesh
    from server.geometry.primitives import plane

    grid = plane(8)
    mirrored_uv = grid.uvs.copy()
    mirrored_uv[:, 0] = 1.0 - mirrored_uv[:, 0]
    tm = trimesh.Trimesh(grid.positions, grid.indices, vertex_normals=grid.normals,
                         visual=trimesh.visual.TextureVisuals(uv=mirrored_uv), process=False)
    data = trimesh.exchange.obj.export_obj(tm, include_texture=True).encode()
    arrays, meta = read_mesh(data, "obj", 10_000)
    mesh_id = assets.store.put("mesh", arrays, meta)[0]
    assert meta["has_uvs"]

    normals = texture_from(bumpy_normals, 128)
    mirrored = normals[:, ::-1].copy()
    mirrored[..., 0] = 255 - mirrored[..., 0] + 1  # x' = −x: (255·t − 128) ↦ −(255·t − 128)
    straight_id, mirror_id = store_image(assets, normals), store_image(assets, mirrored)
    common = dict(camera={"eye": [0, 3, 1.2]}, lights=[{"type": "point", "position": [1.5, 2, 1]}], width=SIZE, height=SIZE)
    straight = {"normal_map": {"texture": straight_id}, "shininess": 20}
    a = renderer.render(_scene(assets, mesh={"primitive": "plane", "segments": 8}, material=straight, **common))
    b = renderer.render(_scene(assets, mesh={"asset": mesh_id}, material=dict(straight, normal_map={"texture": mirror_id}), **common))
    mask = interior(a.coverage >= 0.999)
    diff = np.abs(a.pixels.astype(int) - b.pixels.astype(int))[mask]
    # Measured: max 4/255, mean 0.008/255; 0.67 % of pixels differ at all, 0.28 % by more than
    # 1 (texture filtering is not exactly mirror-symmetric on llvmpipe, and the shader rounds
    # the filtered texel to a byte: a filtered value a hair either side of a half rounds two
    # ways, the normal's x moves by 1/127, and the shininess-20 highlight turns that into up
    # to 4 levels; with a flat map the two planes render identically).  A wrong handedness
    # is off by 184/255 (below).  Tolerance: max 4 (the measured value: nothing but that
    # rounding reaches it), mean 0.015 (was 0.05).
    assert diff.max() <= 4 and diff.mean() < 0.015, (diff.max(), diff.mean())
    # And ignoring the mirror would be visible: the unmirrored map on the mirrored mesh differs.
    c = renderer.render(_scene(assets, mesh={"asset": mesh_id}, material=straight, **common))
    assert np.abs(a.pixels.astype(int) - c.pixels.astype(int))[mask].max() > 20


SOLID = np.array([[255, 0, 0], [0, 255, 255], [0, 255, 0], [255, 0, 255], [0, 0, 255], [255, 255, 0]], dtype=np.uint8)


@pytest.fixture(scope="module")
def solid_cube(assets):
    faces = np.repeat(np.repeat(SOLID[:, None, None, :], 16, axis=1), 16, axis=2)
    return store_cubemap(assets, faces)


AXES = [([1, 0, 0], 0), ([-1, 0, 0], 1), ([0, 1, 0], 2), ([0, -1, 0], 3), ([0, 0, 1], 4), ([0, 0, -1], 5)]


@pytest.mark.parametrize("direction, face", AXES)
def test_skybox_looking_along_each_axis_shows_its_face(renderer, assets, solid_cube, direction, face):
    up = [0, 0, 1] if direction[1] else [0, 1, 0]
    s = _scene(assets, environment={"cubemap": solid_cube, "skybox": True}, camera={"eye": [0, 0, 0], "target": direction, "up": up, "fov_y_deg": 60},
               model={"translate": [0, 0, 50], "scale": [1e-3, 1e-3, 1e-3]} if direction != [0, 0, 1] else {"translate": [0, 0, -50], "scale": [1e-3, 1e-3, 1e-3]},
               width=65, height=65, msaa=0)
    pixels = renderer.render(s).pixels
    assert (pixels[32, 32] == SOLID[face]).all(), (pixels[32, 32], SOLID[face])
    # The whole 60° view stays on that face.
    assert (pixels[8:57, 8:57] == SOLID[face]).all()


@pytest.mark.parametrize("direction, face", AXES)
def test_reflection_agrees_with_the_skybox(renderer, assets, solid_cube, direction, face):
    """A mirror plane facing the camera reflects straight back: looking along −d at a mirror
    whose normal is d shows the face the skybox shows looking along d... from behind the eye,
    i.e. the reflection of the view direction −d about N = d is d."""
    d = np.asarray(direction, dtype=float)
    up = [0, 0, 1] if direction[1] else [0, 1, 0]
    # A plane (normal +y) turned so its normal is d, seen head-on from 3 units along d.
    rot = {(1, 0, 0): [0, 0, -90], (-1, 0, 0): [0, 0, 90], (0, 1, 0): [0, 0, 0], (0, -1, 0): [180, 0, 0],
           (0, 0, 1): [90, 0, 0], (0, 0, -1): [-90, 0, 0]}[tuple(direction)]
    s = _scene(assets, mesh={"primitive": "plane", "segments": 1}, model={"rotate_deg": rot},
               environment={"cubemap": solid_cube, "skybox": False, "reflect": {"strength": 1}},
               camera={"eye": (3 * d).tolist(), "target": [0, 0, 0], "up": up, "fov_y_deg": 20}, lights=[], width=65, height=65, msaa=0)
    pixels = renderer.render(s).pixels
    assert (pixels[32, 32] == SOLID[face]).all(), (pixels[32, 32], SOLID[face])


@pytest.mark.parametrize(
    "direction, faces",
    [([1, 1, 0], (0, 2)), ([0, -1, -1], (3, 5)), ([-1, 0, 1], (1, 4)), ([1, 1, 1], (0, 2, 4)), ([-1, -1, -1], (1, 3, 5))],
)
def test_edges_and_corners_blend_only_their_faces(renderer, assets, solid_cube, direction, faces):
    """A view exactly along an edge (or a corner) of the cube: with seamless filtering the
    texel there is a blend of the faces meeting there and of no other."""
    d = np.asarray(direction, dtype=float)
    up = [0, 1, 0] if abs(d[1]) < 1e-9 or abs(d[0]) + abs(d[2]) > 0 else [1, 0, 0]
    s = _scene(assets, environment={"cubemap": solid_cube}, camera={"eye": [0, 0, 0], "target": direction, "up": up, "fov_y_deg": 1},
               model={"translate": (-50 * d).tolist(), "scale": [1e-3, 1e-3, 1e-3]}, width=65, height=65, msaa=0)
    pixel = renderer.render(s).pixels[32, 32].astype(float)
    colors = SOLID[list(faces)].astype(float)
    # pixel = Σ w_k colour_k with w_k ≥ 0, Σ w_k = 1: solve by least squares and check.
    a = np.vstack([colors.T, np.ones(len(faces))])
    w, *_ = np.linalg.lstsq(a, np.append(pixel, 1.0), rcond=None)
    assert np.abs(a @ w - np.append(pixel, 1.0)).max() < 2.0 and (w > -0.02).all(), (pixel, w)


def test_mirror_reflection_matches_reference(renderer, assets):
    """A chrome sphere in the sky: reflect(−V, N) looks up the cubemap; the reference
    evaluates the sky function at the exact mirror direction."""
    cube = store_cubemap(assets, builtin.cube_faces(smooth_sky, 128))
    s = _scene(assets, environment={"cubemap": cube, "skybox": True, "reflect": {"tint": [0.95, 0.8, 0.45], "strength": 0.7}},
               lights=LIGHTS, material={"shininess": 60}, width=SIZE, height=SIZE, camera={"eye": [0.5, 0.6, 3]})
    result = renderer.render(s)
    ref = reference_image(s, environments={cube: smooth_sky})
    mask = interior(ref.mask, result.coverage, margin=3)
    worst, rms = errors_255(result.pixels, ref.quantized(), mask)
    # Measured: max 2/255, RMS 0.47/255 (8-bit texels, trilinear filtering of 128² faces).
    # Tolerance max 3, RMS 0.6 (was 4, 0.8): a level and a quarter over the measured values.
    assert worst <= 3 and rms <= 0.6, (worst, rms)


def test_skybox_matches_the_function_it_was_made_from(renderer, assets):
    cube = store_cubemap(assets, builtin.cube_faces(smooth_sky, 128))
    s = _scene(assets, environment={"cubemap": cube}, camera={"eye": [0, 0, 0], "target": [0.3, 0.2, -1], "fov_y_deg": 90},
               model={"translate": [0, 0, 50], "scale": [1e-3, 1e-3, 1e-3]}, width=128, height=96, msaa=0)
    pixels = renderer.render(s).pixels
    from server.reference.camera import primary_rays

    _, dirs = primary_rays(s.camera, s.width, s.height)
    expected = np.round(smooth_sky(dirs) * 255)
    assert np.abs(pixels - expected).max() <= 2


def test_bump_map_is_converted_once_and_cached(renderer, assets, monkeypatch):
    import server.assets.library as library
    from server.gpu.renderer import Renderer

    calls = []
    convert = library.height_to_normal
    monkeypatch.setattr(library, "height_to_normal", lambda *a: calls.append(a[1:]) or convert(*a))
    # A strength no other test uses, so that no earlier conversion is in the cache.
    s = _scene(assets, material={"bump_map": {"texture": "builtin:bricks", "strength": 6.125}}, mesh={"primitive": "plane"},
               camera={"eye": [0, 3, 1]}, width=64, height=64)
    renderer.render(s)
    renderer.render(s)  # the renderer's texture cache
    Renderer(assets=assets).render(s)  # a new renderer (an empty texture cache): the assets' cache
    assert calls == [(6.125,)]
    renderer.render(_scene(assets, material={"bump_map": {"texture": "builtin:bricks", "strength": 6.25}},
                           mesh={"primitive": "plane"}, camera={"eye": [0, 3, 1]}, width=64, height=64))
    assert calls == [(6.125,), (6.25,)]  # another strength is another conversion
    # A flat height map (one grey) gives the flat normal map: exactly (128, 128, 255).
    from server.assets.bump import height_to_normal

    assert (height_to_normal(np.full((8, 8, 3), 77, np.uint8), 10.0) == [128, 128, 255]).all()


def test_only_what_the_scene_uses_is_bound(assets):
    from server.gpu.renderer import Renderer

    r = Renderer(assets=assets)
    r.render(_scene(assets, width=32, height=32))
    assert len(r.textures) == 0
    r.render(_scene(assets, material={"diffuse_map": "builtin:checker"}, width=32, height=32))
    assert len(r.textures) == 1
    key = next(k for k in r.meshes.uploaded() if k[2])  # the textured sphere: UVs, no tangents
    assert set(r.meshes.uploaded().get(key).buffers) == {"a_position", "a_normal", "a_uv"}
    r.render(_scene(assets, material={"normal_map": {"texture": "builtin:bricks-normal"}}, width=32, height=32))
    key = next(k for k in r.meshes.uploaded() if k[3])
    assert set(r.meshes.uploaded().get(key).buffers) == {"a_position", "a_normal", "a_uv", "a_tangent"}
