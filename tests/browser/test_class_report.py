"""The class report (server/grader/report.py) opened from disk in Chromium: the table's points
are the outcomes', the class mean and median are statistics' own, each student's page shows
Yours / Expected / Difference where they belong, a compile error's line, a hostile name as
text, and axe finds nothing on either page.

The outcomes are built by hand from the Outcome contract (/work/helpers/outcome_spec.md);
each image is one solid colour, distinct per student, scene and role, so a pixel says which
image the browser is showing."""

from __future__ import annotations

import base64
import io
import re
import statistics
from pathlib import Path

import pytest
from PIL import Image

from server.grader import report as report_module
from server.grader.assignment import load
from server.grader.report import student_files, write_report
from tests.browser.chromium import MISSING, MISSING_REASON, chromium
from tests.browser.playground import AXE

ASSIGNMENT = """
title = "Blinn-Phong <one> point light"
[submission]
fragment = "blinn_phong.frag"
[reference]
scene = { lighting = "blinn_phong" }
[[scenes]]
name = "The lecture's sphere"
points = 2
threshold = 0.01
[[scenes]]
name = "A scaled sphere"
points = 2
threshold = 0.01
zero_credit = 0.1
[[scenes]]
name = "A gold torus"
points = 1
visibility = "hidden"
threshold = 0.01
"""
EVIL = "../../etc/<script>alert(1)</script>"
COMPILE = "'<b>foo</b>' : undeclared identifier"
ROLE_OF = {"Yours": "submission", "Expected": "reference", "Difference": "difference"}


def colour(student: int, scene: int, role: str) -> tuple[int, int, int]:
    k = 40 * student + 10 * scene
    return {"submission": (220, k, 30), "reference": (30, 220, k), "difference": (k, 30, 220)}[role]


def png_url(rgb) -> str:
    buf = io.BytesIO()
    Image.new("RGB", (8, 6), rgb).save(buf, "PNG")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()


def scene_result(assignment, i, student, credit=None, status="graded", error=None):
    s = assignment.scenes[i]
    graded = status == "graded"
    value = None if not graded else 0.005 if credit == 1 else 0.01 + (1 - credit) * 0.09 if s.zero_credit else 0.2
    return {"name": s.name, "visibility": s.visibility, "status": status,
            "points": credit * s.points if graded else None, "max_points": s.points,
            "credit": credit if graded else None, "passed": credit == 1 if graded else None,
            "metric": "flip", "threshold": 0.01, "zero_credit": s.zero_credit, "value": value,
            "scores": {"flip": value, "psnr": 31.5} if graded else {},
            "reason": None if not graded or credit == 1 else f"flip {value:.4f} is above the threshold 0.01",
            "error": error,
            "images": {role: png_url(colour(student, i, role)) for role in ("submission", "reference", "difference")}
            if graded else None}


def outcome(assignment, student, status, scenes, format_errors=()):
    points = None if status == "not_gradable" else sum(s["points"] or 0 for s in scenes)
    return {"student": student, "submission": f"/class/{student}", "assignment": assignment.title,
            "fingerprint": "0" * 64, "status": status, "points": points, "max_points": assignment.max_points,
            "score": None if points is None else points / assignment.max_points, "format_errors": list(format_errors),
            "message": f"{status}: {points} points", "seconds": 0.5, "scenes": scenes}


def class_of(assignment):
    a = assignment
    graded = {"alice": (1, 1, 1), "bob": (1, 0.75, 0), "carol": (0, 0, 1)}
    out = [outcome(a, name, "graded", [scene_result(a, i, n, c) for i, c in enumerate(credits)])
           for n, (name, credits) in enumerate(graded.items())]
    err = {"type": "shader_compile_error", "message": f"the shader does not compile: fragment shader line 12: {COMPILE}",
           "errors": [{"stage": "fragment", "line": 12, "column": 5, "message": COMPILE}]}
    out.append(outcome(a, EVIL, "format_error", [scene_result(a, i, 3, status="not_run", error=err) for i in range(3)],
                       [f"fragment shader line 12: {COMPILE}"]))
    out.append(outcome(a, "dora", "not_gradable",
                       [scene_result(a, 0, 4, status="infrastructure_error",
                                     error={"type": "infrastructure_error", "message": "the render process died"}),
                        *(scene_result(a, i, 4, status="not_run") for i in (1, 2))]))
    return out


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    (root / "assignment.toml").write_text(ASSIGNMENT)
    assignment = load(root / "assignment.toml")
    outcomes = class_of(assignment)
    index = write_report(root / "out", assignment, outcomes)
    return root, index, assignment, outcomes


@pytest.fixture(scope="module")
def browser():
    if MISSING:
        pytest.skip(MISSING_REASON)
    # File access from files: a file:// page may read its own images back through a canvas.
    with chromium("--allow-file-access-from-files", "--force-color-profile=srgb") as b:
        yield b


@pytest.fixture
def page(browser):
    context = browser.new_context(offline=True)
    page = context.new_page()
    page.set_default_timeout(5000)  # a page from disk is there at once: a missing element fails fast
    seen = []  # an alert, a console error or a page error: the report runs no script at all
    page.on("dialog", lambda d: (seen.append(f"dialog {d.message}"), d.dismiss()))
    page.on("pageerror", lambda e: seen.append(str(e)))
    page.on("console", lambda m: m.type == "error" and seen.append(m.text))
    yield page
    context.close()
    assert seen == []


def axe(page) -> list:
    page.add_script_tag(path=str(AXE))
    return page.evaluate("async () => (await axe.run(document)).violations"
                         ".map(v => ({id: v.id, impact: v.impact, nodes: v.nodes.map(n => n.target.join(' '))}))")


def g(x) -> str:
    return f"{x:g}"


def status_words(o) -> str:
    return {"graded": "graded", "format_error": "did not compile", "not_gradable": "not gradable: grade again"}[o["status"]]


def test_the_class_table(report, page):
    _, index, assignment, outcomes = report
    page.goto(index.as_uri())
    rows = page.evaluate("""() => [...document.querySelectorAll('tbody tr')].map(tr => ({
        student: tr.querySelector('th').textContent,
        cells: [...tr.querySelectorAll('td')].map(td => ({points: td.querySelector('.points')?.textContent,
                 tag: td.querySelector('.tag')?.textContent, cls: td.className, text: td.textContent}))}))""")
    expected = sorted(outcomes, key=lambda o: o["student"].casefold())
    assert [r["student"] for r in rows] == [o["student"] for o in expected]
    n = len(assignment.scenes)
    for row, o in zip(rows, expected):
        for cell, s in zip(row["cells"][:n], o["scenes"]):
            assert cell["points"] == (f"{g(s['points'])} / {g(s['max_points'])}" if s["points"] is not None
                                      else f"— / {g(s['max_points'])}")
            # Not by colour alone: a word says what the colour does.
            word = ("not run" if s["status"] == "not_run" else "error" if s["status"] != "graded" else
                    "passed" if s["passed"] else "partial" if s["credit"] else "failed")
            assert cell["tag"] == word
        total = row["cells"][n]["points"]
        total_text = f"{g(o['points'])}" if o["status"] != "not_gradable" else "—"
        assert total == f"{total_text} / {g(assignment.max_points)}"
        assert row["cells"][n + 1]["text"] == status_words(o)
    bob = next(r for r, o in zip(rows, expected) if o["student"] == "bob")
    assert bob["cells"][1]["points"] == "1.5 / 2" and "partial" in bob["cells"][1]["cls"]

    pts = [o["points"] for o in outcomes if o["status"] == "graded"]
    assert float(page.text_content("#mean")) == pytest.approx(statistics.mean(pts), abs=0.005)
    assert float(page.text_content("#median")) == pytest.approx(statistics.median(pts), abs=0.005)
    caption = page.text_content("caption")
    assert assignment.title in caption and f"{len(outcomes)} submissions" in caption
    passed = page.evaluate("() => [...document.querySelectorAll('tfoot td.passed')].map(td => td.textContent)")
    assert passed == [f"{sum(1 for o in outcomes if o['scenes'][i]['passed'])} of "
                      f"{sum(1 for o in outcomes if o['scenes'][i]['status'] == 'graded')}" for i in range(n)]
    headers = page.evaluate("() => [...document.querySelectorAll('thead th')].map(th => th.textContent)")
    assert "hidden" in headers[3] and "hidden" not in headers[1]
    assert axe(page) == []


def test_a_dark_class_table_is_axe_clean(report, browser):
    context = browser.new_context(color_scheme="dark", offline=True)
    page = context.new_page()
    page.goto(report[1].as_uri())
    assert axe(page) == []
    page.click("tbody tr:has-text('bob') th a")
    page.wait_for_url("**/students/bob.html")
    assert axe(page) == []
    context.close()


def test_a_students_page_shows_yours_expected_difference(report, page):
    root, index, assignment, outcomes = report
    page.goto(index.as_uri())
    page.click("tbody tr:has-text('bob') th a")
    page.wait_for_url("**/students/bob.html")
    page.wait_for_load_state("load")
    assert page.text_content("h1") == "bob"
    images = page.evaluate("""() => [...document.querySelectorAll('img')].map(img => {
        const c = document.createElement('canvas');
        c.width = img.naturalWidth; c.height = img.naturalHeight;
        const g = c.getContext('2d');
        let rgb = null;
        if (img.complete && img.naturalWidth > 0) {
            g.drawImage(img, 0, 0);
            rgb = [...g.getImageData(3, 3, 1, 1).data].slice(0, 3);
        }
        return {loaded: img.complete && img.naturalWidth > 0, rgb, alt: img.alt, src: img.getAttribute('src'),
                role: img.closest('figure').querySelector('figcaption').textContent,
                scene: img.closest('section').querySelector('h2').textContent};
    })""")
    bob = next(o for o in outcomes if o["student"] == "bob")
    assert len(images) == 3 * len(assignment.scenes)
    for img in images:
        assert img["loaded"], img
        i = next(k for k, s in enumerate(assignment.scenes) if img["scene"].startswith(s.name))
        role = ROLE_OF[img["role"]]
        assert tuple(img["rgb"]) == colour(1, i, role), img
        assert img["alt"].startswith(img["role"]) and assignment.scenes[i].name in img["alt"]
        # A file beside the page, not an inline data URL.
        assert not img["src"].startswith("data:") and (root / "out" / "students" / img["src"]).is_file()
    # The partial-credit scene: its points, its value against the threshold and its band, its reason.
    section = page.inner_text("#scene-2")
    assert "1.5 / 2" in section and "partial" in section
    assert f"flip {bob['scenes'][1]['value']:.4g}" in section and "0.01" in section and "0.1" in section
    assert bob["scenes"][1]["reason"] in section
    assert "hidden" in page.inner_text("#scene-3 h2")
    assert axe(page) == []


def test_a_hostile_name_and_a_compile_error_are_text(report, page):
    root, index, _, _ = report
    page.goto(index.as_uri())
    page.get_by_role("link", name=EVIL).click()
    page.wait_for_load_state("load")
    url = Path(re.sub(r"^file://", "", page.url))
    assert url.parent == root / "out" / "students"
    assert page.text_content("h1") == EVIL
    assert page.evaluate("() => document.scripts.length") == 0
    pre = page.locator("pre")
    assert pre.is_visible()
    assert "fragment shader, line 12, column 5" in pre.inner_text() and COMPILE in pre.inner_text()
    assert page.evaluate("() => document.querySelector('pre b')") is None
    assert page.evaluate("() => document.images.length") == 0
    assert "not run" in page.inner_text("#scene-1")
    # Nothing was written anywhere but the report's folder.
    outside = [p for p in root.rglob("*") if p != root / "assignment.toml" and root / "out" not in (p, *p.parents)]
    assert outside == []
    assert axe(page) == []
    page.goto(index.as_uri())
    page.click("tbody tr:has-text('dora') th a")
    page.wait_for_url("**/students/dora.html")
    assert "not gradable: grade again" in page.inner_text("main")
    assert "the render process died" in page.inner_text("#scene-1")


def test_student_file_names_stay_inside_and_apart(tmp_path, monkeypatch):
    (tmp_path / "assignment.toml").write_text(ASSIGNMENT)
    a = load(tmp_path / "assignment.toml")
    names = ["../x", "/etc/passwd", "a\0b", "..", "Alice", "alice", "\uff21lice", "con", "张伟", "李娜", "bob", "bob"]
    outcomes = [outcome(a, n, "graded", [scene_result(a, i, 0, 1) for i in range(3)]) for n in names]
    outcomes[-1]["submission"] = "/elsewhere/bob"  # the same name handed in twice: two pages
    files = student_files(outcomes)
    assert all(re.fullmatch(r"[A-Za-z0-9_-][A-Za-z0-9._-]*", f) for f in files), files
    assert len({f.lower() for f in files}) == len(files), files
    out = tmp_path / "out"
    index = write_report(out, a, outcomes)
    pages = sorted(p.name for p in (out / "students").glob("*.html"))
    assert len(pages) == len(names)
    assert sorted(p for p in tmp_path.rglob("*") if out not in (p, *p.parents)) == [tmp_path / "assignment.toml"]

    # A crash while a page is replaced leaves the old page whole, and no temporary file.
    before = index.read_bytes()
    def crash(src, dst):
        raise OSError("disk gone")
    monkeypatch.setattr(report_module.os, "replace", crash)
    with pytest.raises(OSError):
        write_report(out, a, outcomes[:1])
    assert index.read_bytes() == before
    assert [p for p in out.rglob("*") if p.name.endswith(".tmp")] == []
