"""What the server applies, shown and rendered in a real browser: every model lit from the
default scene, the attenuation and default intensity the form shows, the highlight's size."""

from __future__ import annotations

import math

from tests.browser.playground import field, image_stats, open_page, wait_full


def test_more_shininess_makes_a_smaller_highlight(page):
    areas = {}
    for n in (20, 100, 500):
        field(page, "material.shininess").locator("input[type=number]").fill(str(n))
        wait_full(page, f"s.material.shininess === {n}")
        areas[n] = image_stats(page)["highlight"]
    assert areas[20] > 1.5 * areas[100] > 0 and areas[100] > 1.5 * areas[500] > 0, areas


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
    d2 = sum(x * x for x in wait_full(page)["lights"][0]["position"])  # the starting light: 17
    d = float(page.get_attribute(plot, "data-marker"))
    assert abs(d - math.sqrt(d2)) < 0.01  # the marker sits at the light's real distance
    # A linear axis to the round number past twice the distance (8.2: 10).
    assert page.get_attribute(plot, "data-ticks") == "0,2,4,6,8,10" and page.get_attribute(plot, "data-axis") == "linear"
    assert float(page.get_attribute(plot, "data-value")) == 1
    page.select_option('#controls .field[data-loc="lighting"] select', "ggx")
    scene = wait_full(page, "s.lighting === 'ggx'")
    assert constants() == [0, 0, 1]
    assert "inverse square" in page.inner_text('#controls .attenuation-origin')
    assert abs(float(page.get_attribute(plot, "data-value")) - 1 / d2) < 1e-7
    # The light is physically sensible by the server's default intensity, π·d² (docs/models.md):
    # the playground changes no colour and shows the value the server applies.
    assert "diffuse" not in scene["lights"][0] and "specular" not in scene["lights"][0]
    shown = float(field(page, "lights.0.diffuse").locator("input[type=number]").first.input_value())
    assert abs(shown - math.pi * d2) / (math.pi * d2) < 1e-3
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


def test_what_the_server_owns_is_read_from_the_schema(server, browser, request):
    """The physically based models, their default attenuation and the conventions' defaults
    are the schema's (its x-shadeplay block), not the playground's: served a schema that says
    otherwise, the form shows what that schema says."""
    served = {}

    def other_defaults(route):
        response = route.fetch()
        schema = response.json()
        own = schema["x-shadeplay"]
        schema["x-shadeplay"] = {
            "physical_models": ["ggx"],
            "physical_default_attenuation": {"constant": 0.0, "linear": 0.0, "quadratic": 1e-5},
            "conventions": {**own["conventions"], "clamp_attenuation": False},
        }
        served.update(own=own, served=schema["x-shadeplay"])
        route.fulfill(response=response, json=schema)

    page, errors = open_page(browser, server, request, before=lambda c: c.route("**/v1/schema", other_defaults))

    def constants():
        return [float(field(page, f"lights.0.attenuation.{k}").locator("input").input_value()) for k in ("constant", "linear", "quadratic")]

    assert served["own"]["physical_models"] != served["served"]["physical_models"]
    plot = "#controls canvas.attenuation-plot"
    # ggx: the served default (c3 = 1e-5) and, unclamped, f_a(d) = 1/(1e-5·d²) at the starting light's d².
    page.select_option('#controls .field[data-loc="lighting"] select', "ggx")
    d2 = sum(x * x for x in wait_full(page, "s.lighting === 'ggx'")["lights"][0]["position"])
    assert constants() == [0, 0, 1e-5]
    assert "0.00001·d²" in page.inner_text("#controls .attenuation-origin")
    assert abs(float(page.get_attribute(plot, "data-value")) - 1 / (1e-5 * d2)) < 1e-9 * 1 / (1e-5 * d2)
    shown = float(field(page, "lights.0.diffuse").locator("input[type=number]").first.input_value())
    assert abs(shown - math.pi * 1e-5 * d2) < 1e-3 * math.pi * 1e-5 * d2  # the default intensity π / f_a(d), unclamped
    # normalized_phong is not physically based by this schema: the lecture's default applies.
    page.select_option('#controls .field[data-loc="lighting"] select', "normalized_phong")
    wait_full(page, "s.lighting === 'normalized_phong'")
    assert constants() == [1, 0, 0]
    assert page.locator("#controls .intensity-origin").count() == 0
    assert not errors, errors
    page.context.close()
