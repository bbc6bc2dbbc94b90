"""What the playground's browser tests share: opening the page in chromium, waiting for the
image a scene renders to, reading it back, and driving the image, sliders and editor."""

from __future__ import annotations

import hashlib
import json
import math
import os
from pathlib import Path

# Screenshots of each test's end state, kept as artifacts (build/ is not committed).
ARTIFACTS = Path(os.environ.get("SHADEPLAY_ARTIFACTS", Path(__file__).resolve().parents[2] / "build" / "browser"))
AXE = Path(__file__).resolve().parent / "vendor" / "axe.min.js"


def open_page(browser, server, request, viewport=None, color_scheme=None, url="/", before=None):
    """A new context's page at the playground, once its first full-quality image is shown;
    before(context), if given, runs before the page loads (to route a request)."""
    context = browser.new_context(viewport=viewport or {"width": 1280, "height": 800}, color_scheme=color_scheme, accept_downloads=True)
    context.grant_permissions(["clipboard-read", "clipboard-write"], origin=server.url)
    page = context.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: m.type == "error" and "422" not in m.text and errors.append(m.text))
    if before:
        before(context)
    page.goto(server.url + url)
    page.wait_for_function("() => window.__playground && window.__playground.appliedFull > 0")
    return page, errors


def image_digest(page) -> str:
    data = page.evaluate("""async () => {
        const r = await fetch(document.getElementById('image').src);
        const b = new Uint8Array(await r.arrayBuffer());
        return Array.from(b).join(',');
    }""")
    return hashlib.sha256(data.encode()).hexdigest()


def applied_scene(page) -> dict:
    return json.loads(page.evaluate("() => window.__playground.lastScene"))


def wait_applied(page, predicate_js: str):
    page.wait_for_function(f"() => {{ const s = JSON.parse(window.__playground.lastScene || 'null'); return s && ({predicate_js}); }}")


def field(page, loc: str):
    return page.locator(f'#controls .field[data-loc="{loc}"]')


def wait_full(page, predicate_js: str = "true"):
    """Until the image shown is a full-quality render of a scene for which the predicate holds."""
    page.wait_for_function(
        f"() => {{ const p = window.__playground; if (p.lastQuality !== 'full' || p.live.inflight) return false;"
        f" const s = JSON.parse(p.lastScene); return {predicate_js}; }}"
    )
    return applied_scene(page)


# The image shown, decoded in the page: the statements that leave its RGBA bytes in `d`
# (and its width and height in `c`), for the page functions below and the tests' own.
SHOWN_PIXELS = """\
    const img = document.getElementById('image');
    const bitmap = await createImageBitmap(await (await fetch(img.src)).blob());
    const c = new OffscreenCanvas(bitmap.width, bitmap.height), ctx = c.getContext('2d');
    ctx.drawImage(bitmap, 0, 0);
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
"""

# What the shown image holds, decoded in the page: the sphere's pixels are those that differ
# from the background; V is the HSV value max(R, G, B), Y is Rec. 709 luminance; the
# highlight is the pixels with G > 140 (the default k_d has G = 0.2, so only k_s gets there).
IMAGE_STATS = """async () => {
""" + SHOWN_PIXELS + """    const bg = JSON.parse(window.__playground.lastScene).background || [0.1, 0.1, 0.1];
    let n = 0, v = 0, y = 0, hn = 0, hx = 0, hy = 0;
    for (let i = 0; i < d.length; i += 4) {
        const r = d[i], g = d[i + 1], b = d[i + 2];
        if (Math.abs(r - bg[0] * 255) + Math.abs(g - bg[1] * 255) + Math.abs(b - bg[2] * 255) <= 6) continue;
        n++; v += Math.max(r, g, b) / 255; y += (0.2126 * r + 0.7152 * g + 0.0722 * b) / 255;
        if (g > 140) { hn++; const p = i / 4; hx += p % c.width; hy += Math.floor(p / c.width); }
    }
    return { width: c.width, height: c.height, pixels: n, v: v / n, y: y / n, highlight: hn,
             hx: hn ? hx / hn / c.width : null, hy: hn ? hy / hn / c.height : null };
}"""


def image_stats(page) -> dict:
    return page.evaluate(IMAGE_STATS)


def eye_angles(eye):
    """Azimuth around y (degrees, atan2(x, z)) and elevation of an eye around the origin."""
    r = math.sqrt(sum(x * x for x in eye))
    return math.degrees(math.atan2(eye[0], eye[2])), math.degrees(math.asin(eye[1] / r)), r


def axe_violations(page, impacts=("serious", "critical")):
    page.add_script_tag(path=str(AXE))
    found = page.evaluate("async () => (await axe.run(document)).violations.map(v => ({id: v.id, impact: v.impact, nodes: v.nodes.map(n => n.target.join(' ')).slice(0, 5)}))")
    return [v for v in found if v["impact"] in impacts]


def drag(page, dx, dy, steps=10, start=(0.5, 0.5)):
    box = page.locator("#image").bounding_box()
    x, y = box["x"] + box["width"] * start[0], box["y"] + box["height"] * start[1]
    page.mouse.move(x, y)
    page.mouse.down()
    for i in range(1, steps + 1):
        page.mouse.move(x + dx * i / steps, y + dy * i / steps)
    page.mouse.up()


def slide(page, loc, fractions, hold_each=None):
    """Drag the range of a slider field through the given fractions of its width; after each
    move, hold_each(frames before the move) runs with the button still down."""
    box = field(page, loc).locator("input[type=range]").bounding_box()
    y = box["y"] + box["height"] / 2
    x = lambda f: box["x"] + 8 + (box["width"] - 16) * f
    page.mouse.move(x(fractions[0]), y)
    page.mouse.down()
    for f in fractions[1:]:
        n = page.evaluate("() => window.__playground.live.stats.frames.length")
        page.mouse.move(x(f), y)
        if hold_each:
            hold_each(n)
    return lambda: page.mouse.up()


BROKEN = "#version 410 core\nout vec4 c;\nvoid main() {\n    c = vec4(nope);\n}\n"


def open_editor(page):
    page.click("#tab-shader")
    page.wait_for_function("() => window.__playground.editorReady")


def type_shader(page, text, stage="fragment"):
    page.locator(f"#{stage}-editor .cm-content").fill(text)
