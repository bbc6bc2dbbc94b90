"""The camera from the image in a real browser: pointer capture, sensitivity, direction, hover,
wheel and keys."""

from __future__ import annotations

from tests.browser.playground import drag, eye_angles, field, image_stats, wait_full


def test_a_100px_drag_turns_the_camera_50_degrees_and_hovering_does_not(page):
    """0.5° per pixel (static/camera.js DEG_PER_PX), tolerance ±2°: the native image drag
    used to cancel the pointer after ~5 px (≈5° for 100 px)."""
    drag(page, 100, 0)
    scene = wait_full(page, "s.camera.eye[0] < -1")
    azimuth, elevation, r = eye_angles(scene["camera"]["eye"])
    assert abs(azimuth - (-50)) <= 2, azimuth  # dragging right turns the eye to the left
    assert abs(elevation) < 1e-6 and abs(r - 3) < 1e-3
    after_drag = scene["camera"]["eye"]
    # Hover without a button: the camera must not move.  A sentinel edit afterwards proves
    # every event of the hover was handled before we look.
    box = page.locator("#image").bounding_box()
    for i in range(12):
        page.mouse.move(box["x"] + 100 + i * 25, box["y"] + 150 + i * 10)
    field(page, "material.shininess").locator("input[type=number]").fill("123")
    scene = wait_full(page, "s.material.shininess === 123")
    assert scene["camera"]["eye"] == after_drag


def test_the_drag_holds_the_pointer_and_a_cancel_ends_it(page):
    """The image is not natively draggable, the drag captures the pointer, and a
    pointercancel (what the browser's own image drag sends) ends the drag for good."""
    assert page.evaluate("""() => { const img = document.getElementById('image');
        const ev = new DragEvent('dragstart', {cancelable: true, bubbles: true}); img.dispatchEvent(ev);
        return img.draggable === false && ev.defaultPrevented; }""")
    box = page.locator("#image").bounding_box()
    x, y = box["x"] + 200, box["y"] + 200
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 10, y)
    assert page.evaluate("() => document.getElementById('image').hasPointerCapture(window.__playground.dragPointer)")
    page.evaluate("() => document.getElementById('image').dispatchEvent(new PointerEvent('pointercancel', {pointerId: window.__playground.dragPointer, bubbles: true}))")
    eye = page.evaluate("() => window.__playground.scene().camera.eye")
    for i in range(1, 8):
        page.mouse.move(x + 10 + 15 * i, y + 3 * i)  # the button is still down: no orbit after the cancel
    page.mouse.up()
    field(page, "material.shininess").locator("input[type=number]").fill("124")
    scene = wait_full(page, "s.material.shininess === 124")
    assert scene["camera"]["eye"] == eye


def test_dragging_down_lifts_the_eye(page):
    drag(page, 0, 60)
    scene = wait_full(page, "s.camera.eye[1] > 1")
    _, elevation, _ = eye_angles(scene["camera"]["eye"])
    assert abs(elevation - 30) <= 2, elevation


def test_the_highlight_follows_the_drag(page):
    """The light stays in the world, the object turns with the pointer: a drag to the right
    moves the highlight right, a drag down moves it down."""
    before = image_stats(page)
    drag(page, 40, 0)
    wait_full(page, "s.camera.eye[0] < -0.5")
    right = image_stats(page)
    assert right["hx"] > before["hx"] + 0.03, (before, right)
    drag(page, 0, 40)
    wait_full(page, "s.camera.eye[1] > 0.5")
    down = image_stats(page)
    assert down["hy"] > right["hy"] + 0.03, (right, down)


def test_wheel_and_keys_zoom_both_ways_and_arrows_orbit(page):
    box = page.locator("#image").bounding_box()
    page.mouse.move(box["x"] + 200, box["y"] + 200)
    page.mouse.wheel(0, 100)  # one notch away: distance × 1.1
    scene = wait_full(page, "Math.hypot(...s.camera.eye) > 3.2")
    assert abs(eye_angles(scene["camera"]["eye"])[2] - 3.3) < 1e-3
    page.mouse.wheel(0, -100)
    page.mouse.wheel(0, -100)  # two notches closer: 3.3 / 1.1²
    scene = wait_full(page, "Math.hypot(...s.camera.eye) < 2.8")
    assert abs(eye_angles(scene["camera"]["eye"])[2] - 3 / 1.1) < 1e-3
    page.focus("#image")
    page.keyboard.press("+")
    scene = wait_full(page, "Math.hypot(...s.camera.eye) < 2.5")
    assert abs(eye_angles(scene["camera"]["eye"])[2] - 3 / 1.1 ** 2) < 1e-3
    page.keyboard.press("-")
    page.keyboard.press("-")
    scene = wait_full(page, "Math.hypot(...s.camera.eye) > 2.9")
    assert abs(eye_angles(scene["camera"]["eye"])[2] - 3) < 1e-3
    for _ in range(3):
        page.keyboard.press("ArrowRight")  # 5° a press, the way a drag right turns it
    scene = wait_full(page, "s.camera.eye[0] < -0.5")
    assert abs(eye_angles(scene["camera"]["eye"])[0] - (-15)) <= 0.5
    page.keyboard.press("ArrowDown")
    scene = wait_full(page, "s.camera.eye[1] > 0.1")
    assert abs(eye_angles(scene["camera"]["eye"])[1] - 5) <= 0.5
