"""The playground in a real browser (Debian's chromium, driven by Playwright)."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from pathlib import Path

import pytest

from tests.live import LiveServer

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"]
# Screenshots of each test's end state, kept as artifacts (build/ is not committed).
ARTIFACTS = Path(os.environ.get("SHADEPLAY_ARTIFACTS", Path(__file__).resolve().parents[2] / "build" / "browser"))


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    d = tmp_path_factory.mktemp("browser")
    s = LiveServer(workers=2, asset_dir=str(d / "a"), jobs_db=str(d / "j.db"))
    yield s
    s.stop()


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield b
        b.close()


@pytest.fixture
def page(server, browser, request):
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    # Console errors count too, except the 422s a test provokes on purpose.
    page.on("console", lambda m: m.type == "error" and "422" not in m.text and errors.append(m.text))
    page.goto(server.url + "/")
    page.wait_for_function("() => window.__playground && window.__playground.applied > 0")
    yield page
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{request.node.name}.png"), full_page=True)
    assert not errors, errors
    page.close()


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


def test_dragging_orbits_the_camera_and_the_wheel_zooms(page):
    box = page.locator("#image").bounding_box()
    page.mouse.move(box["x"] + 200, box["y"] + 200)
    page.mouse.down()
    page.mouse.move(box["x"] + 260, box["y"] + 180, steps=4)
    page.mouse.up()
    wait_applied(page, "s.camera && s.camera.eye[0] !== 0")
    eye = applied_scene(page)["camera"]["eye"]
    assert abs(sum(x * x for x in eye) ** 0.5 - 3) < 1e-3  # same distance, another direction
    page.mouse.move(box["x"] + 200, box["y"] + 200)
    page.mouse.wheel(0, 120)
    wait_applied(page, "Math.hypot(...s.camera.eye) > 3.2")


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


def test_every_control_has_a_label(page):
    unlabelled = page.evaluate("""() => [...document.querySelectorAll('#controls input, #controls select')]
        .filter(e => !(e.id && document.querySelector(`label[for="${e.id}"]`)) && !e.getAttribute('aria-label'))
        .map(e => e.outerHTML)""")
    assert unlabelled == []


def test_narrow_window_has_no_sideways_scroll(server, browser):
    page = browser.new_page(viewport={"width": 480, "height": 800})
    page.goto(server.url + "/")
    page.wait_for_function("() => window.__playground && window.__playground.applied > 0")
    assert page.evaluate("() => document.documentElement.scrollWidth") <= 480
    page.close()


def test_compile_errors_point_at_the_students_lines(page):
    page.fill("#fragment", "#version 410 core\nout vec4 c;\nvoid main() {\n    c = vec4(nope);\n}\n")
    page.click("#run-shader")
    page.wait_for_selector("#compile-errors li")
    assert "fragment line 4" in page.inner_text("#compile-errors")
    marked = page.eval_on_selector_all("#fragment-gutter .error-line", "els => els.map(e => e.dataset.line)")
    assert marked == ["4"]


def test_lecture_example_renders_and_matches_the_builtin(page):
    page.click("#example")
    page.wait_for_function("() => document.getElementById('fragment').value.includes('Blinn-Phong')")
    page.click("#run-shader")
    wait_applied(page, "s.shader && s.shader.fragment.includes('Blinn-Phong')")
    assert page.inner_text("#compile-errors") == ""
    page.select_option("#variant", "blinn_phong")
    page.click("#compare")
    page.wait_for_selector("#metrics:not([hidden])")
    assert float(page.inner_text("#m-flip")) == 0.0 and page.inner_text("#m-max") == "0"
    page.select_option("#variant", "phong")
    page.click("#compare")
    page.wait_for_function("() => document.getElementById('m-max').textContent !== '0'")
    assert int(page.inner_text("#m-max")) > 10
