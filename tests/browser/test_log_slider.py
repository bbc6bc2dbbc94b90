"""The shininess slider on a log track (static/form/log-slider.js), in a real browser: where
n = 10 and n = 100 sit on the track, the exact value typed in its box, the drag, the keys,
and axe on the field.  The mapping is written out here again, not imported: position 0 is
n = 0, positions 1…1000 are n = 1…1000 on a log scale."""

from __future__ import annotations

import json
import math

from tests.browser.playground import AXE, field, wait_applied

TRACK = 1000


def position(n: float) -> int:
    return 0 if n <= 0 else min(TRACK, round(1 + (TRACK - 1) * math.log10(max(n, 1)) / 3))


def shininess(p: int) -> float:
    n = 1000 ** ((p - 1) / (TRACK - 1)) if p > 0 else 0.0
    return round(n) if n >= 10 else round(n * 10) / 10


def json_shininess(page) -> float:
    return json.loads(page.input_value("#scene"))["material"]["shininess"]


def wait_json(page, n):
    page.wait_for_function(f"() => JSON.parse(document.getElementById('scene').value).material.shininess === {n}")
    wait_applied(page, f"s.material.shininess === {n}")


def test_the_track_is_logarithmic_and_the_box_is_exact(page):
    slider = field(page, "material.shininess").locator("input[type=range]")
    box = field(page, "material.shininess").locator("input[type=number]")
    assert (slider.get_attribute("min"), slider.get_attribute("max")) == ("0", str(TRACK))
    fraction = lambda: float(slider.input_value()) / TRACK  # noqa: E731
    box.fill("10")
    wait_json(page, 10)
    assert abs(fraction() - 1 / 3) < 0.005, fraction()
    box.fill("100")
    wait_json(page, 100)
    assert abs(fraction() - 2 / 3) < 0.005, fraction()
    # The exact value typed is the scene's, and the thumb goes where the mapping puts it.
    box.fill("32")
    wait_json(page, 32)
    assert json_shininess(page) == 32
    assert int(slider.input_value()) == position(32) == 502
    assert "32" in slider.get_attribute("aria-valuetext")
    # Dragging writes the mapped value, rounded: a third of the track is n = 10, the far left n = 0.
    for p in (334, 434, 120, 0, TRACK):
        slider.fill(str(p))
        wait_json(page, shininess(p))
        assert float(box.input_value()) == shininess(p)
    assert [shininess(p) for p in (334, 434, 0, TRACK)] == [10, 20, 0, 1000]


def test_a_real_drag_across_the_first_third_stays_below_ten(page):
    """The pointer on the track, not fill(): from the left end to a third of the way, n goes
    from 0 up to about 10, where the linear 0–1000 track gave 0–333."""
    slider = field(page, "material.shininess").locator("input[type=range]")
    box = slider.bounding_box()
    y = box["y"] + box["height"] / 2
    x = lambda f: box["x"] + 8 + (box["width"] - 16) * f  # noqa: E731  (the thumb's half width)
    page.mouse.move(x(0.0), y)
    page.mouse.down()
    page.mouse.move(x(1 / 3), y, steps=5)
    page.mouse.up()
    page.wait_for_function("() => window.__playground.lastQuality === 'full' && !window.__playground.live.inflight")
    n = json_shininess(page)
    assert 7 <= n <= 14, n


def test_keys_step_through_the_values_students_try_and_axe_finds_nothing(page):
    slider = field(page, "material.shininess").locator("input[type=range]")
    field(page, "material.shininess").locator("input[type=number]").fill("32")
    wait_json(page, 32)
    slider.focus()
    for key, n in (("ArrowRight", 40), ("ArrowUp", 50), ("ArrowLeft", 40), ("PageDown", 4), ("ArrowDown", 3),
                   ("PageUp", 30), ("Home", 0), ("ArrowRight", 1), ("End", 1000), ("ArrowRight", 1000)):
        page.keyboard.press(key)
        wait_json(page, n)
        assert int(slider.input_value()) == position(n), (key, n)
    page.add_script_tag(path=str(AXE))
    found = page.evaluate("""async () => (await axe.run({include: [['.field[data-loc="material.shininess"]']]}))
        .violations.map(v => ({id: v.id, impact: v.impact}))""")
    assert found == []
