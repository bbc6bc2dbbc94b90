"""The playground's starting scene teaches (issue 30, item 2): a point light near enough that
attenuation shows, a spot whose cone edge crosses the sphere, captions that follow edits, a
type switch that keeps what still means something, plots on scales that fit, and sliders
for the light's position.

The images are checked against the geometry, not against the renderer: each pixel's ray is
intersected with the unit sphere here (numpy), and what a light does there comes from
SCENE.md's closed forms."""

from __future__ import annotations

import base64
import io
import json
import math
from urllib.parse import quote

import numpy as np
from PIL import Image

from tests.browser.playground import AXE, field, open_page, wait_full

LIGHT = 'fieldset:has(> legend:text-matches("^Light {}: "))'


def shown_scene(page, predicate_js="true"):
    """The scene JSON the page shows in #scene, once it satisfies the predicate (on s)."""
    page.wait_for_function(f"() => {{ try {{ const s = JSON.parse(document.getElementById('scene').value); return {predicate_js}; }} catch {{ return false; }} }}")
    return json.loads(page.input_value("#scene"))


def shown_image(page) -> np.ndarray:
    """The image shown, as (H, W, 3) floats in [0, 1]."""
    data = page.evaluate("""async () => {
        const b = new Uint8Array(await (await fetch(document.getElementById('image').src)).arrayBuffer());
        let s = ''; for (let i = 0; i < b.length; i += 0x8000) s += String.fromCharCode(...b.subarray(i, i + 0x8000));
        return btoa(s);
    }""")
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB"), dtype=np.float64) / 255.0


def sphere_hits(scene, width, height):
    """Per pixel centre: whether its ray meets the unit sphere at the origin (the starting
    mesh), and the point P it meets first (also the normal there)."""
    cam = scene["camera"]
    eye, target, up = (np.asarray(cam[k], float) for k in ("eye", "target", "up"))
    forward = (target - eye) / np.linalg.norm(target - eye)
    side = np.cross(forward, up)
    side /= np.linalg.norm(side)
    up = np.cross(side, forward)
    half_h = math.tan(math.radians(cam["fov_y_deg"]) / 2)
    x = (2 * (np.arange(width) + 0.5) / width - 1) * half_h * width / height
    y = (1 - 2 * (np.arange(height) + 0.5) / height) * half_h
    d = forward + x[None, :, None] * side + y[:, None, None] * up
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    b = d @ eye
    disc = b * b - (eye @ eye - 1)
    t = -b - np.sqrt(np.maximum(disc, 0))
    # 0.02 inside the silhouette: the edge pixels are MSAA blends with the background.
    return disc > 0.02, eye + t[..., None] * d


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def test_the_starting_scene_shows_attenuation_and_its_caption_follows(page):
    """c2: 0 → 0.1 on the point light.  Where only that light reaches (outside the spot's
    cone) and nothing is clamped, each pixel scales by f_a = 1 / (1 + 0.1·d_P), d_P the
    distance from the light to the pixel's surface point: the mean of the lit region drops by
    Σ B·f_a / Σ B (B the starting image).  At the light's distance to the centre, 4.12, the
    closed form gives 0.708; the lit region is 3.1 to 4.0 away, so the ratio is 0.751.
    Measured: 0.751, |measured − expected| < 0.0001; the tolerance 0.01 allows for 8-bit
    rounding and the icosphere's facets.  The caption follows the same edit."""
    scene = shown_scene(page)
    point, spot = scene["lights"]
    assert point["type"] == "point" and spot["type"] == "spot" and "attenuation" not in point
    L, S = np.asarray(point["position"], float), np.asarray(spot["position"], float)
    d_centre = float(np.linalg.norm(L))
    assert 2 < d_centre < 6  # a few units from the unit sphere, not 173
    before = shown_image(page)
    hit, P = sphere_hits(scene, before.shape[1], before.shape[0])
    assert before[hit].max(axis=-1).mean() > 0.25  # lit, not black
    caption = f"{LIGHT.format(1)} .attenuation-origin"
    assert "the default" in page.inner_text(caption) and "f_a = 1" in page.inner_text(caption)

    field(page, "lights.0.attenuation.linear").locator("input").fill("0.1")
    wait_full(page, "s.lights[0].attenuation && s.lights[0].attenuation.linear === 0.1")
    after = shown_image(page)
    # The caption follows the edit: the light's own constants, and f_a at the object.
    text = page.inner_text(caption)
    assert "the default" not in text and "this light's own" in text and "0.1·d" in text, text
    assert f"f_a = {float(f'{1 / (1 + 0.1 * d_centre):.4g}'):g}" in text, text

    lit = np.sum(P * unit(L - P), axis=-1) > 0.1
    axis = unit(np.asarray(spot["direction"], float))
    beyond_cone = np.degrees(np.arccos(np.clip(np.sum(unit(P - S) * axis, axis=-1), -1, 1))) > spot["cutoff_deg"] + 1
    region = hit & lit & beyond_cone & (before.max(axis=-1) < 0.98) & (before.sum(axis=-1) > 0.1)
    assert region.sum() > 20_000, region.sum()
    f_a = 1 / (1 + 0.1 * np.linalg.norm(L - P[region], axis=-1))
    b, a = before[region].sum(axis=-1), after[region].sum(axis=-1)
    expected, measured = float((b * f_a).sum() / b.sum()), float(a.sum() / b.sum())
    print(f"closed form at d = {d_centre:.3f}: {1 / (1 + 0.1 * d_centre):.4f}; expected {expected:.4f}; measured {measured:.4f}")
    assert abs(measured - expected) < 0.01, (measured, expected)
    assert after[hit].max(axis=-1).mean() > 0.15  # dimmer, still not black


def closed_form(scene, P):
    """SCENE.md's lighting equation at surface points P of the unit sphere (N = P), for the
    starting scene's lights (no attenuation set: f_a = 1; no ambient), Blinn-Phong."""
    m = scene["material"]
    kd, ks, n = np.asarray(m["diffuse"], float), np.asarray(m["specular"], float), m["shininess"]
    V = unit(np.asarray(scene["camera"]["eye"], float) - P)
    total = np.zeros(P.shape)
    for light in scene["lights"]:
        pos = np.asarray(light["position"], float)
        L = unit(pos - P)
        nl = np.sum(P * L, axis=-1)
        spec = np.where(nl > 0, np.maximum(np.sum(P * unit(L + V), axis=-1), 0) ** n, 0)
        f = np.ones(nl.shape)
        if light["type"] == "spot":
            cos = np.sum(-L * unit(np.asarray(light["direction"], float)), axis=-1)
            f = np.where(np.degrees(np.arccos(np.clip(cos, -1, 1))) <= light["cutoff_deg"], np.maximum(cos, 0) ** light.get("exponent", 1), 0)
        total += f[..., None] * (kd * np.maximum(nl, 0)[..., None] + ks * spec[..., None])
    return np.clip(total, 0, 1)


def test_the_spots_edge_crosses_the_sphere_and_the_plots_fit(page):
    """Bands of pixels by the angle θ of their surface point off the spot's axis, where the
    spot faces the surface (N·L_spot > 0.3): 3.5–5° and 0.5–2° inside the cutoff, 0.5–2° and
    3.5–5° outside.  Each band's mean brightness matches SCENE.md's closed form within 0.01
    (measured: under 0.0005), and the two bands beside the cutoff differ by at least 0.15 (the
    closed form: about 0.3): the edge is visible, and where the geometry puts it (shifted by
    2°, a band next to it would be off by the whole step)."""
    scene = shown_scene(page)
    spot = scene["lights"][1]
    image = shown_image(page)
    hit, P = sphere_hits(scene, image.shape[1], image.shape[0])
    S, axis = np.asarray(spot["position"], float), unit(np.asarray(spot["direction"], float))
    theta = np.degrees(np.arccos(np.clip(np.sum(unit(P - S) * axis, axis=-1), -1, 1)))
    facing = hit & (np.sum(P * unit(S - P), axis=-1) > 0.3)
    c = spot["cutoff_deg"]
    measured, expected = image.mean(axis=-1), closed_form(scene, P).mean(axis=-1)
    bands = {}
    for lo, hi in ((-5, -3.5), (-2, -0.5), (0.5, 2), (3.5, 5)):
        m = facing & (theta >= c + lo) & (theta < c + hi)
        assert m.sum() > 300, (lo, hi, m.sum())
        bands[lo] = (float(measured[m].mean()), float(expected[m].mean()))
    print({k: tuple(round(x, 4) for x in v) for k, v in bands.items()})
    for lo, (got, want) in bands.items():
        assert abs(got - want) < 0.01, (lo, got, want)
    assert bands[-2][0] - bands[0.5][0] > 0.15, bands
    # On the same page: its plot, then the others' layout and axe.
    plots_fit_and_nothing_overlaps(page)
    lights_section_is_axe_clean(page)


def switch_keeps_what_still_means_something(page):
    sel = '#controls .field[data-loc="lights.0.type"] select'
    field(page, "lights.0.attenuation.quadratic").locator("input").fill("0.05")
    start = shown_scene(page, "s.lights[0].attenuation && s.lights[0].attenuation.quadratic === 0.05")["lights"][0]
    position, attenuation = start["position"], start["attenuation"]
    toward = [-x / math.sqrt(sum(y * y for y in position)) for x in position]  # the object is at the origin

    page.select_option(sel, "spot")
    spot = shown_scene(page, "s.lights[0].type === 'spot'")["lights"][0]
    assert spot["position"] == position and spot["attenuation"] == attenuation
    assert all(abs(a - b) < 1e-3 for a, b in zip(spot["direction"], toward)), spot  # aimed at the object
    assert 0 < spot["cutoff_deg"] <= 90
    page.select_option(sel, "point")
    point = shown_scene(page, "s.lights[0].type === 'point'")["lights"][0]
    assert point == {"type": "point", "position": position, "attenuation": attenuation}

    page.select_option(sel, "directional")
    directional = shown_scene(page, "s.lights[0].type === 'directional'")["lights"][0]
    assert all(abs(a - b) < 1e-3 for a, b in zip(directional["direction"], toward)) and "position" not in directional
    page.select_option(sel, "point")
    back = shown_scene(page, "s.lights[0].type === 'point'")["lights"][0]
    along = [-x for x in toward]
    r = math.sqrt(sum(x * x for x in back["position"]))
    assert all(abs(x / r - y) < 1e-3 for x, y in zip(back["position"], along)) and 2 < r < 6, back


def plots_fit_and_nothing_overlaps(page):
    spot_plot = f"{LIGHT.format(2)} canvas.spot-plot"
    assert float(page.get_attribute(spot_plot, "data-axis-end")) == 15  # the 8° cone: 0–15°
    field(page, "lights.1.cutoff_deg").locator("input[type=number]").fill("20")
    wait_full(page, "s.lights[1].cutoff_deg === 20")
    ticks = [float(t) for t in page.get_attribute(spot_plot, "data-ticks").split(",")]
    end = float(page.get_attribute(spot_plot, "data-axis-end"))
    assert 20 < end < 90 and max(ticks) == end, (end, ticks)
    att_plot = f"{LIGHT.format(1)} canvas.attenuation-plot"
    d = float(page.get_attribute(att_plot, "data-marker"))
    ticks = [float(t) for t in page.get_attribute(att_plot, "data-ticks").split(",")]
    assert 2 * d <= max(ticks) <= 5 * d, (d, ticks)  # the light's distance in the plot's first half

    for i in (1, 2):
        button = page.locator(f"{LIGHT.format(i)} .remove-light").bounding_box()
        for canvas in page.locator(f"{LIGHT.format(i)} canvas").all():
            box = canvas.bounding_box()
            apart = (button["y"] >= box["y"] + box["height"] or box["y"] >= button["y"] + button["height"]
                     or button["x"] >= box["x"] + box["width"] or box["x"] >= button["x"] + button["width"])
            assert apart, (i, button, box)


def position_sliders_move_the_light(page):
    """One range per axis beside its number box, spanning the light's distance and the
    camera's; moving the x range moves the light in the scene and the box follows."""
    row = field(page, "lights.0.position")
    ranges, boxes = row.locator("input[type=range]"), row.locator("input[type=number]")
    assert ranges.count() == 3 and boxes.count() == 3
    lo, hi = float(ranges.nth(0).get_attribute("min")), float(ranges.nth(0).get_attribute("max"))
    start = json.loads(page.input_value("#scene"))["lights"][0]["position"]
    reach = 1.5 * max(math.dist(start, (0, 0, 0)), 3.0)  # the light's distance or the camera's (3)
    assert lo <= -reach and hi >= reach, (lo, hi, reach)
    ranges.nth(0).fill("-1")
    scene = wait_full(page, "s.lights[0].position[0] === -1")
    assert scene["lights"][0]["position"] == [-1, *start[1:]] and boxes.nth(0).input_value() == "-1"
    boxes.nth(1).fill("1.5")
    wait_full(page, "s.lights[0].position[1] === 1.5")
    assert ranges.nth(1).input_value() == "1.5"


def test_a_link_made_before_opens_its_own_scene(server, browser, request):
    """Only a page with no scene in its address starts from the teaching scene; an old link
    (the contract's default light) opens what it encodes."""
    old = {"lights": [{"type": "point", "position": [100, 100, 100]}], "material": {"shininess": 50}}
    page, errors = open_page(browser, server, request, url="/#scene=" + quote(json.dumps(old)))
    scene = shown_scene(page)
    assert scene["lights"] == old["lights"] and scene["material"] == old["material"]
    assert "(100, 100, 100)" in page.inner_text("#controls .starting-note")  # the note names the service's default
    assert not errors, errors
    page.context.close()


def lights_section_is_axe_clean(page):
    """The lights' fieldset (the note, both lights, their sliders, captions and plots), in the
    dark theme and the light one."""
    page.add_script_tag(path=str(AXE))
    for scheme in ("dark", "light"):
        page.emulate_media(color_scheme=scheme)
        found = page.evaluate("""async () => {
            const fs = [...document.querySelectorAll('#controls fieldset')].find(f => f.querySelector(':scope > legend').textContent.startsWith('Lights ('));
            return (await axe.run(fs)).violations.map(v => ({id: v.id, impact: v.impact, nodes: v.nodes.map(n => n.target.join(' ')).slice(0, 3)}));
        }""")
        assert [v for v in found if v["impact"] in ("serious", "critical")] == [], (scheme, found)


def test_the_position_sliders_and_the_type_switch(page):
    position_sliders_move_the_light(page)
    switch_keeps_what_still_means_something(page)
