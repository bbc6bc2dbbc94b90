"""The scene's controls in a real browser: each edit reaches the JSON, the URL and the image;
each light type shows its fields; the plots and the schema's enums."""

from __future__ import annotations

import json
import time

from tests.browser.playground import (
    ARTIFACTS,
    applied_scene,
    field,
    image_digest,
    image_stats,
    wait_applied,
    wait_full,
)


def test_moving_the_shininess_slider_changes_pixels_and_json(page):
    before = image_digest(page)
    applied = page.evaluate("() => window.__playground.applied")
    slider = field(page, "material.shininess").locator("input[type=range]")
    t0 = time.perf_counter()
    slider.fill("434")  # the log track (test_log_slider.py): position 434 of 1000 is n = 20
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


def test_each_light_type_shows_only_its_fields(page):
    page.select_option("#add-light-type", "directional")
    page.click("#add-light")
    page.select_option("#add-light-type", "spot")
    page.click("#add-light")
    wait_applied(page, "s.lights.length === 4")  # after the starting scene's point and spot
    directional = page.locator("fieldset:has(> legend:text('Light 3: directional'))")
    spot = page.locator("fieldset:has(> legend:text('Light 4: spot'))")
    assert directional.locator("text=c1 (constant)").count() == 0 and directional.locator("text=Cutoff").count() == 0
    assert spot.locator("text=Cutoff").count() == 1 and spot.locator("text=c1 (constant)").count() == 1
    assert spot.locator("canvas.spot-plot").count() == 1 and directional.locator("canvas").count() == 0
    page.click("text=Remove light 3")
    wait_applied(page, "s.lights.length === 3 && s.lights[2].type === 'spot'")


def test_attenuation_plot_follows_the_constants(page):
    canvas = "#controls canvas.attenuation-plot"
    before = page.eval_on_selector(canvas, "c => c.toDataURL()")
    field(page, "lights.0.attenuation.quadratic").locator("input").fill("0.5")
    wait_applied(page, "s.lights[0].attenuation?.quadratic === 0.5")
    after = page.eval_on_selector(canvas, "c => c.toDataURL()")
    assert before != after


def test_editing_the_json_updates_the_controls(page):
    scene = json.loads(page.input_value("#scene"))
    scene["material"]["shininess"] = 12
    page.fill("#scene", json.dumps(scene))
    wait_applied(page, "s.material.shininess === 12")
    assert field(page, "material.shininess").locator("input[type=number]").input_value() == "12"


def test_exposure_and_transform_come_from_the_schema_and_change_the_image(page):
    schema = page.evaluate("async () => (await (await fetch('/v1/schema')).json())")
    enum = schema["$defs"]["Output"]["properties"]["transform"]["enum"]
    page.click("#controls summary:text-matches('^Output')")  # an advanced section, collapsed at first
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
    plot = '#controls fieldset:has(> legend:text("Light 1: spot")) canvas.spot-plot'
    assert page.get_attribute(plot, "data-ticks") == "0,15,30,45"  # the axis fits the 30° cone
    assert float(page.get_attribute(plot, "data-marker")) == 30
    field(page, "lights.0.cutoff_deg").locator("input[type=number]").fill("12.5")
    wait_full(page, "s.lights[0].cutoff_deg === 12.5")
    assert float(page.get_attribute(plot, "data-marker")) == 12.5
    assert page.get_attribute(plot, "data-ticks") == "0,5,10,15,20"
    assert float(page.get_attribute(plot, "data-object")) < 0.01  # the switched light is aimed at the sphere (to 4 digits)


def test_the_mesh_menu_shows_the_mesh_chosen(page):
    """The menu keeps what was picked once the form is drawn again (it showed "sphere" for every
    mesh: the mesh is an object, and its text never matched an option)."""
    menu = '#controls .field[data-loc="mesh"] select'
    for choice, check in (("torus", "s.mesh.primitive === 'torus'"), ("builtin:teapot", "s.mesh.asset === 'builtin:teapot'"),
                          ("cube", "s.mesh.primitive === 'cube'")):
        before = image_digest(page)
        page.select_option(menu, choice)
        wait_applied(page, check)
        assert page.input_value(menu) == choice
        assert image_digest(page) != before


def _scene_value(scene: dict, loc: str):
    node = scene
    for part in loc.split("."):
        if not isinstance(node, (dict, list)):
            return None
        node = node[int(part)] if isinstance(node, list) else node.get(part)
    return node


def test_every_menu_shows_what_was_picked(page):
    """Each menu of the form, with a spot light added (its own menus), picked to another of its
    options: once the form is drawn again, the menu shows that option and the scene holds it."""
    page.select_option("#add-light-type", "spot")
    page.click("#add-light")
    wait_applied(page, "s.lights.length === 3")  # after the starting scene's point and spot
    # The advanced sections too: collapsed at first, they stay open once opened.
    page.evaluate("() => document.querySelectorAll('#controls details').forEach(d => { d.open = true; })")
    # (The add-light menu only chooses what the button adds.)
    locs = page.eval_on_selector_all("#controls .field[data-loc] select:not(#add-light-type)",
                                     "els => els.map(e => e.closest('.field').dataset.loc)")
    assert {"mesh", "shading", "lighting", "lights.0.type", "lights.1.type", "msaa"} <= set(locs), locs
    checked, refused = [], []
    for loc in locs:
        menu = f'#controls .field[data-loc="{loc}"] select:not(#add-light-type)'
        if page.locator(menu).count() != 1:
            continue  # an earlier pick removed it (a light's type changes its fields)
        options = page.eval_on_selector(menu, "e => [...e.options].map(o => o.value)")
        current = page.input_value(menu)
        others = [o for o in options if o != current]
        if not others:
            continue
        applied = page.evaluate("() => window.__playground.applied")
        shown_errors = "() => [...document.querySelectorAll('#controls .field-error')].map(e => e.textContent).join('|')"
        before = page.evaluate(shown_errors)
        page.select_option(menu, others[-1])
        # Rendered, or refused with a reason shown.
        page.wait_for_function(f"() => window.__playground.applied > {applied} || "
                               f"(({shown_errors})() !== {json.dumps(before)} && ({shown_errors})().replaceAll('|', ''))")
        errors_now = page.evaluate(shown_errors)
        assert page.input_value(menu) == others[-1], loc
        if page.evaluate(f"() => window.__playground.applied === {applied}"):
            refused.append((loc, errors_now))
        else:
            _check_scene_holds(page, loc, others[-1])
            checked.append(loc)
        # Back to what it was, so that each menu is tried on the starting scene (a texture
        # then gouraud would be refused: textures are sampled per fragment).
        if loc != "material.preset" and page.locator(menu).count() == 1:
            applied = page.evaluate("() => window.__playground.applied")
            page.select_option(menu, current)
            page.wait_for_function(f"() => window.__playground.applied > {applied}")
    assert len(checked) >= 12 and not refused, (checked, refused)


def _check_scene_holds(page, loc: str, picked: str) -> None:
    scene = applied_scene(page)
    if loc == "material.preset":  # a preset is written out as its values
        preset = next(m for m in page.evaluate("async () => (await (await fetch('/v1/materials')).json()).materials") if m["name"] == picked)
        assert scene["material"]["shininess"] == preset["shininess"], scene["material"]
    else:
        value = _scene_value(scene, loc)
        shown = value.get("primitive", value.get("asset")) if isinstance(value, dict) else value
        assert str(shown if shown is not None else "") == picked, (loc, value)


def test_an_uploaded_mesh_is_listed_under_its_file_name(page, tmp_path):
    obj = tmp_path / "my-tetrahedron.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    field(page, "mesh.asset").locator("input[type=file]").set_input_files(str(obj))
    wait_applied(page, "s.mesh.asset && s.mesh.asset.startsWith('sha256:')")
    menu = '#controls .field[data-loc="mesh"] select'
    assert page.input_value(menu).startswith("sha256:")
    assert page.locator(f"{menu} option:checked").inner_text() == "my-tetrahedron.obj (4 faces)"
