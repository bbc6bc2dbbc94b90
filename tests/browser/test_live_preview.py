"""The live preview in a real browser: the first image, renders that never overtake each other,
preview frames while a slider is dragged, the preview setting, and the blob URLs revoked."""

from __future__ import annotations

import json
import time

from tests.browser.playground import (
    applied_scene,
    field,
    slide,
    wait_applied,
    wait_full,
)


def test_first_render_shows_image_and_timing(page):
    page.wait_for_function("() => { const i = document.getElementById('image'); return i.complete && i.naturalWidth === 512; }")
    assert "draw" in page.inner_text("#timing") and "ms" in page.inner_text("#timing")


def test_superseded_renders_never_win(page):
    box = field(page, "material.shininess").locator("input[type=number]")
    for value in ("5", "15", "25", "35", "45", "55"):
        box.fill(value)
        page.wait_for_timeout(30)
    wait_applied(page, "s.material.shininess === 55")
    page.wait_for_timeout(600)  # nothing older may land after the newest
    assert applied_scene(page)["material"]["shininess"] == 55


def test_a_slider_drag_shows_preview_frames_one_render_at_a_time(page):
    stats0 = page.evaluate("() => window.__playground.live.stats.frames.length")
    frames_seen = []

    def wait_for_a_frame(n):
        page.wait_for_function(f"() => window.__playground.live.stats.frames.length > {n}")
        frames_seen.append(page.evaluate("() => [window.__playground.lastQuality, JSON.parse(window.__playground.lastScene).width]"))

    # Shininess from 20 to 200 of 1000 in 8 moves, each waiting for a new image: with the old
    # debounce no image came while the input kept moving.
    release = slide(page, "material.shininess", [0.02 + 0.025 * i for i in range(9)], hold_each=wait_for_a_frame)
    assert len(frames_seen) == 8
    assert all(q == "preview" and w == 256 for q, w in frames_seen), frames_seen  # half size, during the drag
    assert page.inner_text("#quality-badge").startswith("preview")
    t0 = time.perf_counter()
    release()
    wait_full(page, "s.width === 512")
    print(f"release to full quality: {(time.perf_counter() - t0) * 1e3:.0f} ms")
    live = page.evaluate("() => ({max: window.__playground.live.maxInflight, sent: window.__playground.live.stats.sent.length})")
    assert live["max"] == 1  # never two renders out at once
    assert page.evaluate("() => window.__playground.live.stats.frames.length") > stats0 + 8
    assert page.inner_text("#quality-badge").startswith("full quality")
    assert "MSAA 4" in page.inner_text("#quality-badge")


def test_the_preview_setting_is_visible_and_honoured(page):
    page.select_option("#preview-quality", "1")
    seen = []
    release = slide(page, "material.shininess", [0.1, 0.2, 0.3],
                    hold_each=lambda n: (page.wait_for_function(f"() => window.__playground.live.stats.frames.length > {n} && !window.__playground.live.inflight"),
                                       seen.append(page.evaluate("() => window.__playground.lastQuality"))))
    release()
    assert seen and set(seen) == {"full"}
    page.select_option("#preview-quality", "0.25")
    release = slide(page, "material.shininess", [0.3, 0.35, 0.4], hold_each=lambda n: page.wait_for_function(f"() => window.__playground.live.stats.frames.length > {n} && window.__playground.lastQuality === 'preview'"))
    assert json.loads(page.evaluate("() => window.__playground.lastScene"))["width"] == 128
    release()
    wait_full(page, "s.width === 512")


def test_blob_urls_are_revoked(page):
    for n in range(5, 50, 5):
        field(page, "material.shininess").locator("input[type=number]").fill(str(n))
        wait_full(page, f"s.material.shininess === {n}")
    urls = page.evaluate("() => window.__playground.urls")
    assert urls["created"] >= 10 and urls["created"] - urls["revoked"] <= 1, urls
