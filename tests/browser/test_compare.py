"""Comparing two variants in a real browser (the compare endpoint's metrics and heatmap)."""

from __future__ import annotations

from tests.browser.playground import field, wait_applied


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
