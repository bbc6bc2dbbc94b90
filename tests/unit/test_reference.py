"""The float64 reference against closed-form values (Mitsuba-style), so that the ground
truth is itself checked before anything is compared with it."""

from __future__ import annotations

import math

import numpy as np

from server.geometry.transforms import look_at, model_matrix, normal_matrix, perspective
from server.reference import reference_image
from server.reference.camera import primary_rays
from server.reference.lighting import distance_factor, shade, spot_factor, specular
from server.reference.transform import linear_part
from tests.support import scene


def test_attenuation_closed_form():
    d = np.array([0.0, 0.5, 1.0, 2.0, 10.0])
    np.testing.assert_allclose(distance_factor(1, 0, 0, d), 1.0)
    np.testing.assert_allclose(distance_factor(0, 0, 1, d[1:]), np.minimum(1 / d[1:] ** 2, 1))
    np.testing.assert_allclose(distance_factor(0.5, 0.25, 0.125, np.array([2.0])), [1 / 1.5])
    assert distance_factor(0, 1, 0, np.array([0.0]))[0] == 1.0  # 1/0 = inf, clamped to 1


def test_spot_factor_closed_form():
    cos = np.cos(np.radians([0.0, 10.0, 29.9, 30.1, 80.0]))
    got = spot_factor(cos, 30.0, 3.0)
    np.testing.assert_allclose(got, [1.0, math.cos(math.radians(10)) ** 3, math.cos(math.radians(29.9)) ** 3, 0, 0])
    assert spot_factor(np.array([1.0]), 30.0, 0.0)[0] == 1.0  # exponent 0: 1 inside


def test_specular_closed_form():
    n = np.array([[0.0, 0.0, 1.0]])
    a = math.radians(30)
    l = np.array([[math.sin(a), 0.0, math.cos(a)]])
    v = np.array([[-math.sin(a), 0.0, math.cos(a)]])  # the mirror direction: R = V, H = N
    assert specular("phong", n, l, v, 50.0)[0] == 1.0
    assert specular("blinn_phong", n, l, v, 50.0)[0] == 1.0
    v2 = np.array([[0.0, 0.0, 1.0]])  # 30° away from R; H is 15° from N
    np.testing.assert_allclose(specular("phong", n, l, v2, 4.0), [math.cos(a) ** 4])
    np.testing.assert_allclose(specular("blinn_phong", n, l, v2, 4.0), [math.cos(a / 2) ** 4])
    below = np.array([[0.0, math.sin(a), -math.cos(a)]])  # N·L < 0: no highlight
    assert specular("blinn_phong", n, below, v2, 1.0)[0] == 0.0
    assert specular("lambert", n, l, v, 1.0)[0] == 0.0


def test_shade_closed_form_single_point():
    s = scene(
        material={"ambient": [0.2, 0.2, 0.2], "diffuse": [0.5, 0.5, 0.5], "specular": [0.3, 0.3, 0.3], "shininess": 10},
        lights=[{"type": "directional", "direction": [0, 0, -1], "ambient": [0.5, 0.5, 0.5]}],
        lighting="phong",
    )
    # At the sphere's front pole, N = L = V: I = k_a I_a + k_d + k_s.
    got = shade(s, np.array([[0.0, 0.0, 1.0]]), np.array([[0.0, 0.0, 1.0]]))
    np.testing.assert_allclose(got, [[0.1 + 0.5 + 0.3] * 3])


def test_primary_rays_agree_with_the_projection_matrices():
    """The reference's rays and the renderer's gluLookAt/gluPerspective, built apart,
    put the same world point at the same pixel centre."""
    s = scene(camera={"eye": [1, 2, 3], "target": [0.2, -0.1, 0], "up": [0, 1, 0.3], "fov_y_deg": 50}, width=40, height=30)
    origin, dirs = primary_rays(s.camera, s.width, s.height)
    vp = perspective(s.camera.fov_y_deg, s.width / s.height, s.camera.near, s.camera.far) @ look_at(
        s.camera.eye, s.camera.target, s.camera.up
    )
    for row, col in [(0, 0), (7, 33), (29, 39), (15, 20)]:
        p = origin + 2.5 * dirs[row, col]
        clip = vp @ np.append(p, 1.0)
        ndc = clip[:3] / clip[3]
        x_pix = (ndc[0] + 1) / 2 * s.width - 0.5
        y_pix = (1 - ndc[1]) / 2 * s.height - 0.5
        np.testing.assert_allclose([y_pix, x_pix], [row, col], atol=1e-9)


def test_model_matrices_agree():
    """T·Rz·Ry·Rx·S from hand-written matrices equals the reference's Rodrigues form."""
    s = scene(model={"translate": [1, 2, 3], "rotate_deg": [10, -40, 75], "scale": [1, 2, 0.5]})
    np.testing.assert_allclose(model_matrix(s.model)[:3, :3], linear_part(s.model), atol=1e-14)
    # Rotation order: rotate_deg = [90, 0, 0] then [0, 0, 90] sends +y to +z, then +z stays.
    m = model_matrix(scene(model={"rotate_deg": [90, 0, 90]}).model)
    np.testing.assert_allclose(m[:3, :3] @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(m[:3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-15)


def test_normal_matrix_keeps_normals_perpendicular():
    m = model_matrix(scene(model={"rotate_deg": [20, 30, 40], "scale": [1, 3, 0.2]}).model)
    n = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    t = np.array([1.0, -1.0, 0.5])  # perpendicular to n
    assert abs(n @ t) < 1e-15
    assert abs((normal_matrix(m) @ n) @ (m[:3, :3] @ t)) < 1e-12
    assert abs((m[:3, :3] @ n) @ (m[:3, :3] @ t)) > 0.1  # M itself breaks it


def test_reference_sphere_silhouette_under_scale():
    """A sphere scaled to an ellipsoid covers the area the closed form predicts."""
    s = scene(
        model={"scale": [0.5, 1.0, 1.0]}, camera={"eye": [0, 0, 50], "fov_y_deg": 5}, width=200, height=200, msaa=0
    )
    ref = reference_image(s)
    half = 50 * math.tan(math.radians(2.5))  # world half-extent of the view at the centre
    expected = math.pi * 0.5 * 1.0 / (2 * half) ** 2 * 200 * 200  # the ellipse's area in pixels
    assert abs(ref.mask.sum() - expected) / expected < 0.02


def test_exact_surfaces_closed_form():
    """The reference's own ray hits (server/reference/geometry.py) at points known by hand."""
    from server.reference.geometry import hits, surface_frame

    identity = scene().model
    torus = scene(mesh={"primitive": "torus", "major_radius": 0.7, "minor_radius": 0.3}).mesh
    origin = np.array([5.0, 0.0, 0.0])
    dirs = np.array([[-1.0, 0.0, 0.0], [-0.8, 0.6, 0.0]])
    hit, world, obj, n = hits(torus, identity, origin, dirs)
    assert hit[0] and not hit[1]
    np.testing.assert_allclose(world[0], [1.0, 0.0, 0.0], atol=1e-12)  # R + r on the x axis
    np.testing.assert_allclose(n[0], [1.0, 0.0, 0.0], atol=1e-12)
    # Straight down onto the tube's top at (0.7, 0.3, 0), and down through the hole.
    hit, world, _, n = hits(torus, identity, np.array([0.0, 5.0, 0.7]), np.array([[0.0, -1.0, 0.0]]))
    np.testing.assert_allclose(world[0], [0.0, 0.3, 0.7], atol=1e-12)
    np.testing.assert_allclose(n[0], [0.0, 1.0, 0.0], atol=1e-12)
    assert not hits(torus, identity, np.array([0.0, 5.0, 0.0]), np.array([[0.0, -1.0, 0.0]]))[0][0]
    uv, dpdu = surface_frame(torus, np.array([[1.0, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]))
    np.testing.assert_allclose(uv[0], [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(dpdu[0], [0.0, 0.0, -1.0], atol=1e-12)  # θ = −2πu: u runs to −z
    # A scaled, moved cube: the face z = 1 of the unit cube is at z = 0.5 + 2·1.
    cube = scene(mesh={"primitive": "cube"}, model={"scale": [1, 1, 2], "translate": [0, 0, 0.5]})
    hit, world, _, n = hits(cube.mesh, cube.model, np.array([0.3, 0.2, 9.0]), np.array([[0.0, 0.0, -1.0]]))
    np.testing.assert_allclose(world[0], [0.3, 0.2, 2.5], atol=1e-12)
    np.testing.assert_allclose(n[0], [0.0, 0.0, 1.0])
    inside = hits(cube.mesh, cube.model, np.array([0.0, 0.0, 0.5]), np.array([[1.0, 0.0, 0.0]]))[1]
    np.testing.assert_allclose(inside[0], [1.0, 0.0, 0.5], atol=1e-12)  # from inside, the far side
    plane = scene(mesh={"primitive": "plane"}).mesh
    hit, world, obj, _ = hits(plane, identity, np.array([0.5, 3.0, -0.5]), np.array([[0.0, -1.0, 0.0], [0.6, -0.8, 0.0]]))
    assert hit[0] and not hit[1]  # the second lands at x = 2.75, off the 2 × 2 plane
    np.testing.assert_allclose(surface_frame(plane, obj[:1], None)[0][0], [0.75, 0.75])  # ((x+1)/2, (1−z)/2)


def test_bump_map_closed_form():
    """A height ramp h = a·u over W texels: the central difference one texel apart is a/W,
    so n = normalize(−k·a/W, 0, 1); decoding maps the byte 128 to 0 and 255 to 1."""
    from server.reference.maps import TextureFunction, bump_normal, decode_normal

    a, width, k = 0.5, 64, 6.0
    ramp = TextureFunction(lambda uv: np.repeat((a * uv[..., 0])[..., None], 3, -1), (width, 32))
    n = bump_normal({"h": ramp}, "h", k, np.array([[0.3, 0.6]]))
    expected = np.array([-k * a / width, 0.0, 1.0])
    np.testing.assert_allclose(n[0], expected / np.linalg.norm(expected), atol=1e-12)
    np.testing.assert_allclose(decode_normal(np.array([128.0, 255.0, 1.0]) / 255.0), [0.0, 1.0, -1.0])
