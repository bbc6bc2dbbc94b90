"""The playground in a real browser (Debian's chromium, driven by Playwright)."""

from __future__ import annotations

import shutil

import pytest

from tests.live import LiveServer

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    d = tmp_path_factory.mktemp("browser")
    s = LiveServer(workers=2, asset_dir=str(d / "a"), jobs_db=str(d / "j.db"))
    yield s
    s.stop()


@pytest.fixture(scope="module")
def page(server):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        page.goto(server.url + "/")
        yield page
        browser.close()


def _image_loaded(page):
    page.wait_for_function("() => { const i = document.getElementById('image'); return i.complete && i.naturalWidth === 512; }")


def test_first_render_shows_an_image(page):
    _image_loaded(page)
    assert "draw;dur=" in page.inner_text("#timing")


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
    before = page.get_attribute("#image", "src")
    page.click("#run-shader")
    page.wait_for_function(f"() => document.getElementById('image').src !== {before!r}")
    assert page.inner_text("#compile-errors") == ""
    page.select_option("#variant", "blinn_phong")
    page.click("#compare")
    page.wait_for_selector("#metrics:not([hidden])")
    assert float(page.inner_text("#m-flip")) == 0.0 and page.inner_text("#m-max") == "0"
    # Against another model the metrics show the difference.
    page.select_option("#variant", "phong")
    page.click("#compare")
    page.wait_for_function("() => document.getElementById('m-max').textContent !== '0'")
    assert int(page.inner_text("#m-max")) > 10
    assert page.get_attribute("#heatmap", "src").startswith("data:image/png;base64,")


def test_api_errors_show_and_keep_the_last_image(page):
    src = page.get_attribute("#image", "src")
    page.fill("#scene", '{"lights": [{"type": "spot", "cutoff_deg": 120}]}')
    page.click("#render")
    page.wait_for_function("() => document.getElementById('error').textContent.length > 0")
    assert "lights.0.cutoff_deg" in page.inner_text("#error")
    assert page.get_attribute("#image", "src") == src
