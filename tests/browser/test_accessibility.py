"""Accessibility of the playground in a real browser: axe-core, and a label on every control."""

from __future__ import annotations

from tests.browser.playground import axe_violations, open_editor


def test_axe_finds_no_serious_or_critical_violations(page):
    assert axe_violations(page) == []
    open_editor(page)
    page.locator("#vertex-details summary").click()
    assert axe_violations(page) == []


def test_axe_on_a_phone(phone):
    assert axe_violations(phone) == []


def test_every_control_has_a_label(page):
    open_editor(page)
    page.locator("#vertex-details summary").click()
    page.click("#tab-scene")
    unlabelled = page.evaluate("""() => [...document.querySelectorAll('input, select, textarea, button, [contenteditable=true]')]
        .filter(e => !(e.id && document.querySelector(`label[for="${e.id}"]`)) && !e.closest('label') && !e.getAttribute('aria-label')
                     && !e.getAttribute('aria-labelledby') && !(e.tagName === 'BUTTON' && e.textContent.trim()))
        .map(e => e.outerHTML.slice(0, 120))""")
    assert unlabelled == []
