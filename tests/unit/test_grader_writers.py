"""The grader's writers: Gradescope's and PrairieLearn's results.json (validated against
schemas written from each platform's documentation, tests/schemas/), Canvas's and Moodle's
gradebook CSVs (read back with the csv module), and the JSON lines.  Outcomes are built by
hand from the contract (server/grader/outcome.py); images are Pillow PNGs made here."""

from __future__ import annotations

import base64
import copy
import csv
import functools
import io
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import jsonschema_rs
import numpy as np
import pytest
from PIL import Image

from server.errors import ShadeplayError
from server.grader import gradebook, gradescope, jsonl, prairielearn
from server.grader import outcome as outcomes
from server.grader.assignment import Assignment
from server.grader.client import Graded
from server.grader.submissions import Submission

SCHEMAS = Path(__file__).resolve().parents[1] / "schemas"
GRADESCOPE = jsonschema_rs.validator_for(json.loads((SCHEMAS / "gradescope_results.schema.json").read_text()))
PRAIRIELEARN = jsonschema_rs.validator_for(json.loads((SCHEMAS / "prairielearn_results.schema.json").read_text()))
COMPILE_MESSAGE = "fragment shader line 12: 'foo' : undeclared identifier"


@functools.cache
def png_url(side: int, seed: int = 0, noise: bool = False) -> str:
    rng = np.random.default_rng(seed)
    if noise:
        a = rng.integers(0, 256, (side, side, 3), dtype=np.uint8)
    else:
        a = np.full((side, side, 3), (seed * 40) % 256, np.uint8)
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, "PNG", compress_level=0 if noise else 6)  # noise does not compress
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def decode(url: str) -> Image.Image:
    return Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1])))


def assignment(n: int = 4, visibilities: tuple = ("visible", "visible", "hidden", "after_due_date")) -> Assignment:
    scenes = [{"name": f"Scene {i} <*_|>", "points": 2.0 if i < 2 else 1.0,
               "visibility": visibilities[i] if i < len(visibilities) else "visible",
               "threshold": 0.01, **({"zero_credit": 0.1} if i == 1 else {})} for i in range(n)]
    return Assignment.model_validate({"title": "Blinn-Phong with one point light",
                                      "submission": {"fragment": "blinn_phong.frag"}, "scenes": scenes})


def scene(spec, points, passed, value, reason=None, images=None, status="graded", error=None) -> dict:
    return {"name": spec.name, "visibility": spec.visibility, "status": status, "points": points,
            "max_points": spec.points, "credit": None if points is None else points / spec.points, "passed": passed,
            "metric": "flip", "threshold": 0.01, "zero_credit": spec.zero_credit, "value": value,
            "scores": {} if value is None else {"flip": value, "psnr": 38.1, "max_abs": 40, "ssim": 0.97,
                                                "over_tolerance_pct": 3.2},
            "reason": reason, "error": error, "images": images}


def outcome(a: Assignment, status: str, scenes: list[dict], student: str = "alice", format_errors=()) -> dict:
    points = None if status == "not_gradable" else round(sum(s["points"] or 0.0 for s in scenes), 6)
    return {"student": student, "submission": f"/class/{student}", "assignment": a.title, "fingerprint": "ab" * 32,
            "status": status, "points": points, "max_points": a.max_points,
            "score": None if points is None else points / a.max_points, "format_errors": list(format_errors),
            "message": f"{points} / {a.max_points:g} points" if points is not None else
            "not graded (the service failed: a render process died): grade it again",
            "seconds": 1.23, "scenes": scenes}


def images(seed: int, side: int = 32, noise: bool = False) -> dict:
    return {k: png_url(side, seed * 3 + j, noise) for j, k in enumerate(("submission", "reference", "difference"))}


def graded(a: Assignment | None = None, student: str = "alice") -> dict:
    """Partial credit: 2 + 1.5 + 0 + 1 of 6 points; scene 2 hidden, scene 3 after the due date."""
    a = a or assignment()
    s = a.scenes
    return outcome(a, "graded", [
        scene(s[0], 2.0, True, 0.004, images=images(0)),
        scene(s[1], 1.5, False, 0.0325, reason="flip 0.0325 is above the threshold 0.01; the largest difference, "
                                                "145/255, is at pixel (10, 20)", images=images(1)),
        scene(s[2], 0.0, False, 0.2, reason="flip 0.2 is above the threshold 0.01 (hidden detail)", images=images(2)),
        scene(s[3], 1.0, True, 0.001, images=images(3)),
    ], student)


def format_error(a: Assignment | None = None, student: str = "bob") -> dict:
    a = a or assignment()
    err = {"type": "shader_compile_error", "message": "the fragment shader does not compile",
           "errors": [{"stage": "fragment", "line": 12, "column": 5, "message": "'foo' : undeclared identifier"}]}
    return outcome(a, "format_error", [scene(sp, 0.0, False, None, status="graded", error=err) for sp in a.scenes],
                   student, [COMPILE_MESSAGE])


def not_gradable(a: Assignment | None = None, student: str = "carol") -> dict:
    a = a or assignment()
    why = "the service failed: a render process died"  # outcome.py: the cause is each scene's reason
    return outcome(a, "not_gradable", [scene(sp, None, None, None, why, status="not_run") for sp in a.scenes], student)


# --- Gradescope -----------------------------------------------------------------------------


def test_gradescope_graded_scores_add_up_and_each_scene_is_a_test_with_its_visibility():
    a, o = assignment(), graded()
    r = gradescope.results(a, o)
    GRADESCOPE.validate(r)
    tests = r["tests"]
    assert [t["name"] for t in tests] == [s.name for s in a.scenes]
    assert [t["max_score"] for t in tests] == [2.0, 2.0, 1.0, 1.0]
    assert [t["score"] for t in tests] == [2.0, 1.5, 0.0, 1.0]
    assert r["score"] == sum(t["score"] for t in tests) == o["points"] == 4.5
    assert [t["status"] for t in tests] == ["passed", "failed", "failed", "passed"]
    assert [t["visibility"] for t in tests] == ["visible", "visible", "hidden", "after_due_date"]
    assert {t["output_format"] for t in tests} == {"md"}
    partial = tests[1]["output"]
    assert "Partial credit: 1.5 / 2 points" in partial and "0.0325" in partial and "145/255" in partial
    assert "none at or above 0.1" in partial
    # Gradescope hides the total while tests are hidden: the top-level output must not say it.
    assert "4.5" not in r["output"] and "3.5 / 4 points on the 2 scenes shown" in r["output"]
    assert len(json.dumps(r)) < 20_000  # no images in Gradescope's file


def test_gradescope_markdown_shows_names_and_messages_literally():
    r = gradescope.results(assignment(), graded())
    assert r["tests"][0]["name"] == "Scene 0 <*_|>"  # names are text (name_format "text")
    assert r["tests"][1]["output"].count("\\_") == 0 and "\\*" not in r["tests"][1]["output"]
    assert gradescope.md_text("a_b *c* <i>") == "a\\_b \\*c\\* \\<i\\>"
    block = gradescope.md_code(["x ``` y"])
    assert block.startswith("````text\n") and block.endswith("\n````")


def test_gradescope_format_error_is_one_visible_failing_test_with_the_line():
    a = assignment()
    r = gradescope.results(a, format_error(a))
    GRADESCOPE.validate(r)
    first, *scenes = r["tests"]
    assert first["name"] == "The shader compiles and matches the interface"
    assert (first["visibility"], first["status"], first["score"]) == ("visible", "failed", 0.0)
    assert "fragment shader line 12" in first["output"] and "'foo' : undeclared identifier" in first["output"]
    assert [t["name"] for t in scenes] == [s.name for s in a.scenes]
    assert all(t["score"] == 0 and t["output"] == "not graded: see the compile test" for t in scenes)
    assert [t["max_score"] for t in scenes] == [s.points for s in a.scenes]
    assert [t["visibility"] for t in scenes] == [s.visibility for s in a.scenes]
    assert r["score"] == 0


def test_gradescope_not_gradable_records_no_scene_and_says_to_regrade():
    a = assignment()
    r = gradescope.results(a, not_gradable(a))
    GRADESCOPE.validate(r)
    (test,) = r["tests"]
    assert test["name"] == gradescope.SERVICE_TEST
    assert (test["visibility"], test["status"], test["max_score"]) == ("visible", "failed", 0.0)
    assert "regrade" in r["output"].lower() and "not a grade" in r["output"] and "render process died" in r["output"]
    assert r["extra_data"]["shadeplay"]["status"] == "not_gradable"


def test_gradescope_crash_results_tell_student_and_instructor():
    r = gradescope.crash_results("Traceback (most recent call last):\n  boom\nRuntimeError: x" + "y" * 10_000)
    GRADESCOPE.validate(r)
    (test,) = r["tests"]
    assert test["visibility"] == "visible" and r["score"] == 0
    assert "instructor" in test["output"] and "rerun" in test["output"]
    assert len(r["output"]) < gradescope.CRASH_MESSAGE_CHARS + 1000


def test_gradescope_crash_results_need_only_the_standard_library(tmp_path):
    """The wrapper writes them when the grader cannot start: a missing numpy or pydantic
    must not stop it (the child refuses to import either)."""
    path = tmp_path / "results.json"
    code = ("import sys\n"
            "for m in ('numpy', 'pydantic', 'PIL', 'httpx'): sys.modules[m] = None\n"
            "from server.grader import gradescope\n"
            f"gradescope.write({str(path)!r}, gradescope.crash_results('ImportError: numpy'))\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=Path(__file__).resolve().parents[2], timeout=60)
    r = json.loads(path.read_text())
    GRADESCOPE.validate(r)
    assert "ImportError: numpy" in r["tests"][0]["output"]


def test_gradescope_refuses_an_outcome_of_another_assignment():
    with pytest.raises(ValueError, match="another assignment"):
        gradescope.results(assignment(n=5), graded())


def test_the_schemas_catch_what_the_platforms_would_not_read():
    r = gradescope.results(assignment(), graded())
    for broken in ({**r, "tests": [{**r["tests"][0], "status": "pass"}]},
                   {**r, "tests": [{**r["tests"][0], "visibility": "secret"}]},
                   {**r, "tests": [{**r["tests"][0], "max_points": 2}]},
                   {**r, "output_format": "markdown"}):
        assert not GRADESCOPE.is_valid(broken)
    no_score = {k: v for k, v in r.items() if k != "score"}
    no_score["tests"] = [{k: v for k, v in t.items() if k != "score"} for t in r["tests"]]
    assert not GRADESCOPE.is_valid(no_score)
    p = prairielearn.results(assignment(), graded())
    for broken in ({**p, "score": 1.5}, {k: v for k, v in p.items() if k != "score"},
                   {**p, "tests": [{k: v for k, v in p["tests"][0].items() if k != "max_points"}]},
                   {**p, "tests": [{**p["tests"][0], "images": [{"url": "http://x/a.png"}]}]}):
        assert not PRAIRIELEARN.is_valid(broken)
    assert PRAIRIELEARN.is_valid({"gradable": False, "format_errors": "one message"})


# --- PrairieLearn ---------------------------------------------------------------------------


def test_prairielearn_graded_score_is_the_fraction_and_hidden_scenes_show_no_details():
    a, o = assignment(), graded()
    r = prairielearn.results(a, o)
    PRAIRIELEARN.validate(r)
    assert r["gradable"] is True
    assert r["score"] == o["points"] / o["max_points"] == 4.5 / 6
    tests = r["tests"]
    assert [t["points"] for t in tests] == [2.0, 1.5, 0.0, 1.0]
    assert [t["max_points"] for t in tests] == [2.0, 2.0, 1.0, 1.0]
    assert sum(t["points"] for t in tests) == o["points"]
    for t, spec, sc in zip(tests, a.scenes, o["scenes"]):
        if spec.visibility == "visible":
            assert [im["label"] for im in t["images"]] == ["Yours", "Expected", "Difference (FLIP)"]
            want = [sc["images"][k] for k in ("submission", "reference", "difference")]
            assert [im["url"] for im in t["images"]] == want
        else:
            assert "images" not in t and "output" not in t and t["message"].startswith("details hidden")
            assert "hidden detail" not in json.dumps(t)
    assert tests[3]["message"] == "details hidden until after the due date"
    assert "0.0325" in tests[1]["message"] and "PSNR 38.1 dB" in tests[1]["output"]


def test_prairielearn_format_error_is_not_gradable_with_the_line():
    a = assignment()
    r = prairielearn.results(a, format_error(a))
    PRAIRIELEARN.validate(r)
    assert r["gradable"] is False
    assert r["format_errors"] == [COMPILE_MESSAGE] and "line 12" in r["format_errors"][0]
    assert r["tests"] == []


def test_prairielearn_format_error_without_messages_takes_the_scenes_own():
    a = assignment()
    o = format_error(a)
    o["format_errors"] = []
    r = prairielearn.results(a, o)
    assert r["format_errors"] == [COMPILE_MESSAGE]


def test_prairielearn_not_gradable_costs_no_attempt_and_blames_the_service():
    a = assignment()
    r = prairielearn.results(a, not_gradable(a))
    PRAIRIELEARN.validate(r)
    assert r["gradable"] is False
    (msg,) = r["format_errors"]
    assert msg.startswith("The grading service failed (not your fault): the service failed: a render process died.")
    assert "Submit again" in msg


def _big(n_scenes: int, side: int = 512) -> tuple[Assignment, dict]:
    a = assignment(n=n_scenes, visibilities=())
    return a, outcome(a, "graded", [scene(s, s.points, True, 0.001, images=images(i, side, noise=True))
                                    for i, s in enumerate(a.scenes)])


@pytest.fixture(scope="module")
def six_noisy_scenes():
    return _big(6)


def test_prairielearn_six_noisy_512_scenes_fit_under_1_mb_with_their_images(six_noisy_scenes, tmp_path):
    a, o = six_noisy_scenes
    assert prairielearn.size(prairielearn._graded(a, o)) > 10 * prairielearn.MAX_BYTES  # the test's premise
    r = prairielearn.results(a, o)
    PRAIRIELEARN.validate(r)
    path = tmp_path / "results.json"
    prairielearn.write(path, r)
    assert path.stat().st_size == prairielearn.size(r) <= 1_000_000
    for t in r["tests"]:
        assert len(t["images"]) == 3
        sides = {decode(im["url"]).size for im in t["images"]}
        assert len(sides) == 1 and 16 <= next(iter(sides))[0] < 512
    assert "rendered at 512×512" in r["output"]
    assert r["score"] == 1.0


def test_prairielearn_32_scenes_fit_and_a_tiny_cap_drops_the_images(six_noisy_scenes):
    a, o = _big(32, side=256)
    r = prairielearn.results(a, o)
    PRAIRIELEARN.validate(r)
    assert prairielearn.size(r) <= 1_000_000 and len(r["tests"]) == 32
    a6, o6 = six_noisy_scenes
    small = prairielearn.results(a6, o6, max_bytes=8_000)
    assert prairielearn.size(small) <= 8_000
    assert all("images" not in t for t in small["tests"]) and "Images were left out" in small["output"]
    assert small["score"] == 1.0 and [t["points"] for t in small["tests"]] == [s.points for s in a6.scenes]


def test_prairielearn_cap_holds_for_pathological_text():
    a = assignment()
    o = format_error(a)
    o["format_errors"] = [f"fragment shader line {i}: " + "x" * 5000 for i in range(400)]
    r = prairielearn.results(a, o, max_bytes=50_000)
    assert prairielearn.size(r) <= 50_000 and r["gradable"] is False and r["format_errors"]
    PRAIRIELEARN.validate(r)


def test_outcomes_made_by_outcome_py_go_through_every_writer():
    """The contract as server/grader/outcome.py makes it: a service answer with one scene
    failing to compile (graded, 0 for it), a missing file, a failed service, over budget."""
    a = assignment()
    sub = Submission("dana", Path("/class/dana"), fingerprint="cd" * 32)
    err = {"type": "shader_compile_error", "message": "does not compile",
           "errors": [{"stage": "fragment", "line": 7, "column": 1, "message": "syntax error"}]}
    answer = {"scenes": [{"status": "graded", "points": sp.points * (i != 1), "credit": float(i != 1),
                          "passed": i != 1, "flip": 0.001, "psnr": 40.0, "error": err if i == 1 else None,
                          "reason": "does not compile" if i == 1 else None, "images": images(i),
                          "heatmap": png_url(8, i)}
                         for i, sp in enumerate(a.scenes)]}
    made = [outcomes.from_graded(a, sub, Graded(200, answer, 0.5)),
            outcomes.format_error(a, sub, ["the submission has no blinn_phong.frag (it holds: notes.txt)"]),
            outcomes.from_graded(a, sub, Graded(503, {"error": {"message": "no render process answered"}}, 9.0)),
            outcomes.from_graded(a, sub, Graded(0, {}, 121.0))]
    assert [o["status"] for o in made] == ["graded", "format_error", "not_gradable", "graded"]
    for o in made:
        g, p = gradescope.results(a, o), prairielearn.results(a, o)
        GRADESCOPE.validate(g)
        PRAIRIELEARN.validate(p)
        if o["status"] == "graded":
            assert g["score"] == o["points"] and p["score"] == o["points"] / o["max_points"]
    g = gradescope.results(a, made[0])
    assert "fragment shader line 7: syntax error" in g["tests"][1]["output"] and g["score"] == 4.0
    p = prairielearn.results(a, made[0])
    assert p["tests"][0]["images"][2]["url"] == png_url(8, 0)  # the difference is the heatmap
    assert "no blinn_phong.frag" in gradescope.results(a, made[1])["tests"][0]["output"]
    assert "no render process answered" in prairielearn.results(a, made[2])["format_errors"][0]
    assert gradebook.canvas_csv(a, made)[0].splitlines()[2:] == ["dana,,,dana,,4", "dana,,,dana,,0",
                                                                "dana,,,dana,,", "dana,,,dana,,0"]


# --- Canvas and Moodle ----------------------------------------------------------------------


def rows(text: str) -> list[list[str]]:
    return list(csv.reader(io.StringIO(text)))


def test_canvas_without_roster():
    a = assignment()
    text, unmatched = gradebook.canvas_csv(a, [graded(a), format_error(a), not_gradable(a)])
    r = rows(text)
    assert r[0] == ["Student", "ID", "SIS User ID", "SIS Login ID", "Section", a.title]
    assert r[1] == ["Points Possible", "", "", "", "", "6"]
    assert r[2:] == [["alice", "", "", "alice", "", "4.5"], ["bob", "", "", "bob", "", "0"],
                     ["carol", "", "", "carol", "", ""]]
    assert unmatched == []
    assert rows(gradebook.canvas_csv(a, [], column="HW 3: shading")[0])[0][-1] == "HW 3: shading"


ROSTER = (
    "\ufeffStudent,ID,SIS User ID,SIS Login ID,Section,Blinn-Phong with one point light (4711),Current Score\r\n"
    "    Points Possible,,,,,6,(read only)\r\n"
    ",,,,,Manual Posting,\r\n"
    '"Doe, Jane",101,S-1,jdoe,Sec A,,90\r\n'
    '"Roe, Rick",102,S-2,rroe,Sec A,,80\r\n'
    '"Poe, Ed",103,S-3,epoe,Sec B,3,70\r\n'
    '"Moe, Al",104,S-4,amoe,Sec B,,60\r\n'
    '"Twin, Same",105,,,Sec B,,\r\n'
    '"Twin, Same",106,,,Sec B,,\r\n'
    '"Student, Test",107,,,Sec A,,\r\n'
)


def test_canvas_with_roster_matches_by_each_key_in_turn(tmp_path):
    a = assignment()
    path = tmp_path / "export.csv"
    path.write_text(ROSTER, encoding="utf-8")
    roster = gradebook.read_roster(path)
    assert [r["Student"] for r in roster] == ["Doe, Jane", "Roe, Rick", "Poe, Ed", "Moe, Al", "Twin, Same",
                                              "Twin, Same", "Student, Test"]
    outs = [graded(a, " JDOE "),         # SIS Login ID, trimmed and case-insensitive
            format_error(a, "S-2"),      # SIS User ID
            graded(a, "103"),            # ID
            not_gradable(a, "al moe"),   # the name, "Last, First" read as "First Last"
            graded(a, "same twin"),      # two rows have that name: no match
            graded(a, "mallory"),        # nobody
            graded(a, "jdoe")]           # a second submission for Jane's row
    text, unmatched = gradebook.canvas_csv(a, outs, roster)
    r = rows(text)
    assert r[0] == ["Student", "ID", "SIS User ID", "SIS Login ID", "Section",
                    "Blinn-Phong with one point light (4711)"]  # the roster's header: Canvas matches by id
    assert r[1] == ["Points Possible", "", "", "", "", "6"]
    assert r[2:] == [["Doe, Jane", "101", "S-1", "jdoe", "Sec A", "4.5"],
                     ["Roe, Rick", "102", "S-2", "rroe", "Sec A", "0"],
                     ["Poe, Ed", "103", "S-3", "epoe", "Sec B", "4.5"],
                     ["Moe, Al", "104", "S-4", "amoe", "Sec B", ""],     # not_gradable: empty, never 0
                     ["Twin, Same", "105", "", "", "Sec B", ""],         # no submission: empty
                     ["Twin, Same", "106", "", "", "Sec B", ""],
                     ["Student, Test", "107", "", "", "Sec A", ""]]
    assert sorted(unmatched) == ["jdoe", "mallory", "same twin"]


def test_read_roster_refuses_a_file_that_names_no_student_column(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(ShadeplayError) as e:
        gradebook.read_roster(path)
    assert e.value.type == "invalid_roster" and "SIS Login ID" in e.value.message


@pytest.mark.parametrize("name", ["=HYPERLINK(\"http://x\")", "+1+1", "-2+3", "@SUM(A1)", "\tx"])
def test_csv_injection_is_neutralised(name):
    a = assignment()
    text, _ = gradebook.canvas_csv(a, [graded(a, name)], column=name)
    r = rows(text)
    assert r[0][-1] == "'" + name and r[2][0] == "'" + name and r[2][3] == "'" + name
    moodle, _ = gradebook.moodle_csv(a, [graded(a, name)])
    assert rows(moodle)[1][0] == "'" + name


def test_moodle_csv():
    a = assignment()
    outs = [graded(a, "alice"), format_error(a, "bob"), not_gradable(a, "carol"), graded(a, "dave")]
    text, unmatched = gradebook.moodle_csv(a, outs)
    assert rows(text) == [["idnumber", a.title], ["alice", "4.5"], ["bob", "0"], ["dave", "4.5"]]
    assert unmatched == []
    roster = [{"First name": "Alice", "Last name": "Liddell", "ID number": "A-1", "Email address": "alice@u.edu"},
              {"First name": "Bob", "Last name": "Builder", "ID number": "", "Username": "bob",
               "Email address": "bob@u.edu"},
              {"First name": "Carol", "Last name": "C", "ID number": "C-3", "Username": "carol",
               "Email address": "carol@u.edu"}]
    outs[0]["student"] = "Alice Liddell"  # by name
    text, unmatched = gradebook.moodle_csv(a, outs, roster)
    # carol (not gradable) has no row: an empty cell would erase a grade in Moodle; dave is
    # in no roster row: Moodle would abort the whole import over him.
    assert rows(text) == [["idnumber", "email", a.title], ["A-1", "alice@u.edu", "4.5"], ["bob", "bob@u.edu", "0"]]
    assert unmatched == ["dave"]


# --- JSON lines and writing -----------------------------------------------------------------


def test_jsonl_round_trip_with_and_without_images(tmp_path):
    outs = [graded(), format_error(), not_gradable()]
    path = tmp_path / "out" / "class.jsonl"
    jsonl.write_jsonl(path, outs)
    lines = path.read_text().splitlines()
    assert len(lines) == 3 and lines[0] == json.dumps(json.loads(lines[0]), sort_keys=True)
    back = jsonl.read_jsonl(path)
    stripped = copy.deepcopy(outs)
    for o in stripped:
        for s in o["scenes"]:
            s["images"] = None
    assert back == stripped and outs[0]["scenes"][0]["images"] is not None  # the caller's untouched
    jsonl.write_jsonl(path, outs, images=True)
    assert jsonl.read_jsonl(path) == outs


def test_writes_are_atomic_and_readable_by_others(tmp_path):
    path = tmp_path / "results" / "results.json"
    r = gradescope.results(assignment(), graded())
    gradescope.write(path, r)
    assert json.loads(path.read_text()) == r
    assert stat.S_IMODE(path.stat().st_mode) == 0o644
    assert os.listdir(path.parent) == ["results.json"]  # no temporary file left
    path.write_text("old")
    with pytest.raises(TypeError):
        jsonl.write_atomic(path, 123)  # fails mid-write: the old file stays, the temporary goes
    assert path.read_text() == "old" and os.listdir(path.parent) == ["results.json"]
