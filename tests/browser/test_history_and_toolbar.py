"""Undo and redo, reset, downloads, copy as curl and the address, in a real browser."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from tests.browser.playground import drag, field, wait_applied, wait_full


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
