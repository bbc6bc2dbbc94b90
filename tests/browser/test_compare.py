"""Comparing two variants in a real browser (the compare endpoint's metrics and heatmap), and
the heatmap's caption and colour scale: the server's own magma map (server/quality/flip.py)."""

from __future__ import annotations

from server.quality.flip import magma_8bit
from tests.browser.playground import axe_violations, field, wait_applied

# The bar's colour at a FLIP value and the colours the heatmap uses, read in the page: the
# bar's canvas at the column the value maps to (FLIP.h rounds v × 255), and every distinct
# colour of the heatmap PNG that is not one of the bar's.
SCALE = """(values) => {
    const fig = document.getElementById('compare-heatmap').closest('figure');
    const bar = fig.querySelector('canvas.heatmap-bar'), ctx = bar.getContext('2d');
    const columns = ctx.getImageData(0, 0, bar.width, 1).data;
    const at = values.map((v) => { const c = Math.floor(v * 255 + 0.5) * bar.width / 256; return Array.from(columns.slice(c * 4, c * 4 + 3)); });
    const img = document.getElementById('compare-heatmap'), c = new OffscreenCanvas(img.naturalWidth, img.naturalHeight);
    const g = c.getContext('2d'); g.drawImage(img, 0, 0);
    const px = g.getImageData(0, 0, c.width, c.height).data, inBar = new Set(), outside = new Set();
    for (let i = 0; i < columns.length; i += 4) inBar.add(columns.slice(i, i + 3).join());
    for (let i = 0; i < px.length; i += 4) { const k = px.slice(i, i + 3).join(); if (!inBar.has(k)) outside.add(k); }
    const r = bar.getBoundingClientRect();
    const ticks = [...fig.querySelectorAll('.heatmap-ticks span')].map((s) => { const b = s.getBoundingClientRect();
        return [s.textContent, (b.left + b.width / 2 - r.left) / r.width]; });
    return { width: bar.width, at, outside: [...outside].slice(0, 5), ticks, caption: fig.querySelector('figcaption').textContent };
}"""


def test_compare_gouraud_and_phong_at_low_tessellation(page):
    field(page, "mesh.subdivisions").locator("input").fill("1")
    wait_applied(page, "s.mesh.subdivisions === 1")
    page.select_option("#compare-field", "shading")
    page.select_option("#compare-a", "gouraud")
    page.select_option("#compare-b", "phong")
    page.click("#compare-variants")
    page.wait_for_selector("#compare-results:not([hidden])")
    page.wait_for_function("() => document.getElementById('cmp-psnr').textContent !== ''")
    assert float(page.inner_text("#cmp-psnr")) < 40 and int(page.inner_text("#cmp-max")) > 50
    assert float(page.inner_text("#cmp-flip")) > 0.01
    assert page.get_attribute("#compare-heatmap", "src").startswith("data:image/png")

    # The caption says what the map shows; the scale is the server's magma at 0, ½ and 1,
    # every colour of the heatmap is on the bar, and the ticks 0 … 1 sit over their colours.
    page.wait_for_function("() => document.getElementById('compare-heatmap').complete")
    got = page.evaluate(SCALE, [0, 0.5, 1])
    assert "FLIP" in got["caption"] and "difference" in got["caption"] and "0" in got["caption"] and "1" in got["caption"]
    magma = magma_8bit()
    for v, rgb in zip([0, 0.5, 1], got["at"]):
        want = magma[int(v * 255 + 0.5)]
        assert max(abs(int(a) - int(b)) for a, b in zip(rgb, want)) <= 1, (v, rgb, list(want))
    assert got["outside"] == [], got["outside"]
    labels = [text for text, _ in got["ticks"]]
    assert labels[0] == "0" and labels[-1] == "1" and "0.5" in labels
    for text, x in got["ticks"][1:-1]:  # the inner ticks are centred on their value's column
        assert abs(x - (int(float(text) * 255 + 0.5) + 0.5) / 256) < 0.02, (text, x)
    assert axe_violations(page) == []


def test_a_bare_heatmap_gets_a_figure_that_follows_its_hidden(page):
    """The scale's function on an <img> outside a figure (as the shader panel's #heatmap is):
    the image is wrapped in a figure with the caption and the bar, hidden while the image is."""
    state = page.evaluate("""async () => {
        const { addHeatmapScale } = await import('/heatmap-scale.js');
        const img = document.createElement('img'); img.alt = 'test heatmap'; img.hidden = true;
        document.querySelector('main').append(img);
        const fig = addHeatmapScale(img, 'What this map shows');
        const hiddenBefore = fig.hidden;
        img.hidden = false;
        await null;  // the observer's microtask, queued by the change, runs first
        return { tag: fig.tagName, inFigure: img.parentElement === fig, caption: fig.querySelector('figcaption').textContent,
                 bar: !!fig.querySelector('canvas.heatmap-bar'), hiddenBefore, hiddenAfter: fig.hidden };
    }""")
    assert state == {"tag": "FIGURE", "inFigure": True, "caption": "What this map shows", "bar": True,
                     "hiddenBefore": True, "hiddenAfter": False}
