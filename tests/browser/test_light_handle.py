"""The light's handle over the image (static/app/light-handle.js), in a real browser: it sits
where the camera projects the light, a drag moves the light in its plane parallel to the
image (previews on the way, the camera untouched) and the highlight with it, the arrows move
it too, and it hides without a light to show.  The expectations are computed here in numpy:
the camera is gluLookAt + gluPerspective (server/geometry/transforms.py), and the
Blinn-Phong highlight on the unit sphere is the point whose normal is the half vector of
the directions to the light and to the eye."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import minimize

from server.geometry.transforms import look_at, perspective
from tests.browser.playground import AXE, SHOWN_PIXELS, wait_full

# How far (image pixels of 512) the brightest pixels' centre may sit from the closed-form
# highlight: measured 0.1–0.2 px at the three light positions below (an icosphere, MSAA 4).
HIGHLIGHT_TOL_PX = 1.0
# The handle's centre against the light's projection, in CSS pixels.
HANDLE_TOL_PX = 1.5

LIGHT = [0.4, 0.4, 1.5]


def teaching_scene(page, position=LIGHT, lights=None):
    """The page's scene with a known camera, material and one point light in front of the
    sphere: only k_s has green, so the green channel is the specular highlight alone."""
    scene = json.loads(page.input_value("#scene"))
    for k in ("model", "output", "environment", "shader", "conventions", "cel"):
        scene.pop(k, None)
    scene.update(
        mesh={"primitive": "sphere", "subdivisions": 5}, lighting="blinn_phong", shading="phong", width=512, height=512,
        camera={"eye": [0, 0, 3], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 45},
        material={"ambient": [0, 0, 0], "diffuse": [0.5, 0, 0], "specular": [0.8, 0.8, 0.8], "shininess": 100},
        lights=lights or [{"type": "point", "position": position, "ambient": [0, 0, 0], "diffuse": [1, 1, 1],
                           "specular": [1, 1, 1], "attenuation": {"constant": 1, "linear": 0, "quadratic": 0}}],
    )
    page.fill("#scene", json.dumps(scene))
    page.locator("#image").scroll_into_view_if_needed()  # filling the JSON box scrolled down to it
    return scene


def project(camera, point, width, height):
    """(x, y) in image pixels (0 at the top left corner) and the depth in front of the eye,
    through the float64 camera of server/geometry (static/camera.js is what is tested)."""
    view = look_at(camera["eye"], camera["target"], camera["up"])
    proj = perspective(camera["fov_y_deg"], width / height, 0.1, 100.0)  # near and far: x and y do not depend on them
    clip = proj @ view @ np.append(np.asarray(point, float), 1)
    ndc = clip[:2] / clip[3]
    return (ndc[0] + 1) / 2 * width, (1 - ndc[1]) / 2 * height, clip[3]


def highlight(scene):
    """The point on the unit sphere where N = H = normalize(L + V), found by maximising N·H
    (1 there) over the sphere's angles from the direction of L + V, projected to image pixels."""
    light, eye = np.asarray(scene["lights"][0]["position"], float), np.asarray(scene["camera"]["eye"], float)
    unit = lambda v: v / np.linalg.norm(v)  # noqa: E731
    point = lambda a: np.array([math.sin(a[0]) * math.sin(a[1]), math.cos(a[0]), math.sin(a[0]) * math.cos(a[1])])  # noqa: E731
    n_dot_h = lambda a: -point(a) @ unit(unit(light - point(a)) + unit(eye - point(a)))  # noqa: E731
    start = unit(unit(light) + unit(eye))
    best = minimize(n_dot_h, [math.acos(start[1]), math.atan2(start[0], start[2])], method="Nelder-Mead",
                    options={"xatol": 1e-10, "fatol": 1e-14, "maxiter": 4000})
    assert best.fun < -1 + 1e-9, best  # N = H there
    x, y, _ = project(scene["camera"], point(best.x), scene["width"], scene["height"])
    return x, y


# The shown image decoded in the page: the centre of the pixels within 2 of the brightest
# green (the highlight's peak; pixel centres at +0.5).
BRIGHTEST = """async () => {
""" + SHOWN_PIXELS + """    let max = 0;
    for (let i = 1; i < d.length; i += 4) max = Math.max(max, d[i]);
    let n = 0, x = 0, y = 0;
    for (let i = 1; i < d.length; i += 4) if (d[i] >= max - 2) { const p = (i - 1) / 4; n++; x += p % c.width + 0.5; y += Math.floor(p / c.width) + 0.5; }
    return { max, n, x: x / n, y: y / n, width: c.width };
}"""


def handle_centre(page):
    box = page.locator("#light-handle").bounding_box()
    return box["x"] + box["width"] / 2, box["y"] + box["height"] / 2


def expected_handle(page, scene):
    """Where the light projects on screen: the image's box plus its image position."""
    img = page.locator("#image").bounding_box()
    x, y, _ = project(scene["camera"], scene["lights"][0]["position"], scene["width"], scene["height"])
    return img["x"] + x / scene["width"] * img["width"], img["y"] + y / scene["height"] * img["height"]


def shown(page, light_js):
    """Until the full-quality image of a scene whose first light satisfies light_js is shown
    and the handle stands for that light; returns that scene as the JSON box holds it."""
    # The scene shown until then may be one whose first light has no position (a directional
    # one): such a light is not the one waited for, and the predicate must not throw on it.
    wait_full(page, f"(l => !!l.position && ({light_js}))(s.lights[0])")
    page.wait_for_function(f"""() => {{ const h = window.__playground.lightHandle, l = window.__playground.scene().lights[0];
        return h && !!l.position && JSON.stringify(h.position) === JSON.stringify(l.position) && ({light_js}); }}""")
    return json.loads(page.input_value("#scene"))


def assert_highlight_at(page, scene):
    ex, ey = highlight(scene)
    got = page.evaluate(BRIGHTEST)
    assert got["width"] == 512 and got["n"] < 200, got  # a full image, a peak not a plateau
    err = math.hypot(got["x"] - ex, got["y"] - ey)
    print(f"highlight: expected ({ex:.1f}, {ey:.1f}), brightest ({got['x']:.1f}, {got['y']:.1f}), off by {err:.2f} px")
    assert err <= HIGHLIGHT_TOL_PX, (got, (ex, ey))
    return got


def test_dragging_the_handle_moves_the_light_in_its_plane_and_the_highlight_with_it(page):
    teaching_scene(page)
    before = shown(page, "l.position[0] === 0.4")
    h0 = assert_highlight_at(page, before)
    hx, hy = handle_centre(page)
    ex, ey = expected_handle(page, before)
    assert abs(hx - ex) <= HANDLE_TOL_PX and abs(hy - ey) <= HANDLE_TOL_PX, ((hx, hy), (ex, ey))
    depth0 = project(before["camera"], before["lights"][0]["position"], 512, 512)[2]

    # Drag 90 px to the left; with the button still down a preview follows the light.
    page.mouse.move(hx, hy)
    page.mouse.down()
    for i in range(1, 10):
        page.mouse.move(hx - 10 * i, hy)
    page.wait_for_function("() => window.__playground.lastQuality === 'preview'")
    preview = json.loads(page.evaluate("() => window.__playground.lastScene"))
    assert preview["camera"] == before["camera"]  # the drag did not orbit
    page.wait_for_function("() => window.__playground.lastQuality === 'preview' && JSON.parse(window.__playground.lastScene).lights[0].position[0] < 0.35")
    page.mouse.up()
    after = shown(page, "l.position[0] < 0.2")

    assert after["camera"] == before["camera"]
    depth1 = project(after["camera"], after["lights"][0]["position"], 512, 512)[2]
    assert abs(depth1 - depth0) < 1e-3, (depth0, depth1)  # it stayed in its plane
    # The light went where the pointer went: 90 CSS px of the image's box.
    img = page.locator("#image").bounding_box()
    x1, y1, _ = project(after["camera"], after["lights"][0]["position"], 512, 512)
    x0, y0, _ = project(before["camera"], before["lights"][0]["position"], 512, 512)
    assert abs((x0 - x1) * img["width"] / 512 - 90) <= HANDLE_TOL_PX and abs(y1 - y0) < 0.5, (x0, x1, y0, y1)
    hx1, hy1 = handle_centre(page)
    ex1, ey1 = expected_handle(page, after)
    assert abs(hx1 - ex1) <= HANDLE_TOL_PX and abs(hy1 - ey1) <= HANDLE_TOL_PX, ((hx1, hy1), (ex1, ey1))
    h1 = assert_highlight_at(page, after)
    assert h1["x"] < h0["x"] - 10, (h0, h1)  # the highlight moved left


def test_the_arrows_move_the_light_the_handle_hides_behind_the_eye_and_pins_to_the_edge(page):
    teaching_scene(page)
    before = shown(page, "l.position[0] === 0.4")
    handle = page.locator("#light-handle")
    assert "Light 1" in handle.get_attribute("aria-label")
    handle.focus()
    page.keyboard.press("ArrowUp")
    page.keyboard.press("ArrowUp")
    after = shown(page, "l.position[1] > 0.44")
    assert after["camera"] == before["camera"]
    img = page.locator("#image").bounding_box()
    y0 = project(before["camera"], before["lights"][0]["position"], 512, 512)[1]
    y1 = project(after["camera"], after["lights"][0]["position"], 512, 512)[1]
    assert abs((y0 - y1) * img["height"] / 512 - 20) < 0.5, (y0, y1)  # 10 px a press (PX_PER_KEY)
    assert_highlight_at(page, after)

    page.add_script_tag(path=str(AXE))
    found = page.evaluate("async () => (await axe.run({include: [['.stage']]})).violations.map(v => ({id: v.id, impact: v.impact}))")
    assert found == []

    teaching_scene(page, position=[0.2, 0.1, 4])  # behind the eye (z = 3, looking down −z), mirrored into the picture by a bare projection
    wait_full(page, "s.lights[0].position[2] === 4")
    page.wait_for_function("() => document.getElementById('light-handle').hidden")
    teaching_scene(page, lights=[{"type": "directional", "direction": [-1, -1, -1]}])
    wait_full(page, "s.lights[0].type === 'directional'")
    assert handle.is_hidden()
    # In front of the eye but outside the picture (up and to the right): pinned a radius (11 px)
    # inside the corner, said so, and a drag brings the light under the pointer, in its plane.
    teaching_scene(page, position=[1.5, 1.5, 1.5])
    pinned = shown(page, "l.position[0] === 1.5")
    img = page.locator("#image").bounding_box()
    hx, hy = handle_centre(page)
    assert abs(hx - (img["x"] + img["width"] - 11)) <= HANDLE_TOL_PX and abs(hy - (img["y"] + 11)) <= HANDLE_TOL_PX, ((hx, hy), img)
    assert "outside the picture" in handle.get_attribute("aria-label")
    page.mouse.move(hx, hy)
    page.mouse.down()
    page.mouse.move(hx - 100, hy + 50, steps=5)
    page.mouse.up()
    moved = shown(page, "l.position[0] < 1.5")
    assert abs(project(moved["camera"], moved["lights"][0]["position"], 512, 512)[2] - 1.5) < 1e-3
    ex, ey = expected_handle(page, moved)
    assert math.hypot(ex - (hx - 100), ey - (hy + 50)) <= HANDLE_TOL_PX, ((ex, ey), (hx - 100, hy + 50))
    assert handle_centre(page) == pytest.approx((ex, ey), abs=HANDLE_TOL_PX)
    assert moved["camera"] == pinned["camera"]
