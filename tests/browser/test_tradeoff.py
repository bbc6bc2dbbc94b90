"""The speed–accuracy panel in a real browser: the sweep plotted, a point clicked and applied."""

from __future__ import annotations

from tests.browser.playground import wait_applied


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
