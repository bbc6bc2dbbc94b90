"""The shader corpus (tests/shader_corpus/): every correct shader, in its dialect and run
unmodified, grades as passing against the built-in model with the matching conventions;
every mistake is caught, by the interface check (a 422 naming the name, the line and a
suggestion) or by grading."""

from __future__ import annotations

import numpy as np
import pytest

from server.errors import ShadeplayError
from server.quality.grading import DEFAULT_THRESHOLDS
from server.quality.metrics import compare, passes
from tests.shader_corpus import CORRECT, GRADING_MISTAKES, INTERFACE_MISTAKES
from tests.support import scene

SIZE = {"width": 128, "height": 128}
FLIP = DEFAULT_THRESHOLDS["flip"]


def _pixels(renderer, fields: dict) -> np.ndarray:
    return renderer.render(scene(**SIZE, **fields)).pixels


@pytest.mark.parametrize("name", sorted(CORRECT))
def test_correct_shader_grades_as_the_builtin_model(renderer, name):
    submission, builtin = CORRECT[name]
    reference = _pixels(renderer, builtin)
    student = _pixels(renderer, submission)
    c = compare(reference, student)
    # The grading threshold is FLIP 0.01 (docs/autograding.md); the margins measured are in
    # docs/shader-interface.md ("The corpus").  A lit sphere, not a blank: the comparison
    # would pass trivially on two black images.
    assert reference.mean() > 10, f"{name}: the built-in image is nearly black"
    assert passes("flip", c.flip, FLIP), f"{name}: FLIP {c.flip} over {FLIP}, max {c.max_abs}/255"


@pytest.mark.parametrize("name", sorted(INTERFACE_MISTAKES))
def test_interface_mistake_is_a_422_naming_it(renderer, name):
    fields, expected = INTERFACE_MISTAKES[name]
    with pytest.raises(ShadeplayError) as info:
        renderer.render(scene(width=16, height=16, **fields))
    err = info.value
    assert err.type == "shader_interface_error" and err.status == 422
    by_name = {e["name"]: e for e in err.errors}
    for ident, line, hint in expected:
        assert ident in by_name, f"{name}: no error for {ident}: {err.errors}"
        assert by_name[ident]["line"] == line, by_name[ident]
        assert hint in (by_name[ident]["suggestion"] or "") + by_name[ident]["message"], by_name[ident]
        assert ident in err.message  # grading's reason is the message: it names every one


@pytest.mark.parametrize("name", sorted(GRADING_MISTAKES))
def test_shading_mistake_fails_grading(renderer, name):
    fields, correct = GRADING_MISTAKES[name]
    reference = _pixels(renderer, CORRECT[correct][1])
    c = compare(reference, _pixels(renderer, fields))
    assert not passes("flip", c.flip, FLIP), f"{name}: FLIP {c.flip} passes"


def test_margins(renderer, capsys):
    """The measured FLIP of every correct shader against its built-in model (for the docs)."""
    rows = []
    for name in sorted(CORRECT):
        submission, builtin = CORRECT[name]
        c = compare(_pixels(renderer, builtin), _pixels(renderer, submission))
        rows.append((name, c.flip, c.max_abs))
    with capsys.disabled():
        print("\n" + "\n".join(f"{n}: FLIP {f:.2e} ({f / FLIP:.1%} of the threshold), max {m}/255" for n, f, m in rows))
    assert all(f <= FLIP for _, f, _ in rows)


def test_a_compile_error_names_the_dialect_that_declares_the_name(renderer):
    """Issue 28: three.js's vertex stage sent without its dialect fails to compile on
    `modelMatrix' undeclared (three.js declares it in a prefix), and the error said nothing
    of three.js.  Now the compile error names the dialect and carries the fix; the shader
    with the fix merged in grades as the built-in model."""
    submission, builtin = CORRECT["threejs/world_point"]
    bare = {k: v for k, v in submission["shader"].items() if k != "dialect"}
    with pytest.raises(ShadeplayError) as info:
        renderer.render(scene(**SIZE, **dict(submission, shader=bare)))
    err = info.value
    assert err.type == "shader_compile_error"
    named = [e for e in err.errors if e.get("name") == "modelMatrix"]
    assert named and named[0]["fix"] == {"dialect": "threejs"} and '"dialect": "threejs"' in named[0]["suggestion"]
    assert 'send "dialect": "threejs"' in err.message  # grading's reason is the message
    # An undeclared name no dialect has gets no fix.
    typo = dict(bare, vertex=bare["vertex"].replace("modelMatrix", "modelMatrx"))
    with pytest.raises(ShadeplayError) as info:
        renderer.render(scene(**SIZE, **dict(submission, shader=typo)))
    assert not any(e.get("name") == "modelMatrx" or e.get("fix") == {"dialect": "threejs"} and "modelMatrx" in e["message"]
                   for e in info.value.errors)
    fixed = dict(bare, **named[0]["fix"])
    c = compare(_pixels(renderer, builtin), _pixels(renderer, dict(submission, shader=fixed)))
    assert passes("flip", c.flip, FLIP), c.flip
