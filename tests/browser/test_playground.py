"""The playground in a real browser (Debian's chromium, driven by Playwright)."""

from __future__ import annotations

import hashlib
import json
import math
import os
import subprocess
import time
from pathlib import Path

import pytest

from tests.browser.chromium import chromium
from tests.live import LiveServer

# Screenshots of each test's end state, kept as artifacts (build/ is not committed).
ARTIFACTS = Path(os.environ.get("SHADEPLAY_ARTIFACTS", Path(__file__).resolve().parents[2] / "build" / "browser"))
AXE = Path(__file__).resolve().parent / "vendor" / "axe.min.js"


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    d = tmp_path_factory.mktemp("browser")
    s = LiveServer(workers=2, data_dir=d)
    yield s
    s.stop()


@pytest.fixture(scope="module")
def browser():
    with chromium() as b:
        yield b


def open_page(browser, server, request, viewport=None, color_scheme=None, url="/"):
    context = browser.new_context(viewport=viewport or {"width": 1280, "height": 800}, color_scheme=color_scheme, accept_downloads=True)
    context.grant_permissions(["clipboard-read", "clipboard-write"], origin=server.url)
    page = context.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: m.type == "error" and "422" not in m.text and errors.append(m.text))
    page.goto(server.url + url)
    page.wait_for_function("() => window.__playground && window.__playground.appliedFull > 0")
    return page, errors


@pytest.fixture
def page(server, browser, request):
    page, errors = open_page(browser, server, request)
    yield page
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{request.node.name}.png"), full_page=True)
    assert not errors, errors
    page.context.close()


@pytest.fixture
def phone(server, browser, request):
    page, errors = open_page(browser, server, request, viewport={"width": 390, "height": 844})
    yield page
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{request.node.name}.png"), full_page=False)
    assert not errors, errors
    page.context.close()


def image_digest(page) -> str:
    data = page.evaluate("""async () => {
        const r = await fetch(document.getElementById('image').src);
        const b = new Uint8Array(await r.arrayBuffer());
        return Array.from(b).join(',');
    }""")
    return hashlib.sha256(data.encode()).hexdigest()


def applied_scene(page) -> dict:
    return json.loads(page.evaluate("() => window.__playground.lastScene"))


def wait_applied(page, predicate_js: str):
    page.wait_for_function(f"() => {{ const s = JSON.parse(window.__playground.lastScene || 'null'); return s && ({predicate_js}); }}")


def field(page, loc: str):
    return page.locator(f'#controls .field[data-loc="{loc}"]')


def wait_full(page, predicate_js: str = "true"):
    """Until the image shown is a full-quality render of a scene for which the predicate holds."""
    page.wait_for_function(
        f"() => {{ const p = window.__playground; if (p.lastQuality !== 'full' || p.live.inflight) return false;"
        f" const s = JSON.parse(p.lastScene); return {predicate_js}; }}"
    )
    return applied_scene(page)


# What the shown image holds, decoded in the page: the sphere's pixels are those that differ
# from the background; V is the HSV value max(R, G, B), Y is Rec. 709 luminance; the
# highlight is the pixels with G > 140 (the default k_d has G = 0.2, so only k_s gets there).
IMAGE_STATS = """async () => {
    const img = document.getElementById('image');
    const bitmap = await createImageBitmap(await (await fetch(img.src)).blob());
    const c = new OffscreenCanvas(bitmap.width, bitmap.height), ctx = c.getContext('2d');
    ctx.drawImage(bitmap, 0, 0);
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    const bg = JSON.parse(window.__playground.lastScene).background || [0.1, 0.1, 0.1];
    let n = 0, v = 0, y = 0, hn = 0, hx = 0, hy = 0;
    for (let i = 0; i < d.length; i += 4) {
        const r = d[i], g = d[i + 1], b = d[i + 2];
        if (Math.abs(r - bg[0] * 255) + Math.abs(g - bg[1] * 255) + Math.abs(b - bg[2] * 255) <= 6) continue;
        n++; v += Math.max(r, g, b) / 255; y += (0.2126 * r + 0.7152 * g + 0.0722 * b) / 255;
        if (g > 140) { hn++; const p = i / 4; hx += p % c.width; hy += Math.floor(p / c.width); }
    }
    return { width: c.width, height: c.height, pixels: n, v: v / n, y: y / n, highlight: hn,
             hx: hn ? hx / hn / c.width : null, hy: hn ? hy / hn / c.height : null };
}"""


def image_stats(page) -> dict:
    return page.evaluate(IMAGE_STATS)


def eye_angles(eye):
    """Azimuth around y (degrees, atan2(x, z)) and elevation of an eye around the origin."""
    r = math.sqrt(sum(x * x for x in eye))
    return math.degrees(math.atan2(eye[0], eye[2])), math.degrees(math.asin(eye[1] / r)), r


def axe_violations(page, impacts=("serious", "critical")):
    page.add_script_tag(path=str(AXE))
    found = page.evaluate("async () => (await axe.run(document)).violations.map(v => ({id: v.id, impact: v.impact, nodes: v.nodes.map(n => n.target.join(' ')).slice(0, 5)}))")
    return [v for v in found if v["impact"] in impacts]


def test_first_render_shows_image_and_timing(page):
    page.wait_for_function("() => { const i = document.getElementById('image'); return i.complete && i.naturalWidth === 512; }")
    assert "draw" in page.inner_text("#timing") and "ms" in page.inner_text("#timing")


def test_moving_the_shininess_slider_changes_pixels_and_json(page):
    before = image_digest(page)
    applied = page.evaluate("() => window.__playground.applied")
    slider = field(page, "material.shininess").locator("input[type=range]")
    t0 = time.perf_counter()
    slider.fill("20")
    page.wait_for_function(f"() => window.__playground.applied > {applied}")
    latency_ms = (time.perf_counter() - t0) * 1e3
    print(f"slider to new picture: {latency_ms:.0f} ms")
    (ARTIFACTS / "slider-latency.txt").parent.mkdir(parents=True, exist_ok=True)
    (ARTIFACTS / "slider-latency.txt").write_text(f"{latency_ms:.0f} ms\n")
    assert applied_scene(page)["material"]["shininess"] == 20
    assert json.loads(page.input_value("#scene"))["material"]["shininess"] == 20
    assert image_digest(page) != before  # the pixels changed, not just the state


def test_switching_a_lights_type_swaps_its_fields(page):
    light = 'fieldset:has(> legend:text-matches("Light 1"))'
    assert page.locator(f"{light} >> text=c1 (constant)").count() == 1
    page.select_option('#controls .field[data-loc="lights.0.type"] select', "spot")
    wait_applied(page, "s.lights[0].type === 'spot'")
    assert page.locator(f"{light} >> text=Cutoff").count() == 1
    page.select_option('#controls .field[data-loc="lights.0.type"] select', "directional")
    wait_applied(page, "s.lights[0].type === 'directional'")
    assert page.locator(f"{light} >> text=c1 (constant)").count() == 0
    assert page.locator(f"{light} >> text=Cutoff").count() == 0
    assert page.locator(f"{light} >> text=Position").count() == 0


def test_a_control_updates_json_url_and_image(page):
    box = field(page, "material.shininess").locator("input[type=number]")
    box.fill("37")
    wait_applied(page, "s.material.shininess === 37")
    assert json.loads(page.input_value("#scene"))["material"]["shininess"] == 37
    assert "shininess%22%3A37" in page.url


def test_superseded_renders_never_win(page):
    box = field(page, "material.shininess").locator("input[type=number]")
    for value in ("5", "15", "25", "35", "45", "55"):
        box.fill(value)
        page.wait_for_timeout(30)
    wait_applied(page, "s.material.shininess === 55")
    page.wait_for_timeout(600)  # nothing older may land after the newest
    assert applied_scene(page)["material"]["shininess"] == 55


def test_each_light_type_shows_only_its_fields(page):
    page.select_option("#add-light-type", "directional")
    page.click("#add-light")
    page.select_option("#add-light-type", "spot")
    page.click("#add-light")
    wait_applied(page, "s.lights.length === 3")
    directional = page.locator("fieldset:has(> legend:text('Light 2: directional'))")
    spot = page.locator("fieldset:has(> legend:text('Light 3: spot'))")
    assert directional.locator("text=c1 (constant)").count() == 0 and directional.locator("text=Cutoff").count() == 0
    assert spot.locator("text=Cutoff").count() == 1 and spot.locator("text=c1 (constant)").count() == 1
    assert spot.locator("canvas.spot-plot").count() == 1 and directional.locator("canvas").count() == 0
    page.click("text=Remove light 2")
    wait_applied(page, "s.lights.length === 2 && s.lights[1].type === 'spot'")


def test_attenuation_plot_follows_the_constants(page):
    canvas = "#controls canvas.attenuation-plot"
    before = page.eval_on_selector(canvas, "c => c.toDataURL()")
    field(page, "lights.0.attenuation.quadratic").locator("input").fill("0.5")
    wait_applied(page, "s.lights[0].attenuation?.quadratic === 0.5")
    after = page.eval_on_selector(canvas, "c => c.toDataURL()")
    assert before != after


def test_error_shows_beside_the_control_and_the_image_stays(page):
    page.select_option("#add-light-type", "spot")
    page.click("#add-light")
    wait_applied(page, "s.lights.length === 2")
    src = page.get_attribute("#image", "src")
    field(page, "lights.1.cutoff_deg").locator("input[type=number]").fill("120")
    page.wait_for_function("() => document.querySelector('.field[data-loc=\"lights.1.cutoff_deg\"] .field-error').textContent.length > 0")
    assert "90" in field(page, "lights.1.cutoff_deg").locator(".field-error").inner_text()
    assert page.get_attribute("#image", "src") == src


def test_the_url_restores_the_scene_exactly(page, browser, server):
    field(page, "material.shininess").locator("input[type=number]").fill("77")
    page.select_option('#controls .field[data-loc="shading"] select', "gouraud")
    wait_applied(page, "s.shading === 'gouraud' && s.material.shininess === 77")
    url = page.url
    other = browser.new_page()
    other.goto(url)
    other.wait_for_function("() => window.__playground && window.__playground.applied > 0")
    assert json.loads(other.input_value("#scene")) == json.loads(page.input_value("#scene"))
    other.close()


def test_editing_the_json_updates_the_controls(page):
    scene = json.loads(page.input_value("#scene"))
    scene["material"]["shininess"] = 12
    page.fill("#scene", json.dumps(scene))
    wait_applied(page, "s.material.shininess === 12")
    assert field(page, "material.shininess").locator("input[type=number]").input_value() == "12"


def test_compare_gouraud_and_phong_at_low_tessellation(page):
    field(page, "mesh.subdivisions").locator("input").fill("1")
    wait_applied(page, "s.mesh.subdivisions === 1")
    page.select_option("#compare-field", "shading")
    page.select_option("#compare-a", "gouraud")
    page.select_option("#compare-b", "phong")
    page.click("#compare-variants")
    page.wait_for_selector("#compare-results:not([hidden])")
    page.wait_for_function("() => document.getElementById('cmp-psnr').textContent !== ''")
    assert float(page.inner_text("#cmp-psnr")) < 40 and int(page.inner_text("#cmp-max")) > 50
    assert float(page.inner_text("#cmp-flip")) > 0.01
    assert page.get_attribute("#compare-heatmap", "src").startswith("data:image/png")


def test_tradeoff_plot_and_applying_a_point(page):
    """Measure the trade at 64², then click the most accurate frontier point: the scene takes
    its settings (msaa, shading, tessellation, quality) and renders with them."""
    page.select_option("#tradeoff-size", "64")
    page.click("#tradeoff-run")
    page.wait_for_function("() => window.__playground.tradeoff && window.__playground.tradeoff.count > 0", timeout=120_000)
    t = page.evaluate("() => window.__playground.tradeoff")
    assert t["count"] == 72 and len(t["frontier"]) >= 2
    best = t["frontier"][-1]  # the frontier runs from fast to accurate
    point = t["points"][best]
    assert point["rmse"] == min(p["rmse"] for p in t["points"])
    x, y = t["at"][best]
    box = page.locator("#tradeoff-plot").bounding_box()
    scale = box["width"] / 560
    page.mouse.click(box["x"] + x * scale, box["y"] + y * scale)
    settings = point["settings"]
    wait_applied(page, f"s.msaa === {settings['msaa']} && s.shading === '{settings['shading']}' && "
                       f"s.mesh.subdivisions === {settings['tessellation']} && s.quality && "
                       f"s.quality.supersample === {settings['supersample']} && s.quality.precision === '{settings['precision']}'")
    assert "RMSE" in page.inner_text("#tradeoff-picked")
    # The plot is drawn: the canvas has ink where the picked point is.
    ink = page.evaluate(f"() => Array.from(document.getElementById('tradeoff-plot').getContext('2d').getImageData({int(x)} - 2, {int(y)} - 2, 5, 5).data).some((v, i) => i % 4 === 3 && v > 0)")
    assert ink


def test_tradeoff_with_baked_maps_applies_the_baked_scene(page):
    """With baked maps the sweep has 24 settings, a third of them baked; a baked point,
    clicked, makes the scene the unlit one that shows its stored map, and it renders."""
    page.select_option("#tradeoff-size", "64")
    page.check("#tradeoff-bake")
    page.click("#tradeoff-run")
    page.wait_for_function("() => window.__playground.tradeoff && window.__playground.tradeoff.count > 0", timeout=120_000)
    t = page.evaluate("() => window.__playground.tradeoff")
    assert t["count"] == 24
    baked = [i for i, p in enumerate(t["points"]) if p["settings"]["bake"]]
    assert len(baked) == 16
    # The baked point drawn farthest from any other, so that the click picks it.
    def alone(i):
        return min((t["at"][i][0] - t["at"][j][0]) ** 2 + (t["at"][i][1] - t["at"][j][1]) ** 2 for j in range(t["count"]) if j != i)
    pick = max(baked, key=alone)
    x, y = t["at"][pick]
    box = page.locator("#tradeoff-plot").bounding_box()
    scale = box["width"] / 560
    page.mouse.click(box["x"] + x * scale, box["y"] + y * scale)
    asset = t["points"][pick]["scene"]["material"]["diffuse_map"]
    wait_applied(page, f"s.lighting === 'unlit' && s.material.diffuse_map === '{asset}'")
    assert page.inner_text("#error") == ""


# --- 1. orbit: pointer capture, sensitivity, direction, hover, wheel and keys -----------------

def drag(page, dx, dy, steps=10, start=(0.5, 0.5)):
    box = page.locator("#image").bounding_box()
    x, y = box["x"] + box["width"] * start[0], box["y"] + box["height"] * start[1]
    page.mouse.move(x, y)
    page.mouse.down()
    for i in range(1, steps + 1):
        page.mouse.move(x + dx * i / steps, y + dy * i / steps)
    page.mouse.up()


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


# --- 2. frames while you drag ---------------------------------------------------------------

def slide(page, loc, fractions, hold_each=None):
    """Drag the range of a slider field through the given fractions of its width; after each
    move, hold_each(frames before the move) runs with the button still down."""
    box = field(page, loc).locator("input[type=range]").bounding_box()
    y = box["y"] + box["height"] / 2
    x = lambda f: box["x"] + 8 + (box["width"] - 16) * f
    page.mouse.move(x(fractions[0]), y)
    page.mouse.down()
    for f in fractions[1:]:
        n = page.evaluate("() => window.__playground.live.stats.frames.length")
        page.mouse.move(x(f), y)
        if hold_each:
            hold_each(n)
    return lambda: page.mouse.up()


def test_a_slider_drag_shows_preview_frames_one_render_at_a_time(page):
    stats0 = page.evaluate("() => window.__playground.live.stats.frames.length")
    frames_seen = []

    def wait_for_a_frame(n):
        page.wait_for_function(f"() => window.__playground.live.stats.frames.length > {n}")
        frames_seen.append(page.evaluate("() => [window.__playground.lastQuality, JSON.parse(window.__playground.lastScene).width]"))

    # Shininess from 20 to 200 of 1000 in 8 moves, each waiting for a new image: with the old
    # debounce no image came while the input kept moving.
    release = slide(page, "material.shininess", [0.02 + 0.025 * i for i in range(9)], hold_each=wait_for_a_frame)
    assert len(frames_seen) == 8
    assert all(q == "preview" and w == 256 for q, w in frames_seen), frames_seen  # half size, during the drag
    assert page.inner_text("#quality-badge").startswith("preview")
    t0 = time.perf_counter()
    release()
    wait_full(page, "s.width === 512")
    print(f"release to full quality: {(time.perf_counter() - t0) * 1e3:.0f} ms")
    live = page.evaluate("() => ({max: window.__playground.live.maxInflight, sent: window.__playground.live.stats.sent.length})")
    assert live["max"] == 1  # never two renders out at once
    assert page.evaluate("() => window.__playground.live.stats.frames.length") > stats0 + 8
    assert page.inner_text("#quality-badge").startswith("full quality")
    assert "MSAA 4" in page.inner_text("#quality-badge")


def test_the_preview_setting_is_visible_and_honoured(page):
    page.select_option("#preview-quality", "1")
    seen = []
    release = slide(page, "material.shininess", [0.1, 0.2, 0.3],
                    hold_each=lambda n: (page.wait_for_function(f"() => window.__playground.live.stats.frames.length > {n} && !window.__playground.live.inflight"),
                                       seen.append(page.evaluate("() => window.__playground.lastQuality"))))
    release()
    assert seen and set(seen) == {"full"}
    page.select_option("#preview-quality", "0.25")
    release = slide(page, "material.shininess", [0.3, 0.35, 0.4], hold_each=lambda n: page.wait_for_function(f"() => window.__playground.live.stats.frames.length > {n} && window.__playground.lastQuality === 'preview'"))
    assert json.loads(page.evaluate("() => window.__playground.lastScene"))["width"] == 128
    release()
    wait_full(page, "s.width === 512")


def test_more_shininess_makes_a_smaller_highlight(page):
    areas = {}
    for n in (20, 100, 500):
        field(page, "material.shininess").locator("input[type=number]").fill(str(n))
        wait_full(page, f"s.material.shininess === {n}")
        areas[n] = image_stats(page)["highlight"]
    assert areas[20] > 1.5 * areas[100] > 0 and areas[100] > 1.5 * areas[500] > 0, areas


# --- 5. every model lit in the default scene, the attenuation the server applies ----------------

def test_every_lighting_model_shows_a_lit_sphere_from_the_default_scene(page):
    """Mean over the sphere's pixels: HSV value V ≥ 0.15 for every model, and Rec. 709
    luminance Y ≥ 0.15 for the physically based ones (cel's red table has Y = 0.21·V, and
    Lambert's default gives Y 0.146, so Y cannot be the test for those)."""
    models = page.evaluate("async () => (await (await fetch('/v1/schema')).json()).properties.lighting.enum")
    assert {"normalized_phong", "normalized_blinn_phong", "ggx"} <= set(models)
    for model in models:
        page.click("#reset")
        wait_full(page, "s.lighting === 'blinn_phong' && s.lights[0].diffuse === undefined")
        page.select_option('#controls .field[data-loc="lighting"] select', model)
        wait_full(page, f"s.lighting === '{model}'")
        stats = image_stats(page)
        assert stats["pixels"] > 100_000
        assert stats["v"] >= 0.15, (model, stats)
        if model in ("normalized_phong", "normalized_blinn_phong", "ggx"):
            assert stats["y"] >= 0.15, (model, stats)


def test_the_form_and_plot_show_the_attenuation_the_server_applies(page):
    def constants():
        return [float(field(page, f"lights.0.attenuation.{k}").locator("input").input_value()) for k in ("constant", "linear", "quadratic")]

    plot = "#controls canvas.attenuation-plot"
    assert constants() == [1, 0, 0]
    d = float(page.get_attribute(plot, "data-marker"))
    assert abs(d - math.sqrt(3) * 100) < 0.01  # the marker sits at the light's real distance
    assert page.get_attribute(plot, "data-ticks") == "0.1,1,10,100,1000" and page.get_attribute(plot, "data-axis") == "log"
    assert float(page.get_attribute(plot, "data-value")) == 1
    page.select_option('#controls .field[data-loc="lighting"] select', "ggx")
    scene = wait_full(page, "s.lighting === 'ggx'")
    assert constants() == [0, 0, 1]
    assert "inverse square" in page.inner_text('#controls .attenuation-origin')
    assert abs(float(page.get_attribute(plot, "data-value")) - 1 / 30000) < 1e-7
    # The light is physically sensible by the server's default intensity, π·d² (docs/models.md):
    # the playground changes no colour and shows the value the server applies.
    assert "diffuse" not in scene["lights"][0] and "specular" not in scene["lights"][0]
    shown = float(field(page, "lights.0.diffuse").locator("input[type=number]").first.input_value())
    assert abs(shown - math.pi * 30000) / (math.pi * 30000) < 1e-3
    assert "π·d²" in page.inner_text("#lights-note")
    assert "attenuation" not in scene["lights"][0]  # the server's own default applies
    # Editing one constant writes all three, so the others stay what was shown.
    field(page, "lights.0.attenuation.linear").locator("input").fill("0.01")
    scene = wait_full(page, "s.lights[0].attenuation && s.lights[0].attenuation.linear === 0.01")
    assert scene["lights"][0]["attenuation"] == {"constant": 0, "linear": 0.01, "quadratic": 1}
    # Back to a lecture model: the colours are SCENE.md's (1, 1, 1) again, nothing to undo.
    page.select_option('#controls .field[data-loc="lighting"] select', "blinn_phong")
    scene = wait_full(page, "s.lighting === 'blinn_phong'")
    assert "diffuse" not in scene["lights"][0]
    assert float(field(page, "lights.0.diffuse").locator("input[type=number]").first.input_value()) == 1


def test_exposure_and_transform_come_from_the_schema_and_change_the_image(page):
    schema = page.evaluate("async () => (await (await fetch('/v1/schema')).json())")
    enum = schema["$defs"]["Output"]["properties"]["transform"]["enum"]
    options = field(page, "output.transform").locator("option").all_inner_texts()
    assert options == enum == ["none", "srgb", "aces"]
    before = image_stats(page)
    page.select_option('#controls .field[data-loc="output.transform"] select', "srgb")
    scene = wait_full(page, "s.output && s.output.transform === 'srgb'")
    assert scene["output"]["transform"] == "srgb" and image_stats(page)["v"] > before["v"]  # the encoding brightens
    field(page, "output.exposure").locator("input[type=number]").fill("-2")
    wait_full(page, "s.output && s.output.exposure === -2")
    assert image_stats(page)["v"] < before["v"]


def test_spot_plot_has_ticks_and_a_cutoff_marker(page):
    page.select_option('#controls .field[data-loc="lights.0.type"] select', "spot")
    wait_full(page, "s.lights[0].type === 'spot'")
    plot = "#controls canvas.spot-plot"
    assert page.get_attribute(plot, "data-ticks") == "0,30,60,90"
    assert float(page.get_attribute(plot, "data-marker")) == 30
    field(page, "lights.0.cutoff_deg").locator("input[type=number]").fill("12.5")
    wait_full(page, "s.lights[0].cutoff_deg === 12.5")
    assert float(page.get_attribute(plot, "data-marker")) == 12.5
    assert float(page.get_attribute(plot, "data-object")) == 0  # the default spot points at the sphere


# --- 6. errors beside their control, in words, all of them ----------------------------------

def test_upload_errors_appear_at_the_upload_control(page, tmp_path):
    bad = tmp_path / "broken.obj"
    bad.write_text("this is not a mesh\nf 1 2 9\n")
    field(page, "mesh.asset").locator("input[type=file]").set_input_files(str(bad))
    error = field(page, "mesh.asset").locator(".field-error")
    page.wait_for_function("() => document.querySelector('.field[data-loc=\"mesh.asset\"] .field-error').textContent.length > 0")
    text = error.inner_text()
    assert "Traceback" not in text and "File \"" not in text
    assert page.inner_text("#error") == ""  # not under the image
    assert field(page, "mesh.asset").locator("input[type=file]").get_attribute("aria-invalid") == "true"


def test_a_two_field_error_goes_to_the_field_the_user_edited(page):
    field(page, "lights.0.attenuation.constant").locator("input").fill("0")  # c1 = c2 = c3 = 0
    page.wait_for_function("() => document.querySelector('.field[data-loc=\"lights.0.attenuation.constant\"] .field-error').textContent.length > 0")
    assert "divides by zero" in field(page, "lights.0.attenuation.constant").locator(".field-error").inner_text()
    assert field(page, "lights.0.attenuation.quadratic").locator(".field-error").inner_text() == ""


def test_every_error_is_listed_beside_its_control(page):
    scene = json.loads(page.input_value("#scene"))
    scene["material"]["shininess"] = -1
    scene["camera"]["fov_y_deg"] = 0
    page.fill("#scene", json.dumps(scene))
    page.wait_for_function("() => document.querySelector('.field[data-loc=\"camera.fov_y_deg\"] .field-error').textContent.length > 0")
    assert field(page, "material.shininess").locator(".field-error").inner_text() != ""
    assert "more)" not in page.inner_text("body")
    assert "2 errors" in page.inner_text("#error")


# --- 7. layout ---------------------------------------------------------------------------------

def test_the_image_keeps_its_aspect_ratio(page):
    field(page, "width").locator("input").fill("256")
    wait_full(page, "s.width === 256 && s.height === 512")
    box = page.locator("#image").bounding_box()
    assert abs(box["width"] / box["height"] - 0.5) < 0.01, box
    assert page.evaluate("() => document.getElementById('image').naturalWidth") == 256


def test_on_a_phone_the_image_stays_on_screen_and_nothing_scrolls_sideways(phone):
    assert phone.evaluate("() => document.documentElement.scrollWidth") <= 390
    wide = phone.evaluate("""() => [...document.querySelectorAll('#controls *')]
        .filter(e => e.getBoundingClientRect().right > 390.5).map(e => e.outerHTML.slice(0, 80))""")
    assert wide == []
    field(phone, "lights.0.attenuation.quadratic").scroll_into_view_if_needed()
    assert phone.evaluate("() => window.scrollY") > 600
    box = phone.locator("#image").bounding_box()
    assert box["y"] >= -1 and box["y"] + box["height"] <= 844 * 0.5, box  # on screen, and leaves room to edit
    assert phone.evaluate("() => document.documentElement.scrollWidth") <= 390


def test_the_preset_menu_has_a_sane_width(page):
    width = page.locator('#controls .field[data-loc="material.preset"] select').bounding_box()["width"]
    assert 120 <= width <= 320, width


def test_a_light_theme_follows_prefers_color_scheme(server, browser, request):
    colours = {}
    for scheme in ("light", "dark"):
        page, errors = open_page(browser, server, request, color_scheme=scheme)
        colours[scheme] = page.evaluate("() => getComputedStyle(document.body).backgroundColor")
        if scheme == "light":
            ARTIFACTS.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(ARTIFACTS / "light-theme.png"))
        assert not errors
        page.context.close()
    light = [int(x) for x in colours["light"][4:-1].split(",")]
    dark = [int(x) for x in colours["dark"][4:-1].split(",")]
    assert min(light) > 200 and max(dark) < 60, colours


def test_blob_urls_are_revoked(page):
    for n in range(5, 50, 5):
        field(page, "material.shininess").locator("input[type=number]").fill(str(n))
        wait_full(page, f"s.material.shininess === {n}")
    urls = page.evaluate("() => window.__playground.urls")
    assert urls["created"] >= 10 and urls["created"] - urls["revoked"] <= 1, urls


# --- 4. undo, reset, downloads, curl --------------------------------------------------------

def test_undo_and_redo_over_scene_edits(page):
    field(page, "material.shininess").locator("input[type=number]").fill("33")
    wait_full(page, "s.material.shininess === 33")
    page.select_option('#controls .field[data-loc="shading"] select', "flat")
    wait_full(page, "s.shading === 'flat'")
    page.locator("#image").focus()
    page.keyboard.press("Control+z")
    scene = wait_full(page, "s.shading === 'phong'")
    assert scene["material"]["shininess"] == 33
    page.keyboard.press("Control+z")
    wait_full(page, "s.material.shininess === 200")
    page.keyboard.press("Control+Shift+z")
    scene = wait_full(page, "s.material.shininess === 33")
    assert scene["shading"] == "phong"
    page.click("#redo")
    wait_full(page, "s.shading === 'flat' && s.material.shininess === 33")
    # A drag is one step, not one per pixel.
    drag(page, 60, 0, steps=12)
    wait_full(page, "s.camera.eye[0] < -1")
    page.click("#undo")
    scene = wait_full(page, "s.camera.eye[0] === 0")
    assert scene["shading"] == "flat"


def test_reset_restores_the_schemas_defaults(page):
    defaults = json.loads(page.input_value("#scene"))
    field(page, "material.shininess").locator("input[type=number]").fill("9")
    page.select_option('#controls .field[data-loc="lighting"] select', "ggx")
    wait_full(page, "s.lighting === 'ggx'")
    page.click("#reset")
    wait_full(page, "s.lighting === 'blinn_phong' && s.material.shininess === 200")
    assert json.loads(page.input_value("#scene")) == defaults
    schema = page.evaluate("async () => (await (await fetch('/v1/schema')).json())")
    assert defaults["material"]["shininess"] == schema["$defs"]["Material"]["properties"]["shininess"]["default"]
    assert defaults["camera"] == schema["properties"]["camera"]["default"]


def test_download_png_and_scene_json(page, tmp_path):
    with page.expect_download() as d:
        page.click("#download-png")
    png = Path(d.value.path()).read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and int.from_bytes(png[16:20], "big") == 512
    with page.expect_download() as d:
        page.click("#download-json")
    assert d.value.suggested_filename == "scene.json"
    assert json.loads(Path(d.value.path()).read_text()) == json.loads(page.input_value("#scene"))


def test_copy_as_curl_is_the_exact_render(page, tmp_path, server):
    field(page, "material.shininess").locator("input[type=number]").fill("42")
    wait_full(page, "s.material.shininess === 42")
    page.click("#copy-curl")
    page.wait_for_function("() => window.__playground.copied")
    command = page.evaluate("() => navigator.clipboard.readText()")
    assert command.startswith("curl ") and "/v1/render" in command
    subprocess.run(["bash", "-c", command], cwd=tmp_path, check=True, timeout=60)
    shown = page.evaluate("async () => Array.from(new Uint8Array(await (await fetch(document.getElementById('image').src)).arrayBuffer()))")
    assert (tmp_path / "shadeplay.png").read_bytes() == bytes(shown)


# --- 3. the shader editor ---------------------------------------------------------------------

BROKEN = "#version 410 core\nout vec4 c;\nvoid main() {\n    c = vec4(nope);\n}\n"


def open_editor(page):
    page.click("#tab-shader")
    page.wait_for_function("() => window.__playground.editorReady")


def type_shader(page, text, stage="fragment"):
    page.locator(f"#{stage}-editor .cm-content").fill(text)


def test_the_editor_sits_beside_the_image(page):
    open_editor(page)
    image, editor = page.locator("#image").bounding_box(), page.locator("#fragment-editor .cm-editor").bounding_box()
    assert editor["x"] >= image["x"] + image["width"] - 1  # to its right
    assert editor["y"] < image["y"] + image["height"]  # level with it, not below the form
    assert page.locator("#fragment-editor .cm-lineNumbers").count() == 1


def test_glsl_is_highlighted_and_ctrl_enter_compiles_with_error_markers(page):
    open_editor(page)
    type_shader(page, BROKEN)
    colour = lambda text: page.evaluate(f"""() => {{ const s = [...document.querySelectorAll('#fragment-editor .cm-line span')].find(e => e.textContent === '{text}');
        return s ? getComputedStyle(s).color : null; }}""")
    plain = page.evaluate("() => getComputedStyle(document.querySelector('#fragment-editor .cm-content')).color")
    assert colour("vec4") not in (None, plain) and colour("void") not in (None, plain)
    page.locator("#fragment-editor .cm-content").press("Control+Enter")
    page.wait_for_selector("#compile-errors li")
    assert "fragment line 4" in page.inner_text("#compile-errors")
    marker_lines = page.evaluate("""() => [...document.querySelectorAll('#fragment-editor .cm-gutter-lint .cm-gutterElement')]
        .filter(e => e.querySelector('.cm-lint-marker-error')).map(e => {
            const top = e.getBoundingClientRect().top;
            const line = [...document.querySelectorAll('#fragment-editor .cm-lineNumbers .cm-gutterElement')].find(n => Math.abs(n.getBoundingClientRect().top - top) < 2);
            return line && line.textContent; })""")
    assert marker_lines == ["4"]
    page.hover("#fragment-editor .cm-lint-marker-error")
    page.wait_for_selector(".cm-tooltip-lint")
    assert "nope" in page.inner_text(".cm-tooltip-lint")


def test_the_lecture_example_renders_and_matches_the_builtin(page):
    open_editor(page)
    page.click("#example")
    page.wait_for_function("() => window.__playground.editors.fragment.text.includes('Blinn-Phong')")
    page.click("#run-shader")
    wait_full(page, "s.shader && s.shader.fragment.includes('Blinn-Phong')")
    assert page.inner_text("#compile-errors") == ""
    page.select_option("#variant", "blinn_phong")
    page.click("#compare")
    page.wait_for_selector("#metrics:not([hidden])")
    assert float(page.inner_text("#m-flip")) == 0.0 and page.inner_text("#m-max") == "0"
    page.select_option("#variant", "phong")
    page.click("#compare")
    page.wait_for_function("() => document.getElementById('m-max').textContent !== '0'")
    assert int(page.inner_text("#m-max")) > 10


def test_the_dialect_picker_offers_the_schemas_dialects(page):
    schema = page.evaluate("async () => (await (await fetch('/v1/schema')).json())")
    dialect = schema["$defs"].get("Shader", {}).get("properties", {}).get("dialect")
    open_editor(page)
    if dialect is None:
        assert page.locator("#dialect-field").is_hidden()
        return
    enum = dialect.get("enum") or next(b["enum"] for b in dialect.get("anyOf", []) if "enum" in b)
    assert page.eval_on_selector_all("#dialect option", "os => os.map(o => o.value)") == enum
    assert page.locator("#dialect").is_visible()


def test_the_shader_is_kept_in_the_url_and_shared_by_copy_link(page, browser, server, request):
    open_editor(page)
    source = "// kept in the address\n" + BROKEN.replace("nope", "0.5")
    type_shader(page, source)
    page.wait_for_function("() => location.hash.includes('&shader=')")
    page.click("#copy-link")
    page.wait_for_function("() => window.__playground.copied")
    link = page.evaluate("() => navigator.clipboard.readText()")
    assert "&shader=" in link and "kept" not in link  # compressed, not plain text
    other, errors = open_page(browser, server, request, url=link[len(server.url):])
    other.wait_for_function("() => window.__playground.editorReady")
    assert other.evaluate("() => window.__playground.editors.fragment.text") == source
    assert not errors
    other.context.close()
    page.reload()
    page.wait_for_function("() => window.__playground.editorReady")
    assert page.evaluate("() => window.__playground.editors.fragment.text") == source


def test_the_composed_glsl_follows_the_scene(page):
    open_editor(page)
    page.click("#composed summary")
    page.wait_for_function("() => window.__playground.composedKey && window.__playground.composedKey.lighting === 'blinn_phong'")
    page.click("#tab-scene")
    page.select_option('#controls .field[data-loc="lighting"] select', "lambert")
    page.wait_for_function("() => window.__playground.composedKey.lighting === 'lambert'")
    assert "lambert" in page.inner_text("#glsl")


# --- 8. accessibility -----------------------------------------------------------------------

def test_axe_finds_no_serious_or_critical_violations(page):
    assert axe_violations(page) == []
    open_editor(page)
    page.locator("#vertex-details summary").click()
    assert axe_violations(page) == []


def test_axe_on_a_phone(phone):
    assert axe_violations(phone) == []


def test_every_control_has_a_label(page):
    open_editor(page)
    page.locator("#vertex-details summary").click()
    page.click("#tab-scene")
    unlabelled = page.evaluate("""() => [...document.querySelectorAll('input, select, textarea, button, [contenteditable=true]')]
        .filter(e => !(e.id && document.querySelector(`label[for="${e.id}"]`)) && !e.closest('label') && !e.getAttribute('aria-label')
                     && !e.getAttribute('aria-labelledby') && !(e.tagName === 'BUTTON' && e.textContent.trim()))
        .map(e => e.outerHTML.slice(0, 120))""")
    assert unlabelled == []
