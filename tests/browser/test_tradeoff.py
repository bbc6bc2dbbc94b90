"""The speed–accuracy panel in a real browser: the sweep plotted, a point clicked and applied,
its tooltip, the keyboard's way through the points, the picked panel, and baked points drawn
as squares beside the circles of live ones."""

from __future__ import annotations

import math
import re

from tests.browser.playground import axe_violations, wait_applied


# Each knob's value in words, as a student reads it (derived here from the knob's meaning in
# server/quality/tradeoff.py, not from the page's code).
PHRASES = {
    "msaa": lambda v: f"MSAA {v}×" if v else "no MSAA",
    "supersample": lambda v: f"supersampling {v}×" if v > 1 else "no supersampling",
    "tessellation": lambda v: f"tessellation {v}",
    "shading": lambda v: {"flat": "flat", "gouraud": "Gouraud", "phong": "Phong"}[v] + " shading",
    "precision": lambda v: {"rgba8": "8-bit precision", "rgba32f": "float precision"}[v],
    "bake": lambda v: f"baked {v}²" if v else "lit live",
}
TERMS = {"msaa": "MSAA", "supersample": "supersampling", "tessellation": "tessellation", "shading": "shading",
         "precision": "precision", "bake": "lighting"}


def names_point(text, p):
    """Whether a tooltip's text names the point's setting, its time (ms) and its RMSE."""
    setting = ", ".join(PHRASES[k](v) for k, v in p["settings"].items())
    ms = re.search(r"([\d.]+) ms", text)
    rmse = re.search(r"RMSE ([\d.]+)/255", text)
    return (setting in text and "float64 reference" in text and ms and abs(float(ms[1]) - p["time_ms"]) <= 0.0051
            and rmse and abs(float(rmse[1]) - p["rmse"]) <= 0.00051)


def measure(page, bake=False):
    page.select_option("#tradeoff-size", "64")
    if bake:
        page.check("#tradeoff-bake")
    page.click("#tradeoff-run")
    page.wait_for_function("() => window.__playground.tradeoff && window.__playground.tradeoff.count > 0", timeout=120_000)
    return page.evaluate("() => window.__playground.tradeoff")


def isolation(t, i):
    return min(math.dist(t["at"][i], t["at"][j]) for j in range(t["count"]) if j != i)


def test_tradeoff_plot_tooltips_keyboard_and_applying_a_point(page):
    """Measure the trade at 64².  Hovering a point shows its setting in words, its time and
    its RMSE; focusing the chart and pressing arrows walks the points by time (the live text
    says the same); Enter applies the focused point, and the panel lists its knobs and numbers,
    not JSON.  Then a click on the most accurate frontier point: the scene takes its settings
    (msaa, shading, tessellation, quality) and renders with them."""
    t = measure(page)
    assert t["count"] == 72 and len(t["frontier"]) >= 2
    pts = t["points"]
    i = max(range(t["count"]), key=lambda k: isolation(t, k))
    box = page.locator("#tradeoff-plot").bounding_box()
    scale = box["width"] / 560
    page.mouse.move(box["x"] + t["at"][i][0] * scale, box["y"] + t["at"][i][1] * scale)
    page.wait_for_selector("#tradeoff-tip:not([hidden])")
    assert names_point(page.inner_text("#tradeoff-tip"), pts[i]), (page.inner_text("#tradeoff-tip"), pts[i])
    page.mouse.move(box["x"] + box["width"] + 40, box["y"])  # off the chart: the tooltip goes
    page.wait_for_selector("#tradeoff-tip", state="hidden")

    # The keyboard: the first arrow lands on the fastest setting, End on the slowest.
    page.focus("#tradeoff-plot")
    page.keyboard.press("ArrowRight")
    page.wait_for_function("() => document.getElementById('tradeoff-focus').textContent !== ''")
    fastest = min(p["time_ms"] for p in pts)
    live, tip = page.inner_text("#tradeoff-focus"), page.inner_text("#tradeoff-tip")
    assert any(names_point(live, p) and names_point(tip, p) for p in pts if p["time_ms"] == fastest), (live, tip)
    page.keyboard.press("End")
    slowest = max(range(t["count"]), key=lambda k: pts[k]["time_ms"])
    page.wait_for_function("was => document.getElementById('tradeoff-focus').textContent !== was", arg=live)
    assert names_point(page.inner_text("#tradeoff-focus"), pts[slowest]) and names_point(page.inner_text("#tradeoff-tip"), pts[slowest])

    page.keyboard.press("Enter")
    s = pts[slowest]["settings"]
    wait_applied(page, f"s.msaa === {s['msaa']} && s.shading === '{s['shading']}' && s.mesh.subdivisions === {s['tessellation']} && s.quality"
                       f" && s.quality.supersample === {s['supersample']} && s.quality.precision === '{s['precision']}'")
    panel = page.inner_text("#tradeoff-picked")
    assert "{" not in panel and "Applied: " + ", ".join(PHRASES[k](v) for k, v in s.items()) in panel
    rows = page.evaluate("() => [...document.querySelectorAll('#tradeoff-picked dt')].map(dt => [dt.textContent, dt.nextElementSibling.textContent])")
    terms = [term for term, _ in rows]
    assert terms[: len(s)] == [TERMS[k] for k in s] and "render time" in terms and "RMSE" in terms
    values = dict(rows)
    assert values["tessellation"].startswith(str(s["tessellation"])) and values["shading"].lower() == s["shading"]
    assert abs(float(values["render time"].split()[0]) - pts[slowest]["time_ms"]) <= 0.0051
    assert abs(float(values["RMSE"].split("/")[0]) - pts[slowest]["rmse"]) <= 0.00051
    assert "baked" in page.inner_text("#tradeoff-legend")

    best = t["frontier"][-1]  # the frontier runs from fast to accurate
    point = t["points"][best]
    assert point["rmse"] == min(p["rmse"] for p in t["points"])
    x, y = t["at"][best]
    page.mouse.click(box["x"] + x * scale, box["y"] + y * scale)
    settings = point["settings"]
    wait_applied(page, f"s.msaa === {settings['msaa']} && s.shading === '{settings['shading']}' && "
                       f"s.mesh.subdivisions === {settings['tessellation']} && s.quality && "
                       f"s.quality.supersample === {settings['supersample']} && s.quality.precision === '{settings['precision']}'")
    assert "RMSE" in page.inner_text("#tradeoff-picked") and "{" not in page.inner_text("#tradeoff-picked")
    # The plot is drawn: the canvas has ink where the picked point is.
    ink = page.evaluate(f"() => Array.from(document.getElementById('tradeoff-plot').getContext('2d').getImageData({int(x)} - 2, {int(y)} - 2, 5, 5).data).some((v, i) => i % 4 === 3 && v > 0)")
    assert ink
    assert axe_violations(page) == []


def test_tradeoff_with_baked_maps_applies_the_baked_scene(page):
    """With baked maps the sweep has 24 settings, a third of them baked; a baked point,
    clicked, makes the scene the unlit one that shows its stored map, and it renders."""
    t = measure(page, bake=True)
    assert t["count"] == 24
    baked = [i for i, p in enumerate(t["points"]) if p["settings"]["bake"]]
    assert len(baked) == 16
    # The baked point drawn farthest from any other, so that the click picks it.
    alone = lambda i: isolation(t, i)
    pick = max(baked, key=alone)
    # Baked points are squares, live ones circles: four pixels on the diagonals 4 px out from
    # the centre are inked for a square of half-side 5, and clear for a circle of radius 4 (an
    # isolated one; the frontier's line may cross one of them).
    live = [i for i, p in enumerate(t["points"]) if not p["settings"]["bake"]]
    lone = max(live, key=lambda i: (alone(i) >= 14, not t["points"][i]["pareto"], alone(i)))
    assert alone(lone) >= 14
    corners = page.evaluate("""(at) => at.map(([x, y]) => {
        const ctx = document.getElementById('tradeoff-plot').getContext('2d');
        const alpha = (dx, dy) => ctx.getImageData(Math.floor(x + dx), Math.floor(y + dy), 1, 1).data[3];
        return { centre: alpha(0, 0), diagonals: [[4, 4], [-4, 4], [4, -4], [-4, -4]].map(([dx, dy]) => alpha(dx, dy)) };
    })""", [t["at"][pick], t["at"][lone]])
    square, circle = corners
    assert square["centre"] > 200 and circle["centre"] > 200
    assert all(a > 200 for a in square["diagonals"]), square
    assert sum(a > 0 for a in circle["diagonals"]) <= 1, circle
    x, y = t["at"][pick]
    box = page.locator("#tradeoff-plot").bounding_box()
    scale = box["width"] / 560
    page.mouse.move(box["x"] + x * scale, box["y"] + y * scale)
    page.wait_for_selector("#tradeoff-tip:not([hidden])")
    assert names_point(page.inner_text("#tradeoff-tip"), t["points"][pick]), page.inner_text("#tradeoff-tip")
    page.mouse.click(box["x"] + x * scale, box["y"] + y * scale)
    asset = t["points"][pick]["scene"]["material"]["diffuse_map"]
    wait_applied(page, f"s.lighting === 'unlit' && s.material.diffuse_map === '{asset}'")
    assert page.inner_text("#error") == ""
