"""The shader tab in a real browser: the editor, compile errors at their lines, the lecture's
example, the dialect picker, the shader in the address, the composed GLSL."""

from __future__ import annotations

from tests.browser.playground import (
    BROKEN,
    open_editor,
    open_page,
    type_shader,
    wait_full,
)


def test_the_editor_sits_beside_the_image(page):
    open_editor(page)
    image, editor = page.locator("#image").bounding_box(), page.locator("#fragment-editor .cm-editor").bounding_box()
    assert editor["x"] >= image["x"] + image["width"] - 1  # to its right
    assert editor["y"] < image["y"] + image["height"]  # level with it, not below the form
    assert page.locator("#fragment-editor .cm-lineNumbers").count() == 1


def test_glsl_is_highlighted_and_ctrl_enter_compiles_with_error_markers(page):
    open_editor(page)
    type_shader(page, BROKEN)
    colour = lambda text: page.evaluate(f"""() => {{ const s = [...document.querySelectorAll('#fragment-editor .cm-line span')].find(e => e.textContent === '{text}');
        return s ? getComputedStyle(s).color : null; }}""")
    plain = page.evaluate("() => getComputedStyle(document.querySelector('#fragment-editor .cm-content')).color")
    assert colour("vec4") not in (None, plain) and colour("void") not in (None, plain)
    page.locator("#fragment-editor .cm-content").press("Control+Enter")
    page.wait_for_selector("#compile-errors li")
    assert "fragment line 4" in page.inner_text("#compile-errors")
    marker_lines = page.evaluate("""() => [...document.querySelectorAll('#fragment-editor .cm-gutter-lint .cm-gutterElement')]
        .filter(e => e.querySelector('.cm-lint-marker-error')).map(e => {
            const top = e.getBoundingClientRect().top;
            const line = [...document.querySelectorAll('#fragment-editor .cm-lineNumbers .cm-gutterElement')].find(n => Math.abs(n.getBoundingClientRect().top - top) < 2);
            return line && line.textContent; })""")
    assert marker_lines == ["4"]
    page.hover("#fragment-editor .cm-lint-marker-error")
    page.wait_for_selector(".cm-tooltip-lint")
    assert "nope" in page.inner_text(".cm-tooltip-lint")


def test_the_lecture_example_renders_and_matches_the_builtin(page):
    open_editor(page)
    page.click("#example")
    page.wait_for_function("() => window.__playground.editors.fragment.text.includes('Blinn-Phong')")
    page.click("#run-shader")
    wait_full(page, "s.shader && s.shader.fragment.includes('Blinn-Phong')")
    assert page.inner_text("#compile-errors") == ""
    page.select_option("#variant", "blinn_phong")
    page.click("#compare")
    page.wait_for_selector("#metrics:not([hidden])")
    assert float(page.inner_text("#m-flip")) == 0.0 and page.inner_text("#m-max") == "0"
    # The heatmap says what it shows, with the colour bar under it (static/heatmap-scale.js).
    figure = page.locator("figure:has(#heatmap)")
    assert figure.is_visible() and "FLIP" in figure.locator("figcaption").inner_text()
    assert figure.locator("canvas").count() == 1
    page.select_option("#variant", "phong")
    page.click("#compare")
    page.wait_for_function("() => document.getElementById('m-max').textContent !== '0'")
    assert int(page.inner_text("#m-max")) > 10


def test_the_dialect_picker_offers_the_schemas_dialects(page):
    schema = page.evaluate("async () => (await (await fetch('/v1/schema')).json())")
    dialect = schema["$defs"].get("Shader", {}).get("properties", {}).get("dialect")
    open_editor(page)
    if dialect is None:
        assert page.locator("#dialect-field").is_hidden()
        return
    enum = dialect.get("enum") or next(b["enum"] for b in dialect.get("anyOf", []) if "enum" in b)
    assert page.eval_on_selector_all("#dialect option", "os => os.map(o => o.value)") == enum
    assert page.locator("#dialect").is_visible()


def test_the_shader_is_kept_in_the_url_and_shared_by_copy_link(page, browser, server, request):
    open_editor(page)
    source = "// kept in the address\n" + BROKEN.replace("nope", "0.5")
    type_shader(page, source)
    page.wait_for_function("() => location.hash.includes('&shader=')")
    page.click("#copy-link")
    page.wait_for_function("() => window.__playground.copied")
    link = page.evaluate("() => navigator.clipboard.readText()")
    assert "&shader=" in link and "kept" not in link  # compressed, not plain text
    other, errors = open_page(browser, server, request, url=link[len(server.url):])
    other.wait_for_function("() => window.__playground.editorReady")
    assert other.evaluate("() => window.__playground.editors.fragment.text") == source
    assert not errors
    other.context.close()
    page.reload()
    page.wait_for_function("() => window.__playground.editorReady")
    assert page.evaluate("() => window.__playground.editors.fragment.text") == source


def test_the_composed_glsl_follows_the_scene(page):
    open_editor(page)
    page.click("#composed summary")
    page.wait_for_function("() => window.__playground.composedKey && window.__playground.composedKey.lighting === 'blinn_phong'")
    page.click("#tab-scene")
    page.select_option('#controls .field[data-loc="lighting"] select', "lambert")
    page.wait_for_function("() => window.__playground.composedKey.lighting === 'lambert'")
    assert "lambert" in page.inner_text("#glsl")
