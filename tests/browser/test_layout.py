"""The playground's layout in a real browser: the image's aspect ratio, a phone's screen, the
preset menu's width, the light theme."""

from __future__ import annotations

from tests.browser.playground import ARTIFACTS, field, open_page, wait_full


def test_the_image_keeps_its_aspect_ratio(page):
    page.click("#controls summary:text-matches('^Quality')")  # an advanced section: collapsed at first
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
