"""The Lecture menu in a real browser: choosing an entry puts its scene in the page (the JSON
box, the image's request, the address), shows its text, works from the keyboard, opens the
same scene at its address in a fresh page, bakes the baked-lighting entry, and is axe-clean."""

from __future__ import annotations

import json
from pathlib import Path
from urllib.parse import unquote

from tests.browser.playground import axe_violations, open_page, wait_full

LECTURE = json.loads((Path(__file__).resolve().parents[2] / "static" / "lecture.json").read_text())
ENTRIES = {e["id"]: e for e in LECTURE["entries"]}


def scene_box(page) -> dict:
    return json.loads(page.input_value("#scene"))


def wait_scene_box(page, scene: dict):
    """Until the JSON box holds this scene (it follows once per animation frame)."""
    page.wait_for_function("(want) => { try { return JSON.stringify(JSON.parse(document.getElementById('scene').value)) === JSON.stringify(want); } catch { return false; } }", arg=scene)


def hash_scene(hash_: str) -> dict:
    assert hash_.startswith("#scene="), hash_
    return json.loads(unquote(hash_[len("#scene="):].split("&")[0]))


def menu_link(page, entry: str, index: int):
    return page.locator(f'#lecture-list a[data-entry="{entry}"][data-variant="{index}"]')


def test_choosing_an_entry_loads_its_scene_shows_its_text_and_puts_it_in_the_address(page, server, browser, request):
    page.wait_for_function("() => window.__playground.lecture && window.__playground.lecture.ready")
    button = page.locator("#lecture-button")
    assert button.get_attribute("aria-expanded") == "false" and page.locator("#lecture-list").is_hidden()
    button.click()
    assert button.get_attribute("aria-expanded") == "true" and page.locator("#lecture-list").is_visible()
    # Every entry of the lecture, every variant a link.
    titles = page.locator("#lecture-list .lecture-title").all_text_contents()
    assert titles == [e["title"] for e in LECTURE["entries"]]
    assert page.locator("#lecture-list a").count() == sum(len(e["variants"]) for e in LECTURE["entries"])

    entry = ENTRIES["attenuation"]
    want = entry["variants"][1]["scene"]
    link = menu_link(page, "attenuation", 1)
    href = link.get_attribute("href")
    assert hash_scene(href) == want  # a link that can be copied holds the scene itself
    link.click()
    wait_scene_box(page, want)
    assert scene_box(page) == want
    # What the page sends is that scene (the light's c2 is the entry's, not the default).
    sent = wait_full(page, "s.lights[0].attenuation && s.lights[0].attenuation.linear === 0.3")
    assert sent["lights"] == want["lights"] and sent["material"] == want["material"]
    # The note: the entry's title and text, its variants, the list closed, focus on the note.
    assert page.locator("#lecture-list").is_hidden() and button.get_attribute("aria-expanded") == "false"
    assert page.text_content("#lecture-note-title") == entry["title"]
    assert page.text_content("#lecture-text") == entry["text"]
    assert page.evaluate("() => document.activeElement.id") == "lecture-note-title"
    current = page.locator('#lecture-note a[aria-current="true"]')
    assert current.count() == 1 and current.get_attribute("data-variant") == "1"
    # The address holds the scene, and a fresh page opened there shows the same scene.
    page.wait_for_function("(h) => location.hash === h", arg=href)
    assert hash_scene(page.evaluate("() => location.hash")) == want
    fresh, errors = open_page(browser, server, request, url="/" + href)
    try:
        assert scene_box(fresh) == want
    finally:
        fresh.context.close()
    assert not errors, errors

    # Another variant from the note: the scene follows (the quadratic one).
    page.locator('#lecture-note a[data-variant="2"]').click()
    wait_scene_box(page, entry["variants"][2]["scene"])


def test_the_menu_works_from_the_keyboard(page):
    page.wait_for_function("() => window.__playground.lecture && window.__playground.lecture.ready")
    button = page.locator("#lecture-button")
    button.focus()
    page.keyboard.press("Enter")
    assert button.get_attribute("aria-expanded") == "true"
    page.keyboard.press("Escape")  # closes, focus stays on the button
    assert page.locator("#lecture-list").is_hidden()
    assert page.evaluate("() => document.activeElement.id") == "lecture-button"
    page.keyboard.press("ArrowDown")  # opens on the first link
    focused = lambda: page.evaluate("() => [document.activeElement.dataset.entry, document.activeElement.dataset.variant]")
    assert focused() == ["shading", "0"]
    page.keyboard.press("End")
    last = LECTURE["entries"][-1]
    assert focused() == [last["id"], str(len(last["variants"]) - 1)]
    page.keyboard.press("ArrowDown")  # wraps round
    assert focused() == ["shading", "0"]
    page.keyboard.press("Home")
    # Down to the spot's second variant: past the shading's 3, the highlights' 2, attenuation's 3.
    for _ in range(3 + 2 + 3 + 1):
        page.keyboard.press("ArrowDown")
    assert focused() == ["spot", "1"]
    page.keyboard.press("Enter")
    want = ENTRIES["spot"]["variants"][1]["scene"]
    wait_scene_box(page, want)
    assert page.locator("#lecture-list").is_hidden()
    assert page.text_content("#lecture-text") == ENTRIES["spot"]["text"]
    assert page.evaluate("() => document.activeElement.id") == "lecture-note-title"
    # Tab reaches the note's variant links and its buttons.
    page.keyboard.press("Tab")
    assert focused() == ["spot", "0"]


def test_the_baked_lighting_entry_bakes_the_scene_it_shows(page):
    page.wait_for_function("() => window.__playground.lecture && window.__playground.lecture.ready")
    assert page.locator("#lecture-bake").is_hidden()
    page.click("#lecture-button")
    menu_link(page, "bake", 0).click()
    live = ENTRIES["bake"]["variants"][0]["scene"]
    wait_scene_box(page, live)
    page.click("#lecture-bake")
    page.wait_for_function("() => window.__playground.lecture.baked")
    baked = page.evaluate("() => window.__playground.lecture.baked")
    sent = wait_full(page, "s.lighting === 'unlit'")
    assert sent["material"]["diffuse_map"] == baked and sent["lights"] == []
    assert scene_box(page)["material"]["diffuse_map"] == baked
    page.wait_for_function("() => location.hash.includes(encodeURIComponent('\"unlit\"'))")
    assert hash_scene(page.evaluate("() => location.hash"))["material"]["diffuse_map"] == baked


def test_the_menu_and_the_note_are_axe_clean(page, phone):
    for p in (page, phone):
        p.wait_for_function("() => window.__playground.lecture && window.__playground.lecture.ready")
        p.click("#lecture-button")
        if p is page:  # the open menu at the desktop size, the note at both
            assert axe_violations(p) == []
        menu_link(p, "cel", 0).click()
        wait_scene_box(p, ENTRIES["cel"]["variants"][0]["scene"])
        assert axe_violations(p) == []
