"""Undo and redo (scene and shader edits in one history), reset and the question it asks about
the student's shader, downloads, copy as curl and the address, in a real browser."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from tests.browser.playground import SHOWN_PIXELS, axe_violations, drag, field, open_editor, type_shader, wait_applied, wait_full

# Shaders whose image is known without the renderer: every pixel of the object one colour.
GREEN = "#version 410 core\nout vec4 c;\nvoid main() {\n    c = vec4(0.0, 1.0, 0.0, 1.0);\n}\n"
BLUE = "#version 410 core\nout vec4 c;\nvoid main() {\n    c = vec4(0.0, 0.0, 1.0, 1.0);\n}\n"

# The image shown, decoded: its size, the SHA-256 of its RGBA pixels, and the mean colour
# (0-255) of the pixels that are not the background (the object's).
DECODED = """async () => {
""" + SHOWN_PIXELS + """    const digest = Array.from(new Uint8Array(await crypto.subtle.digest('SHA-256', d)), (b) => b.toString(16).padStart(2, '0')).join('');
    const bg = (JSON.parse(window.__playground.lastScene).background || [0.1, 0.1, 0.1]).map((x) => x * 255);
    let n = 0; const sum = [0, 0, 0];
    for (let i = 0; i < d.length; i += 4) {
        if (Math.abs(d[i] - bg[0]) + Math.abs(d[i + 1] - bg[1]) + Math.abs(d[i + 2] - bg[2]) <= 6) continue;
        n++; for (let k = 0; k < 3; k++) sum[k] += d[i + k];
    }
    return { size: [c.width, c.height], digest, pixels: n, mean: sum.map((x) => x / Math.max(n, 1)) };
}"""


def decoded(page):
    return page.evaluate(DECODED)


def editor_text(page, stage="fragment"):
    return page.evaluate(f"() => window.__playground.editors.{stage}.text")


def run_shader(page, text):
    """The shader typed into the fragment editor and compiled: its image shown."""
    open_editor(page)
    type_shader(page, text)
    page.click("#run-shader")
    wait_full(page, f"s.shader && s.shader.fragment === {json.dumps(text)}")
    page.click("#tab-scene")


def is_green(image):
    r, g, b = image["mean"]
    return image["pixels"] > 1000 and g > 200 and r < 60 and b < 60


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


def test_reset_without_a_shader_asks_nothing(page):
    field(page, "material.shininess").locator("input[type=number]").fill("9")
    wait_full(page, "s.material.shininess === 9")
    page.click("#reset")
    wait_full(page, "s.material.shininess === 200")
    assert page.locator("#reset-dialog[open]").count() == 0


def test_reset_with_a_shader_asks_and_can_reset_it_too(page):
    fresh = decoded(page)  # the page's first image: the starting scene, built-in shading
    start = json.loads(page.input_value("#scene"))
    run_shader(page, GREEN)
    assert is_green(decoded(page))
    field(page, "material.shininess").locator("input[type=number]").fill("9")
    wait_full(page, "s.material.shininess === 9 && s.shader")
    undo_steps = page.evaluate("() => window.__playground.history.undo")
    page.click("#reset")
    dialog = page.get_by_role("dialog", name="Keep your shader?")
    dialog.wait_for()
    assert page.evaluate("() => document.activeElement.textContent") == "Keep my shader"
    assert axe_violations(page) == []
    dialog.get_by_role("button", name="Reset the shader too").click()
    wait_full(page, "!s.shader && s.material.shininess !== 9")
    assert json.loads(page.input_value("#scene")) == start
    assert editor_text(page) == "" and editor_text(page, "vertex") == ""
    assert not page.is_checked("#use-shader")
    assert page.evaluate("() => document.activeElement.id") == "reset"
    after = decoded(page)
    assert after["digest"] == fresh["digest"] and after["mean"] == fresh["mean"]
    # One step: Undo brings back the scene and the shader together.
    assert page.evaluate("() => window.__playground.history.undo") == undo_steps + 1
    page.click("#undo")
    wait_full(page, f"s.material.shininess === 9 && s.shader && s.shader.fragment === {json.dumps(GREEN)}")
    assert editor_text(page) == GREEN and page.is_checked("#use-shader")
    assert is_green(decoded(page))


def test_reset_can_keep_the_shader_and_cancel_changes_nothing(page):
    start = json.loads(page.input_value("#scene"))
    run_shader(page, GREEN)
    field(page, "material.shininess").locator("input[type=number]").fill("9")
    wait_full(page, "s.material.shininess === 9 && s.shader")
    before = (page.input_value("#scene"), page.evaluate("() => window.__playground.history"), page.url)
    for cancel in (lambda: page.get_by_role("button", name="Cancel").click(), lambda: page.keyboard.press("Escape")):
        page.click("#reset")
        page.get_by_role("dialog", name="Keep your shader?").wait_for()
        cancel()
        page.wait_for_selector("#reset-dialog", state="hidden")
        assert (page.input_value("#scene"), page.evaluate("() => window.__playground.history"), page.url) == before
        assert editor_text(page) == GREEN and page.is_checked("#use-shader")
    page.click("#reset")
    page.get_by_role("button", name="Keep my shader").click()
    wait_full(page, f"s.material.shininess !== 9 && s.shader && s.shader.fragment === {json.dumps(GREEN)}")
    assert json.loads(page.input_value("#scene")) == start
    assert editor_text(page) == GREEN and page.is_checked("#use-shader")
    assert is_green(decoded(page))


def test_shader_edits_join_undo_and_redo_in_order(page):
    run_shader(page, GREEN)  # the original source
    steps = page.evaluate("() => window.__playground.history.undo")
    page.click("#tab-shader")
    type_shader(page, BLUE)
    page.click("#run-shader")
    wait_full(page, f"s.shader && s.shader.fragment === {json.dumps(BLUE)}")
    page.click("#tab-scene")
    field(page, "material.shininess").locator("input[type=number]").fill("33")
    blue = wait_full(page, "s.material.shininess === 33 && s.shader")
    assert page.evaluate("() => window.__playground.history.undo") == steps + 2
    page.click("#undo")  # the shininess
    wait_full(page, "s.material.shininess === 200")
    assert editor_text(page) == BLUE
    page.click("#undo")  # the shader edit: the editor and the image follow
    wait_full(page, f"s.material.shininess === 200 && s.shader && s.shader.fragment === {json.dumps(GREEN)}")
    assert editor_text(page) == GREEN and is_green(decoded(page))
    page.click("#redo")
    wait_full(page, f"s.material.shininess === 200 && s.shader && s.shader.fragment === {json.dumps(BLUE)}")
    assert editor_text(page) == BLUE
    r, g, b = decoded(page)["mean"]
    assert b > 200 and r < 60 and g < 60
    page.click("#redo")
    assert wait_full(page, "s.material.shininess === 33") == blue
    # A burst of typing is one step; a compile (Ctrl+Enter) ends it.
    steps = page.evaluate("() => window.__playground.history.undo")
    page.click("#tab-shader")
    page.locator("#fragment-editor .cm-content").click()
    page.keyboard.press("Control+End")
    page.keyboard.type("// one")
    page.keyboard.press("Control+Enter")
    page.keyboard.type(" two")
    assert page.evaluate("() => window.__playground.history.undo") == steps + 2
    page.click("#undo")
    page.wait_for_function(f"() => window.__playground.editors.fragment.text === {json.dumps(BLUE + '// one')}")
    page.click("#undo")
    page.wait_for_function(f"() => window.__playground.editors.fragment.text === {json.dumps(BLUE)}")
