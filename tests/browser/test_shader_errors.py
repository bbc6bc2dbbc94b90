"""A shader's errors, as far as a student can trust them: the markers of the last compile
only, the compiler's first error with its cascade folded, the token underlined (not the
line), the interface's errors beside the editor, and a 422's fix applied with one click."""

from __future__ import annotations

import base64
import json
from pathlib import Path

from server.encode import decode_png
from server.reference import reference_image
from tests.browser.playground import (
    BROKEN,
    applied_scene,
    axe_violations,
    open_editor,
    type_shader,
    wait_full,
)
from tests.shader_corpus import CORRECT
from tests.support import errors_255, interior

EXAMPLE = (Path(__file__).resolve().parents[2] / "docs" / "examples" / "blinn_phong.frag").read_text()
LEARNOPENGL = CORRECT["learnopengl/basic_lighting"]

# Each marked range of the fragment editor: its text and its line.
MARKED = """() => { const view = window.__playground.editors.fragment.view;
    return [...document.querySelectorAll('#fragment-editor .cm-lintRange-error')].map(e =>
        [e.textContent, view.state.doc.lineAt(view.posAtDOM(e)).number]); }"""


def marked(page):
    return [tuple(m) for m in page.evaluate(MARKED)]


def gutter_markers(page):
    return page.locator("#fragment-editor .cm-lint-marker-error").count()


def wait_errors(page, kind="shader_compile_error"):
    """Until the answer's errors are shown, beside the editor or (wrongly) under the image."""
    page.wait_for_function("() => window.__playground.shaderErrorType || document.getElementById('error').textContent")
    assert page.evaluate("() => window.__playground.shaderErrorType") == kind, page.inner_text("#error")


def compile_(page, source):
    type_shader(page, source)
    page.evaluate("() => { window.__playground.shaderErrorType = undefined; document.getElementById('error').textContent = ''; }")
    page.click("#run-shader")


def top_items(page):
    return page.eval_on_selector_all("#compile-errors > li", "ls => ls.map(l => l.className + '|' + l.innerText)")


def test_markers_are_those_of_the_last_compile_only(page):
    open_editor(page)
    compile_(page, BROKEN)
    wait_errors(page)
    assert marked(page) == [("nope", 4)] and gutter_markers(page) == 1
    # Declared on a line above: the marked line itself is untouched, and now compiles.
    page.locator("#fragment-editor .cm-line", has_text="void main()").click()
    page.keyboard.press("End")
    page.keyboard.press("Enter")
    page.keyboard.type("float nope = 0.5;")
    page.click("#run-shader")
    wait_full(page, "s.shader && s.shader.fragment.includes('float nope')")
    assert marked(page) == [] and gutter_markers(page) == 0
    assert page.inner_text("#compile-errors") == ""
    # A compile error, then code that compiles but that the interface turns down: the
    # compiler's marker goes, the interface's marker (the uniform's name) takes its place.
    compile_(page, BROKEN)
    wait_errors(page)
    compile_(page, BROKEN.replace("out vec4 c;", "out vec4 c;\nuniform vec3 u_tint;").replace("vec4(nope)", "vec4(u_tint, 1.0)"))
    wait_errors(page, "shader_interface_error")
    assert marked(page) == [("u_tint", 3)] and gutter_markers(page) == 1


def test_a_typo_shows_its_first_error_with_the_cascade_folded_and_the_token_underlined(page):
    open_editor(page)
    # The lecture's shader with N declared under another name: Mesa reports every use of N,
    # and each call taking it with its list of overloads (28 lines for max).
    compile_(page, EXAMPLE.replace("vec3 N = ", "vec3 Nn = "))
    wait_errors(page)
    errors = page.evaluate("() => window.__playground.compileErrors")
    assert len(errors) >= 3 and "candidates are" in " ".join(e["message"] for e in errors)
    # Lines of the example itself (1-based): the first use of N after its declaration, and
    # the declaration.
    lines = EXAMPLE.splitlines()
    declared = next(i for i, s in enumerate(lines) if "vec3 N = normalize(" in s)
    used = next(i for i in range(declared + 1, len(lines)) if "(N," in lines[i]) + 1
    items = top_items(page)
    assert items[0].startswith(f"|fragment line {used}: `N' undeclared"), items
    assert items[1].startswith("more-errors|"), items
    assert len(items) == 2
    summary = page.inner_text("#compile-errors details summary")
    assert summary.startswith(f"{len(errors) - 1} more errors")
    assert page.locator("#compile-errors details ul li").first.is_hidden()  # folded
    page.click("#compile-errors details summary")
    folded = page.eval_on_selector_all("#compile-errors details ul li", "ls => ls.map(l => l.innerText)")
    assert len(folded) == len(errors) - 1
    lists = [t for t in folded if "candidates" in t]
    assert lists and all(len(t) < 200 and "…" in t for t in lists), lists  # the overloads shortened
    assert not any("dvec4" in t for t in folded)
    # Only the first error is marked, and only its token: the N of that first use.
    line = lines[used - 1]
    assert marked(page) == [("N", used)] and line.index("N,") == errors[0]["column"] - 1
    # A misspelt function: its name, not the line.
    compile_(page, EXAMPLE.replace("vec3 N = normalize(", "vec3 N = normalise("))
    wait_errors(page)
    assert marked(page) == [("normalise", declared + 1)]
    assert top_items(page) == [f"|fragment line {declared + 1}: no function with name 'normalise'"]


def test_an_interface_error_is_listed_beside_the_editor_at_each_name(page):
    open_editor(page)
    compile_(page, LEARNOPENGL[0]["shader"]["fragment"])
    wait_errors(page, "shader_interface_error")
    assert page.inner_text("#error").strip() == ""  # not under the image
    first = top_items(page)[0]
    assert "fragment line 5: `Normal` is read here" in first and 'send "dialect": "learnopengl"' in first
    image = page.locator("#image").bounding_box()
    box = page.locator("#compile-errors").bounding_box()
    editor = page.locator("#fragment-editor .cm-editor").bounding_box()
    assert box["x"] >= image["x"] + image["width"] - 1 and box["width"] > 0  # the editor's column
    assert 0 <= box["y"] - (editor["y"] + editor["height"]) < 120  # right under the editor
    names = [m[0] for m in marked(page)]
    assert names == ["Normal", "FragPos", "lightPos", "viewPos", "lightColor", "objectColor"]
    page.click("#compile-errors details summary")
    assert axe_violations(page) == []


def test_the_suggested_dialect_is_applied_with_one_click(page):
    student, builtin = LEARNOPENGL
    scene = json.loads(page.input_value("#scene"))
    scene.update(width=128, height=128, material={**scene.get("material", {}), **student["material"]}, lights=student["lights"])
    page.fill("#scene", json.dumps(scene))
    wait_full(page, "s.width === 128 && s.lights[0].position[0] === 1.2")
    open_editor(page)
    compile_(page, student["shader"]["fragment"])
    wait_errors(page, "shader_interface_error")
    assert page.input_value("#dialect") != "learnopengl"
    button = page.locator("#compile-errors .shader-fixes button")
    assert button.all_inner_texts() == ["Use the learnopengl dialect"]
    button.click()
    sent = wait_full(page, "s.shader && s.shader.dialect === 'learnopengl'")
    assert page.input_value("#dialect") == "learnopengl"
    assert page.inner_text("#compile-errors") == "" and marked(page) == []
    png = base64.b64decode(page.evaluate("""async () => { const b = new Uint8Array(await (await fetch(document.getElementById('image').src)).arrayBuffer());
        let s = ''; for (let i = 0; i < b.length; i += 8192) s += String.fromCharCode(...b.subarray(i, i + 8192)); return btoa(s); }"""))
    image = decode_png(png)
    # The float64 reference of the model the chapter is, in the scene the page sent.
    expected = {k: v for k, v in sent.items() if k != "shader"}
    expected.update({k: v for k, v in builtin.items() if k != "material"}, material={**sent.get("material", {}), **builtin["material"]})
    ref = reference_image(expected)
    mask = interior(ref.mask)
    assert mask.sum() > 2000 and image[mask].mean() > 40
    worst, rms = errors_255(image, ref.color * 255, mask)
    assert worst <= 1.5 and rms <= 0.6, (worst, rms)
    assert applied_scene(page)["shader"]["dialect"] == "learnopengl"
    # Applying it is one undo step: Undo puts the dialect back (and the errors with it).
    page.click("#undo")
    wait_errors(page, "shader_interface_error")
    assert page.input_value("#dialect") != "learnopengl"
