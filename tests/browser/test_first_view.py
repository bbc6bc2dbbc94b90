"""A first view for a first-timer (issue 30, items 5 and 8): the basic sections open and the
advanced ones collapsed (and left as the student leaves them), every term explained on hover
and on focus, cel's colours and a physical light's units in words, and on a phone the
controls right under the image."""

from __future__ import annotations

import math

from tests.browser.playground import SHOWN_PIXELS, axe_violations, field, wait_applied, wait_full

SECTIONS = """() => [...document.querySelectorAll('#controls fieldset, #controls details')].map(e => ({
    kind: e.tagName.toLowerCase(), open: e.tagName === 'DETAILS' ? e.open : true,
    title: e.querySelector(':scope > legend, :scope > summary').textContent }))"""

BASIC = ("Mesh", "Shading", "Material", "Light 1", "Camera")
ADVANCED = ("Model transform", "Quality", "Output", "Environment", "Near and far planes", "Lighting space")


def sections(page) -> dict:
    return {s["title"].split(" (")[0]: s for s in page.evaluate(SECTIONS)}


def by_start(found: dict, start: str) -> dict:
    matches = [s for t, s in found.items() if t.startswith(start)]
    assert len(matches) == 1, (start, list(found))
    return matches[0]


def tip_of(page, selector: str):
    """The tooltip that the control names with aria-describedby."""
    ids = page.get_attribute(selector, "aria-describedby")
    assert ids, selector
    return page.locator(f"#{ids.split()[-1]}")


def js_number(x: float) -> str:
    """What sig(x) (Number(x.toPrecision(4))) prints as in the page."""
    s = repr(float(f"{x:.4g}"))
    return s[:-2] if s.endswith(".0") else s


def _open_everything(page):
    page.evaluate("() => document.querySelectorAll('#controls details').forEach(d => { d.open = true; })")
    page.focus('#controls .field[data-loc="material.shininess"] input[type=number]')
    tip_of(page, '#controls .field[data-loc="material.shininess"] input[type=number]').wait_for(state="visible")


def test_the_basic_sections_are_open_the_advanced_closed_and_a_choice_survives_a_redraw(page):
    assert axe_violations(page) == []
    found = sections(page)
    for title in BASIC:
        s = by_start(found, title)
        assert s["kind"] == "fieldset" and s["open"], s
    for title in ADVANCED:
        s = by_start(found, title)
        assert s["kind"] == "details" and not s["open"], s
    # What a first-timer changes is on screen; what is left for later is not.
    for loc in ("mesh", "shading", "lighting", "material.diffuse", "lights.0.type", "camera.eye"):
        assert field(page, loc).is_visible(), loc
    for loc in ("width", "msaa", "space", "output.exposure", "camera.near", "model.scale", "environment.cubemap"):
        assert not field(page, loc).is_visible(), loc

    page.click("#controls summary:text-matches('^Output')")
    page.click("#controls summary:text-is('Near and far planes')")
    assert field(page, "output.exposure").is_visible() and field(page, "camera.far").is_visible()
    # A structural edit draws the form again: what was opened stays open, the rest closed.
    page.select_option('#controls .field[data-loc="mesh"] select', "torus")
    wait_applied(page, "s.mesh.primitive === 'torus'")
    page.wait_for_function("() => document.querySelector('#controls .field[data-loc=\"mesh.major_radius\"]')")
    found = sections(page)
    assert by_start(found, "Output")["open"] and by_start(found, "Near and far planes")["open"]
    assert not by_start(found, "Quality")["open"] and not by_start(found, "Environment")["open"]
    assert field(page, "output.exposure").is_visible() and not field(page, "width").is_visible()
    # And one closed again stays closed.
    page.click("#controls summary:text-matches('^Output')")
    page.select_option('#controls .field[data-loc="mesh"] select', "cube")
    wait_applied(page, "s.mesh.primitive === 'cube'")
    page.wait_for_function("() => !document.querySelector('#controls .field[data-loc=\"mesh.major_radius\"]')")
    assert not by_start(sections(page), "Output")["open"]
    # Axe-clean with every section open and a tooltip shown.
    _open_everything(page)
    assert axe_violations(page) == []


def test_a_term_explains_itself_on_hover_and_on_keyboard_focus(page):
    # Hover: the label of a field made by material.js.
    shininess = '#controls .field[data-loc="material.shininess"] input[type=number]'
    tip = tip_of(page, shininess)
    assert not tip.is_visible()
    page.hover('#controls .field[data-loc="material.shininess"] label')
    tip.wait_for(state="visible")
    assert "Shininess n" in tip.inner_text() and "exponent" in tip.inner_text()
    page.mouse.move(1, 1)
    tip.wait_for(state="hidden")

    # Focus: a constant of lights.js, by the keyboard (Tab from the box before it).
    linear = '#controls .field[data-loc="lights.0.attenuation.linear"] input'
    page.focus('#controls .field[data-loc="lights.0.attenuation.constant"] input')
    page.keyboard.press("Tab")
    assert page.evaluate("() => document.activeElement.closest('.field').dataset.loc") == "lights.0.attenuation.linear"
    tip = tip_of(page, linear)
    tip.wait_for(state="visible")
    assert "c2" in tip.inner_text() and "per world unit" in tip.inner_text()
    page.keyboard.press("Escape")
    tip.wait_for(state="hidden")

    # A collapsed section's summary, and the page's own words (the timing line, the chart's).
    page.focus("#controls summary:text-matches('^Model transform')")
    tip = tip_of(page, "#controls summary:text-matches('^Model transform')")
    tip.wait_for(state="visible")
    assert "M = T·Rz·Ry·Rx·S" in tip.inner_text() and "scaled (S)" in tip.inner_text()
    page.hover("#timing")
    tip = tip_of(page, "#timing")
    tip.wait_for(state="visible")
    assert "compiled" in tip.inner_text() and "cached" in tip.inner_text() and "milliseconds" in tip.inner_text()
    pareto = ".tradeoff-panel [data-term=pareto]"
    page.focus(pareto)
    tip_of(page, pareto).wait_for(state="visible")
    assert "Pareto frontier" in tip_of(page, pareto).inner_text()

    # Every term the issue names has its line, with units where it has them.
    expected = {
        '#controls .field[data-loc="material.ambient"] input': "k_a",
        '#controls .field[data-loc="material.diffuse"] input': "k_d",
        '#controls .field[data-loc="material.specular"] input': "k_s",
        '#controls .field[data-loc="lights.0.attenuation.constant"] input': "c1",
        '#controls .field[data-loc="lights.0.attenuation.quadratic"] input': "per world unit²",
        '#controls .field[data-loc="lights.1.cutoff_deg"] input[type=number]': "half-angle, in degrees",
        '#controls .field[data-loc="lights.1.exponent"] input[type=number]': "f_spot = (cos γ)^exponent",
        '#controls .field[data-loc="lights.0.diffuse"] input': "W/sr",
        '#controls .field[data-loc="msaa"] select': "MSAA",
        '#controls .field[data-loc="space"] select': "Lighting space",
        '#controls .field[data-loc="camera.fov_y_deg"] input': "degrees",
        "[data-term=supersampling]": "s×s block",
        "#metrics [data-term=flip]": "FLIP",
        "#metrics [data-term=ssim]": "SSIM",
    }
    for selector, words in expected.items():
        assert words in tip_of(page, selector).text_content(), (selector, tip_of(page, selector).text_content())
    assert "W/m²" in tip_of(page, '#controls .field[data-loc="lights.0.diffuse"] input').text_content()


CEL_PIXELS = """async () => {
""" + SHOWN_PIXELS + """    let lit = 0, red = 0, g = 0, b = 0;
    for (let i = 0; i < d.length; i += 4) {
        const r = d[i];
        if (r < 60 || r > 240 || d[i + 1] > 240 || d[i + 2] > 240) continue;  // clear of the background, rounding and clipping
        lit++; red += d[i + 1] === 0 && d[i + 2] === 0; g += d[i + 1] / r; b += d[i + 2] / r;
    }
    return { lit, red: red / lit, g: g / lit, b: b / lit };
}"""


def test_cel_says_where_its_colours_come_from(page):
    page.select_option('#controls .field[data-loc="lighting"] select', "cel")
    scene = wait_full(page, "s.lighting === 'cel'")
    note = page.inner_text("#controls .cel-note")
    assert "the lecture's four reds" in note and "whatever the material's k_d" in note, note
    # The image says the same: the purple k_d is nowhere, the lit pixels are pure red (all but
    # the silhouette's, blended with the grey background by MSAA).
    pixels = page.evaluate(CEL_PIXELS)
    assert pixels["lit"] > 1000 and pixels["red"] > 0.99, pixels

    field(page, "cel.bands").locator("input").fill("3")
    scene = wait_full(page, "s.cel && s.cel.bands === 3")
    kd = scene["material"]["diffuse"]
    note = page.inner_text("#controls .cel-note")
    assert f"3 bands of the material's k_d ({', '.join(js_number(x) for x in kd)})" in note, note
    assert "k_d·(i + 1)/3" in note
    # Bands of k_d (k_a = 0): each lit pixel is k_d times a number, so G/R and B/R are k_d's.
    assert scene["material"]["ambient"] == [0, 0, 0]
    pixels = page.evaluate(CEL_PIXELS)
    assert abs(pixels["g"] - kd[1] / kd[0]) < 0.03 and abs(pixels["b"] - kd[2] / kd[0]) < 0.03, (pixels, kd)


def test_a_physical_lights_intensity_comes_with_a_scale(page):
    page.select_option('#controls .field[data-loc="lighting"] select', "ggx")
    scene = wait_full(page, "s.lighting === 'ggx'")
    light = scene["lights"][0]
    centre = scene.get("model", {}).get("translate", [0, 0, 0])
    d = math.dist(light["position"], centre)
    note = field(page, "lights.0.diffuse").locator(".term-note")
    # The server's default intensity, π/f_a(d) = π·d² under the inverse square (d > 1).
    text = note.inner_text()
    assert f"{js_number(math.pi * d * d)} W/sr at d = {js_number(d)}" in text, text
    assert "E = I·f_a(d) = 3.142 W/m² = π" in text and "white" in text, text

    # A colour typed in: the line follows without the form being drawn again.
    note.evaluate("e => { e.dataset.before = 'typing'; }")
    for box in field(page, "lights.0.diffuse").locator("input[type=number]").all():
        box.fill("10")
    wait_applied(page, "s.lights[0].diffuse && s.lights[0].diffuse.every(x => x === 10)")
    e = 10 / (d * d)
    text = note.inner_text()
    assert f"E = I·f_a(d) = {js_number(e)} W/m², {js_number(e / math.pi * 100)} % of π" in text, text
    assert note.get_attribute("data-before") == "typing"  # the same line, rewritten


def test_on_a_phone_the_controls_start_right_under_the_image(phone):
    image = phone.locator("#image").bounding_box()
    first = phone.locator("#controls > :first-child").bounding_box()
    control = phone.locator("#controls .field select, #controls .field input").first.bounding_box()
    gap = first["y"] - (image["y"] + image["height"])
    assert 0 <= gap <= 24, (gap, image, first)
    assert control["y"] + control["height"] <= 844, control  # the first control, without scrolling
    tab = phone.locator("#tab-scene").bounding_box()
    assert 0 <= tab["y"] and tab["y"] + tab["height"] <= image["y"], (tab, image)
    assert axe_violations(phone) == []
    _open_everything(phone)
    assert axe_violations(phone) == []


