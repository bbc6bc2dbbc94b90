"""The assignment file (server/grader/assignment.py), submissions on disk
(server/grader/submissions.py) and the resume store (server/grader/resume.py): no GL here.
The grades themselves are tests/api/test_grade_cli.py's and tests/api/test_grade_points.py's."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import jsonschema_rs
import pytest

from server.errors import ShadeplayError
from server.grader.assignment import json_schema, load, schema_text
from server.grader.resume import Outcomes
from server.grader.submissions import discover, read

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "docs" / "examples").glob("*/assignment.toml"))
BLINN = ROOT / "docs" / "examples" / "blinn_phong_point" / "assignment.toml"

MINIMAL = """
title = "t"
[submission]
fragment = "a.frag"
[[scenes]]
name = "one"
"""


def write(tmp_path: Path, text: str, name: str = "assignment.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_the_published_schema_is_the_models():
    published = (ROOT / "docs" / "schemas" / "assignment.schema.json").read_text()
    assert published == schema_text(), "regenerate: python -m server grade --schema > docs/schemas/assignment.schema.json"


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.parent.name)
def test_the_worked_assignments_load_and_validate_against_the_schema(path):
    assert len(EXAMPLES) >= 2
    jsonschema_rs.validator_for(json_schema()).validate(tomllib.loads(path.read_text()))
    a = load(path)
    assert len(a.scenes) == 6 and all(s.scene["width"] == 256 == s.scene["height"] for s in a.scenes)
    # Each worked assignment shows every visibility a course uses, and a partial-credit band.
    assert {"visible", "hidden", "after_due_date"} <= {s.visibility for s in a.scenes}
    assert any(s.zero_credit is not None for s in a.scenes)


def test_the_schema_refuses_what_the_loader_refuses(tmp_path):
    validator = jsonschema_rs.validator_for(json_schema())
    bad = tomllib.loads(MINIMAL + 'colour = "red"\n')
    assert not validator.is_valid(bad)
    with pytest.raises(ShadeplayError) as e:
        load(write(tmp_path, MINIMAL + 'colour = "red"\n'))
    assert e.value.type == "invalid_assignment" and "colour" in e.value.message


def test_a_grade_request_carries_the_rubric_with_its_defaults(tmp_path):
    a = load(write(tmp_path, MINIMAL + """
[[scenes]]
name = "two"
points = 3
metric = "psnr"
zero_credit = 30
scene = { width = 64, height = 64 }
"""))
    body = a.grade_request({"fragment": "void main() {}"}, include_images=False)
    assert body["rubric"] == [
        {"name": "one", "points": 1.0, "metric": "flip", "threshold": 0.01},
        {"name": "two", "points": 3.0, "metric": "psnr", "threshold": 50.0, "zero_credit": 30.0},
    ]
    assert body["submission"] == {"shader": {"dialect": "shadeplay", "fragment": "void main() {}"}}
    assert body["scenes"] == [{}, {"width": 64, "height": 64}] and body["include_images"] is False
    assert body["reference"] == {} and a.max_points == 4.0


def test_a_reference_shader_is_read_beside_the_file(tmp_path):
    (tmp_path / "ref.frag").write_text("// the instructor's")
    a = load(write(tmp_path, MINIMAL + '[reference]\nfragment = "ref.frag"\ndialect = "learnopengl"\n'))
    assert a.grade_request({"fragment": "x"})["reference"] == {"shader": {"dialect": "learnopengl", "fragment": "// the instructor's"}}
    with pytest.raises(ShadeplayError) as e:
        load(write(tmp_path, MINIMAL + '[reference]\nfragment = "missing.frag"\n'))
    assert e.value.loc == ["reference", "fragment"] and "missing.frag" in e.value.message


@pytest.mark.parametrize("metric, zero, ok", [
    ("flip", 0.05, True), ("flip", 0.005, False), ("flip", 0.01, False),
    ("psnr", 30, True), ("psnr", 60, False), ("max_abs", 9, True), ("ssim", 0.999, False),
])
def test_zero_credit_must_lie_past_the_threshold(tmp_path, metric, zero, ok):
    text = MINIMAL + f'metric = "{metric}"\nzero_credit = {zero}\n'
    if ok:
        load(write(tmp_path, text))
    else:
        with pytest.raises(ShadeplayError) as e:
            load(write(tmp_path, text))
        assert "zero_credit" in e.value.message and ("above" if metric in ("flip", "max_abs") else "below") in e.value.message


@pytest.mark.parametrize("extra, says", [
    ('[[scenes]]\nname = "one"\n', "two scenes are named 'one'"),
    ('[[scenes]]\nname = "x"\nscene = { widht = 64 }\n', "widht"),
    ('[[scenes]]\nname = "x"\nvisibility = "secret"\n', "visibility"),
    ('[[scenes]]\nname = "x"\npoints = -1\n', "points"),
])
def test_a_bad_scene_is_named(tmp_path, extra, says):
    with pytest.raises(ShadeplayError) as e:
        load(write(tmp_path, MINIMAL + extra))
    assert says in e.value.message


def test_json_and_toml_are_the_same_assignment(tmp_path):
    raw = tomllib.loads(BLINN.read_text())
    (tmp_path / "blinn_phong.frag").write_text("x")
    as_json = load(write(tmp_path, json.dumps(raw), "a.json"))
    assert as_json.grade_request({"fragment": "x"}) == load(BLINN).grade_request({"fragment": "x"})
    with pytest.raises(ShadeplayError, match="not TOML"):
        load(write(tmp_path, "title = ", "b.toml"))


def test_submissions_are_found_in_each_layout(tmp_path):
    a = load(BLINN)
    cls = tmp_path / "class"
    (cls / "alice").mkdir(parents=True)
    (cls / "alice" / "blinn_phong.frag").write_text("a")
    (cls / "bob" / "hw3").mkdir(parents=True)
    (cls / "bob" / "hw3" / "Blinn_Phong.FRAG").write_text("b")  # in a sub-folder, another case
    (cls / "carol.frag").write_text("c")  # grade_folder.py's layout: a file per student
    (cls / "notes.txt").write_text("not a submission")
    (cls / ".git").mkdir()
    found = discover([cls], a)
    assert [s for s, _ in found] == ["alice", "bob", "carol"]
    subs = {s: read(s, p, a) for s, p in found}
    assert {s: sub.sources for s, sub in subs.items()} == {"alice": {"fragment": "a"}, "bob": {"fragment": "b"},
                                                          "carol": {"fragment": "c"}}
    # A folder holding the file is one submission; --single takes any folder as one.
    assert discover([cls / "alice"], a) == [("alice", cls / "alice")]
    assert discover([cls / "bob"], a, single=True) == [("bob", cls / "bob")]
    # The same name from two class folders: both kept.
    (tmp_path / "late" / "alice").mkdir(parents=True)
    assert [s for s, _ in discover([cls, tmp_path / "late"], a)][:2] == ["alice", "alice~2"]


def test_a_missing_or_unreadable_file_is_a_problem_named_in_words(tmp_path):
    a = load(BLINN)
    (tmp_path / "dave").mkdir()
    (tmp_path / "dave" / "blinnphong.frag").write_text("x")
    sub = read("dave", tmp_path / "dave", a)
    assert sub.sources == {} and sub.problems == [
        "the submission has no blinn_phong.frag (the fragment shader); it holds: blinnphong.frag"]
    (tmp_path / "erin").mkdir()
    (tmp_path / "erin" / "blinn_phong.frag").write_bytes(b"void main() {}\xff\xfe")
    assert "not UTF-8" in read("erin", tmp_path / "erin", a).problems[0]


def test_a_link_in_a_submission_is_refused_not_followed(tmp_path):
    """A student's blinn_phong.frag that links to the reference solution (readable beside the
    assignment in a Gradescope container) is a format error; its target is never read."""
    a = load(BLINN)
    (tmp_path / "secret.frag").write_text("// the instructor's solution")
    (tmp_path / "mallory" / "hw").mkdir(parents=True)
    (tmp_path / "mallory" / "hw" / "blinn_phong.frag").symlink_to(tmp_path / "secret.frag")
    sub = read("mallory", tmp_path / "mallory", a)
    assert sub.sources == {} and sub.problems == ["blinn_phong.frag is a symbolic link, not a file: hand in the file itself"]
    (tmp_path / "dangling").mkdir()
    (tmp_path / "dangling" / "blinn_phong.frag").symlink_to(tmp_path / "nowhere.frag")
    assert "symbolic link" in read("dangling", tmp_path / "dangling", a).problems[0]


def test_the_fingerprint_follows_the_sources_and_the_assignment(tmp_path):
    a = load(BLINN)
    (tmp_path / "s").mkdir()
    f = tmp_path / "s" / "blinn_phong.frag"
    f.write_text("one")
    first = read("s", f.parent, a).fingerprint
    assert read("s", f.parent, a).fingerprint == first
    f.write_text("two")
    assert read("s", f.parent, a).fingerprint != first
    f.write_text("one")
    other = load(write(tmp_path, BLINN.read_text().replace("points = 2", "points = 3", 1)))
    assert read("s", f.parent, other).fingerprint != first


def test_the_resume_store_keeps_gradable_outcomes_only(tmp_path):
    store = Outcomes(tmp_path)
    store.put({"student": "../../etc/passwd", "fingerprint": "f1", "status": "graded", "points": 3})
    assert store.get("../../etc/passwd", "f1")["points"] == 3
    assert store.get("../../etc/passwd", "f2") is None  # changed: graded again
    assert all(p.parent == store.dir for p in store.dir.iterdir())  # no name escapes the folder
    store.put({"student": "x", "fingerprint": "f1", "status": "not_gradable", "points": None})
    assert store.get("x", "f1") is None  # the service failed: always graded again
    store._path("y").write_text('{"student": "y", "fing')  # cut short by a crash
    assert store.get("y", "f1") is None
