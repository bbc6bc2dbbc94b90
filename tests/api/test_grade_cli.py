"""``python -m server grade``, end to end, on a class of 27 (tests/grading_class/: its
README.md says who is who; expected.toml what each gets, scene by scene).

The class is graded once, by one command on the embedded service, and its outcomes are
compared with expected.toml: status, points per scene (exact where a scene is all or
nothing, within a tolerance inside a partial-credit band, where the points must also be
the band's closed form of the FLIP the run reports), the total, the compile and interface
errors with their lines, and the Canvas CSV.  While it runs (its hanging student's scenes
time out), a running service with tokens and one job per identity grades four of the same
students through async jobs, waiting out its 429s: the same points.  Then the resume (an
unchanged class is graded again by nobody; one changed file, only that one), a missing
token, and assignment files that are wrong.

SHADEPLAY_RENDER_TIMEOUT_S is 4 in the command's environment so that the hanging student
costs little; not lower: the service refuses up front a scene estimated past half of it,
and this assignment's 256² scenes are estimated at up to 1.15 s on a slow deployment.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from server.auth.tokens import FileTokenStore
from server.grader.cli import grade_main
from tests.live import LiveServer

# One process grades the class once (the module's fixture), under `make test`'s --dist loadgroup.
pytestmark = pytest.mark.xdist_group("grade_cli")

ROOT = Path(__file__).resolve().parents[2]
ASSIGNMENT = ROOT / "docs" / "examples" / "blinn_phong_point" / "assignment.toml"
CLASS = ROOT / "tests" / "grading_class"
EXPECTED = tomllib.loads((CLASS / "expected.toml").read_text())
STUDENTS = EXPECTED["students"]
TOLERANCE = EXPECTED["band_tolerance_points"]
SCENES = tomllib.loads(ASSIGNMENT.read_text())["scenes"]
MAX_POINTS = [float(s["points"]) for s in SCENES]
FORMATS = "jsonl,canvas,html"
LIVE_STUDENTS = ("alice_correct", "hana_undeclared", "liam_phong_lobe", "mia_spec_not_gated")
RENDER_TIMEOUT_S = "4"


def _env(**extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "SHADEPLAY_TOKEN"}
    return dict(env, SHADEPLAY_RENDER_TIMEOUT_S=RENDER_TIMEOUT_S, **extra)


def _command(*args) -> list[str]:
    return [sys.executable, "-m", "server", "grade", *map(str, args)]


def _run(*args, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(_command(*args), cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=timeout,
                          check=False)


def _finish(process: subprocess.Popen, timeout: float = 300) -> tuple[int, str]:
    _, err = process.communicate(timeout=timeout)
    return process.returncode, err


def _outcomes(out: Path) -> dict[str, dict]:
    lines = (out / "grades.jsonl").read_text().splitlines()
    return {o["student"]: o for o in map(json.loads, lines)}


def _posts(server: LiveServer, since: int = 0) -> list[int]:
    """The statuses of the service's answers to POST /v1/grade, from its access log's
    ``since``-th line on (the log is written before a response is sent)."""
    out = []
    for line in server.log().splitlines()[since:]:
        try:
            entry = json.loads(line)
        except ValueError:
            continue
        if entry.get("method") == "POST" and entry.get("path") == "/v1/grade":
            out.append(entry["status"])
    return out


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    """A service that wants a token, one grading job at a time per identity."""
    d = tmp_path_factory.mktemp("grade-live")
    token = FileTokenStore(d / "tokens.json").add("prof", "instructor")
    server = LiveServer(workers=1, data_dir=d, auth="required", tokens_file=str(d / "tokens.json"),
                        max_jobs_per_identity="1")
    server.token = token
    yield server
    server.stop()


@pytest.fixture(scope="module")
def graded(tmp_path_factory, request):
    """The class graded once on the embedded service and, meanwhile (the command waits out
    the service's Retry-After), four of it on the running one."""
    out = tmp_path_factory.mktemp("grade-class")
    embedded = subprocess.Popen(_command(ASSIGNMENT, CLASS, "--out", out, "--format", FORMATS, "--workers", 2),
                                cwd=ROOT, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        server = request.getfixturevalue("live")
        mark = len(server.log().splitlines())
        remote_out = tmp_path_factory.mktemp("grade-remote")
        remote = subprocess.Popen(
            _command(ASSIGNMENT, *(CLASS / s for s in LIVE_STUDENTS), "--out", remote_out, "--format", "jsonl",
                     "--url", server.url, "--token", server.token, "--parallel", 2),
            cwd=ROOT, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        remote_rc, remote_err = _finish(remote)
    finally:
        rc, err = _finish(embedded)
    done = (out / "grades.jsonl").exists()  # else the tests say why, from the command's stderr
    return {"out": out, "rc": rc, "stderr": err, "outcomes": _outcomes(out) if done else {},
            "canvas": (out / "canvas.csv").read_text(encoding="utf-8") if done else "",
            "remote": {"rc": remote_rc, "stderr": remote_err, "posts": _posts(server, mark),
                       "outcomes": _outcomes(remote_out) if (remote_out / "grades.jsonl").exists() else {}}}


def _band(i: int) -> bool:
    return "zero_credit" in SCENES[i]


def _closed_form(i: int, flip: float) -> float:
    """Scene ``i``'s points for a FLIP of ``flip``: all or nothing, or linear in its band."""
    s, threshold = SCENES[i], SCENES[i]["threshold"]
    if flip <= threshold:
        return MAX_POINTS[i]
    if not _band(i):
        return 0.0
    credit = (s["zero_credit"] - flip) / (s["zero_credit"] - threshold)
    return MAX_POINTS[i] * min(max(credit, 0.0), 1.0)


def test_the_class_is_graded_as_expected(graded):
    assert graded["rc"] == 0, graded["stderr"][-3000:]
    outcomes = graded["outcomes"]
    assert sorted(outcomes) == sorted(STUDENTS)
    for student, want in STUDENTS.items():
        got = outcomes[student]
        assert got["status"] == want["status"], (student, got["message"])
        assert got["max_points"] == sum(MAX_POINTS)
        points = [s["points"] for s in got["scenes"]]
        assert [s["name"] for s in got["scenes"]] == [s["name"] for s in SCENES]
        for i, (have, expected) in enumerate(zip(points, want["points"], strict=True)):
            partial = 0 < expected < MAX_POINTS[i]
            if partial:
                assert _band(i) and abs(have - expected) <= TOLERANCE, (student, i, have, expected)
            else:
                assert have == expected, (student, i, have, expected, got["scenes"][i]["reason"])
            value = got["scenes"][i]["value"]
            if got["status"] == "graded" and value is not None:
                # The points are the band's closed form of the FLIP reported beside them.
                assert have == pytest.approx(_closed_form(i, value), abs=1e-5), (student, i, value)
                assert got["scenes"][i]["passed"] == (value <= SCENES[i]["threshold"])
        assert got["points"] == pytest.approx(sum(points), abs=1e-6)
        assert got["score"] == pytest.approx(got["points"] / got["max_points"])
        for piece in want.get("errors", []):
            assert all(piece in m for m in got["format_errors"][:1]), (student, piece, got["format_errors"])
            assert piece in got["message"], (student, piece, got["message"])
        if got["status"] == "format_error":
            assert got["format_errors"] and got["points"] == 0
        else:
            assert got["format_errors"] == []
        if "error" in want:
            assert all(s["error"]["type"] == want["error"] for s in got["scenes"]), student
        if "line" in want:
            # The line is the student's, in every scene's error as in the format errors.
            assert all(s["error"]["errors"][0]["line"] == want["line"] for s in got["scenes"]), student


def test_the_hanging_submission_scores_zero_in_every_scene_as_its_own_cost(graded):
    victor = graded["outcomes"]["victor_hangs"]
    assert victor["status"] == "graded" and victor["points"] == 0.0
    for scene in victor["scenes"]:
        assert scene["status"] == "graded" and scene["passed"] is False and scene["value"] is None
        assert f"limit of {RENDER_TIMEOUT_S} s" in scene["reason"] and "SHADEPLAY_RENDER_TIMEOUT_S" in scene["reason"]


def test_the_class_csv_and_report_carry_every_student(graded):
    rows = list(csv.reader(graded["canvas"].splitlines()))
    assert rows[0][:5] == ["Student", "ID", "SIS User ID", "SIS Login ID", "Section"]
    assert rows[1][0].strip() == "Points Possible" and float(rows[1][5]) == sum(MAX_POINTS)
    cells = {row[0]: float(row[5]) for row in rows[2:]}
    assert cells.keys() == STUDENTS.keys()
    for student, want in STUDENTS.items():
        assert cells[student] == pytest.approx(sum(want["points"]), abs=TOLERANCE * 2 + 1e-4), student
    index = (graded["out"] / "report" / "index.html").read_text(encoding="utf-8")
    assert all(student in index for student in STUDENTS)
    statuses = [want["status"] for want in STUDENTS.values()]
    assert (f"{len(STUDENTS)} submissions: {statuses.count('graded')} graded, "
            f"{statuses.count('format_error')} format errors (0 points: not gradable as handed in), 0 not gradable "
            "(the service failed: run again)") in graded["stderr"]
    assert f"wrote {graded['out'] / 'grades.jsonl'}" in graded["stderr"]


def test_a_running_service_with_tokens_gives_the_same_points_through_its_429s(graded):
    remote = graded["remote"]
    assert remote["rc"] == 0, remote["stderr"]
    assert sorted(remote["outcomes"]) == sorted(LIVE_STUDENTS)
    for student, got in remote["outcomes"].items():
        embedded = graded["outcomes"][student]
        assert got["status"] == embedded["status"] == STUDENTS[student]["status"]
        assert [s["points"] for s in got["scenes"]] == [s["points"] for s in embedded["scenes"]], student
        assert got["format_errors"] == embedded["format_errors"]
    # Async jobs, one at a time: two in flight met the job limit at least once, and waited.
    posts = remote["posts"]
    assert posts.count(202) == len(LIVE_STUDENTS) and 429 in posts and set(posts) == {202, 429}, posts


def test_without_a_token_the_running_service_refuses_and_the_command_says_so(live, tmp_path):
    r = _run(ASSIGNMENT, CLASS / "alice_correct", "--out", tmp_path, "--format", "jsonl", "--url", live.url)
    assert r.returncode == 2
    assert "token" in r.stderr and "--token" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "grades.jsonl").exists()


def test_an_unchanged_class_is_not_graded_again_and_a_changed_file_only_is(graded, live, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(graded["out"], out)
    kept = {p.name: p.stat().st_mtime_ns for p in (out / ".outcomes").iterdir()}
    first = (out / "grades.jsonl").read_bytes()
    # A service nobody listens on: a run with nothing to grade never contacts one (nor
    # starts an embedded one), and still writes every output.
    r = _run(ASSIGNMENT, CLASS, "--out", out, "--format", FORMATS, "--url", "http://127.0.0.1:9")
    assert r.returncode == 0, r.stderr
    assert f"{len(STUDENTS)} unchanged since the last run, not graded again" in r.stderr
    assert (out / "grades.jsonl").read_bytes() == first
    # Kept without images (a CSV-only run), an outcome is graded again for the report.
    lean = tmp_path / "lean"
    r = _run(ASSIGNMENT, CLASS / "alice_correct", "--out", lean, "--format", "jsonl", "--workers", 1)
    assert r.returncode == 0 and "unchanged since" not in r.stderr, r.stderr
    r = _run(ASSIGNMENT, CLASS / "alice_correct", "--out", lean, "--format", "jsonl", "--url", "http://127.0.0.1:9")
    assert r.returncode == 0 and "1 unchanged" in r.stderr, r.stderr
    r = _run(ASSIGNMENT, CLASS / "alice_correct", "--out", lean, "--format", "html", "--url", "http://127.0.0.1:9")
    assert r.returncode == 2 and "cannot be reached" in r.stderr, r.stderr
    assert {p.name: p.stat().st_mtime_ns for p in (out / ".outcomes").iterdir()} == kept

    # Kate normalises N: on a copy of the class, graded on the running service this time
    # (what is kept is the outcome, whichever service gave it).
    copy = tmp_path / "class"
    shutil.copytree(CLASS, copy)
    shader = copy / "kate_n_not_normalized" / "blinn_phong.frag"
    fixed = shader.read_text().replace("vec3 N = v_normal;", "vec3 N = normalize(v_normal);")
    assert fixed != shader.read_text()
    shader.write_text(fixed)
    mark = len(live.log().splitlines())
    r = _run(ASSIGNMENT, copy, "--out", out, "--format", "jsonl", "--url", live.url, "--token", live.token)
    assert r.returncode == 0, r.stderr
    assert f"{len(STUDENTS) - 1} unchanged since the last run" in r.stderr
    assert _posts(live, mark) == [202]  # one grade sent: Kate's
    now = _outcomes(out)
    assert now["kate_n_not_normalized"]["points"] == sum(MAX_POINTS)
    assert now["kate_n_not_normalized"]["submission"] == str(copy / "kate_n_not_normalized")
    assert {k: v for k, v in now.items() if k != "kate_n_not_normalized"} == \
        {k: v for k, v in graded["outcomes"].items() if k != "kate_n_not_normalized"}


def _bad(tmp_path: Path, old: str, new: str) -> Path:
    text = ASSIGNMENT.read_text()
    assert text.count(old) == 1
    path = tmp_path / "assignment.toml"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize("old, new, named", [
    # The partial-credit band on the passing side of its threshold.
    ("zero_credit = 0.1\n", "zero_credit = 0.005\n", ["zero_credit 0.005", "scenes[1]", "threshold 0.01"]),
    # A key the file does not have (a typo of visibility).
    ('visibility = "hidden"\n', 'visible = "hidden"\n', ["scenes.4.visible", "not permitted"]),
    # The instructor's reference shader, not beside the file.
    ('scene = { lighting = "blinn_phong" }\n',
     'scene = { lighting = "blinn_phong" }\nfragment = "ref/blinn_phong.frag"\n',
     ["reference.fragment", "ref/blinn_phong.frag", "No such file"]),
], ids=["zero_credit_on_the_passing_side", "unknown_key", "reference_shader_missing"])
def test_a_bad_assignment_file_stops_the_command_naming_the_key(tmp_path, capsys, old, new, named):
    rc = grade_main([str(_bad(tmp_path, old, new)), str(CLASS / "alice_correct"), "--out", str(tmp_path / "out"),
                     "--format", "jsonl"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    for piece in named:
        assert piece in err, (piece, err)
    assert not (tmp_path / "out").exists()


def test_a_terminal_gets_a_progress_bar_and_a_log_does_not(graded, tmp_path):
    """The bar is tqdm's on stderr when it is a terminal (a pty here), and absent when it
    is a file or a pipe (CI, a cron job's log).  The class is resumed, so nothing renders."""
    import pty

    out = tmp_path / "out"
    shutil.copytree(graded["out"], out)
    args = _command(ASSIGNMENT, CLASS, "--out", out, "--format", "jsonl", "--url", "http://127.0.0.1:9")
    leader, follower = pty.openpty()
    process = subprocess.Popen(args, cwd=ROOT, env=_env(COLUMNS="120"), stdin=subprocess.DEVNULL,
                               stdout=subprocess.DEVNULL, stderr=follower)
    os.close(follower)
    seen = b""
    while True:
        try:
            chunk = os.read(leader, 4096)
        except OSError:  # the child closed its end: EIO on Linux
            break
        if not chunk:
            break
        seen += chunk
    os.close(leader)
    assert process.wait(timeout=120) == 0, seen.decode(errors="replace")[-2000:]
    text = seen.decode(errors="replace")
    assert f"{len(STUDENTS)}/{len(STUDENTS)}" in text and "submission" in text, text[-2000:]
    piped = _run(ASSIGNMENT, CLASS, "--out", out, "--format", "jsonl", "--url", "http://127.0.0.1:9")
    assert piped.returncode == 0 and f"{len(STUDENTS)}/{len(STUDENTS)}" not in piped.stderr, piped.stderr


def test_a_roster_names_the_column_and_a_wrong_column_is_warned_about(graded, tmp_path):
    """With Canvas's export as --roster, the assignment's column is found by its title
    ("Title (id)") and students by their login; a --column that is no column of the roster
    is warned about (Canvas would make a new assignment).  Resumed: nothing renders."""
    out = tmp_path / "out"
    shutil.copytree(graded["out"], out)
    title = tomllib.loads(ASSIGNMENT.read_text())["title"]
    roster = tmp_path / "roster.csv"
    roster.write_text("Student,ID,SIS User ID,SIS Login ID,Section,Other (1),{} (4242)\n"
                      "    Points Possible,,,,,5,10\n"
                      "\"Correct, Alice\",101,S101,alice_correct,A,5,\n"
                      "\"Nobody, Ned\",102,S102,ned,A,4,\n".format(title))
    base = (ASSIGNMENT, CLASS, "--out", out, "--format", "canvas", "--roster", roster, "--url", "http://127.0.0.1:9")
    r = _run(*base)
    assert r.returncode == 0 and "is no column" not in r.stderr, r.stderr
    rows = list(csv.reader((out / "canvas.csv").read_text().splitlines()))
    assert rows[0][-1] == f"{title} (4242)"
    cells = {row[3]: row[-1] for row in rows[2:]}
    assert float(cells["alice_correct"]) == sum(STUDENTS["alice_correct"]["points"]) and cells["ned"] == ""
    r = _run(*base, "--column", "HW9")
    assert r.returncode == 0 and "--column 'HW9' is no column" in r.stderr, r.stderr
