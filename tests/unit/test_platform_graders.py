"""The platform graders' files, without a container (tests/robustness/test_image.py runs
them in one): the Gradescope zip that make_autograder_zip.sh builds has the layout Gradescope
looks for and everything setup.sh and run_autograder use; the shell scripts parse (and pass
shellcheck where it is installed); the GitHub Classroom workflow's tests are the example
assignment's scenes with their points, and each test's command, run as the command grader
runs it (only PATH and HOME set), exits 0 exactly for the scenes that got full credit."""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import yaml

from server.grader import classroom
from server.grader.assignment import load
from tests.live import ROOT

EXAMPLE = ROOT / "docs" / "examples" / "blinn_phong_point"
SCRIPTS = [ROOT / "docker" / "gradescope" / n for n in ("setup.sh", "run_autograder", "make_autograder_zip.sh")]
SCRIPTS.append(ROOT / "docker" / "prairielearn" / "grade.sh")
WORKFLOW = ROOT / "docs" / "examples" / "github-classroom" / ".github" / "workflows" / "classroom.yml"
COMMAND_GRADER = "classroom-resources/autograding-command-grader@v1"
REPORTER = "classroom-resources/autograding-grading-reporter@v1"


def make_zip(assignment: Path, out: Path) -> zipfile.ZipFile:
    subprocess.run(["bash", str(ROOT / "docker" / "gradescope" / "make_autograder_zip.sh"), str(assignment), str(out)],
                   check=True, capture_output=True, text=True, timeout=120, cwd=out.parent)
    return zipfile.ZipFile(out)


def tree(root: Path) -> set[str]:
    return {p.relative_to(root).as_posix() for p in root.rglob("*")
            if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"}


def test_the_gradescope_zip_holds_the_grader_and_the_assignment_at_its_root(tmp_path):
    z = make_zip(EXAMPLE, tmp_path / "autograder.zip")
    names = set(z.namelist())
    files = {n for n in names if not n.endswith("/")}
    # Gradescope's two files at the root, executable (Gradescope runs run_autograder as is).
    for name in ("setup.sh", "run_autograder"):
        info = z.getinfo(name)
        assert stat.S_IMODE(info.external_attr >> 16) == 0o755, name
        assert z.read(name) == (ROOT / "docker" / "gradescope" / name).read_bytes()
    # The assignment's folder, byte for byte.
    assert {n[len("assignment/"):] for n in files if n.startswith("assignment/")} == tree(EXAMPLE)
    assert z.read("assignment/assignment.toml") == (EXAMPLE / "assignment.toml").read_bytes()
    # The grader: the whole package and the shaders, the lock, and what setup.sh runs.
    for folder in ("server", "shaders"):
        assert {n[len(f"shadeplay/{folder}/"):] for n in files if n.startswith(f"shadeplay/{folder}/")} \
            == tree(ROOT / folder), folder
    for name in ("requirements/runtime.txt", "pyproject.toml", "scripts/install-system-deps.sh"):
        assert z.read(f"shadeplay/{name}") == (ROOT / name).read_bytes(), name
    # The two folders the web app mounts, empty; no bytecode, nothing else at the root.
    assert {"shadeplay/static/", "shadeplay/docs/examples/"} <= names
    assert not [n for n in files if n.startswith(("shadeplay/static/", "shadeplay/docs/"))]
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]
    assert {n.split("/")[0] for n in names} == {"setup.sh", "run_autograder", "assignment", "shadeplay"}
    # Unpacked, the assignment loads with its reference from where it now is.
    z.extractall(tmp_path / "source")
    a = load(tmp_path / "source" / "assignment" / "assignment.toml")
    assert a.title == load(EXAMPLE / "assignment.toml").title and a.max_points == 10


def test_an_assignment_file_named_otherwise_becomes_assignment_toml(tmp_path):
    folder = tmp_path / "hw3"
    shutil.copytree(EXAMPLE, folder)
    (folder / "assignment.toml").rename(folder / "hw3.toml")
    (folder / ".git").mkdir()
    (folder / ".git" / "config").write_text("secret")
    z = make_zip(folder / "hw3.toml", tmp_path / "hw3.zip")
    assert z.read("assignment/assignment.toml") == (EXAMPLE / "assignment.toml").read_bytes()
    assert "assignment/hw3.toml" not in z.namelist()
    assert not [n for n in z.namelist() if "/.git" in n]  # hidden files stay out


def test_a_folder_without_an_assignment_is_refused(tmp_path):
    (tmp_path / "empty").mkdir()
    out = subprocess.run(["bash", str(ROOT / "docker" / "gradescope" / "make_autograder_zip.sh"),
                          str(tmp_path / "empty"), str(tmp_path / "x.zip")], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "no assignment.toml" in out.stderr
    assert not (tmp_path / "x.zip").exists()


def test_a_wrong_assignment_file_is_refused_in_words_before_any_zip(tmp_path):
    hw = tmp_path / "hw"
    hw.mkdir()
    text = (ROOT / "docs" / "examples" / "blinn_phong_point" / "assignment.toml").read_text()
    (hw / "assignment.toml").write_text(text.replace("zero_credit = 0.1", "zero_credit = 0.001", 1))
    out = subprocess.run(["bash", str(ROOT / "docker" / "gradescope" / "make_autograder_zip.sh"),
                          str(hw), str(tmp_path / "x.zip")], capture_output=True, text=True, timeout=60)
    assert out.returncode != 0 and "Traceback" not in out.stderr, out.stderr
    assert "the assignment file is not right" in out.stderr and "zero_credit" in out.stderr
    assert not (tmp_path / "x.zip").exists()


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_the_scripts_parse_and_pass_shellcheck(script):
    assert os.access(script, os.X_OK), f"{script} is not executable"
    out = subprocess.run(["bash", "-n", str(script)], capture_output=True, text=True, timeout=30)
    assert out.returncode == 0, out.stderr
    shellcheck = shutil.which("shellcheck")
    if shellcheck:  # not in the test lock: where it is installed, it must pass
        out = subprocess.run([shellcheck, str(script)], capture_output=True, text=True, timeout=60)
        assert out.returncode == 0, out.stdout


def test_the_prairielearn_example_names_the_image_entrypoint():
    info = json.loads((ROOT / "docker" / "prairielearn" / "example-question" / "info.json").read_text())
    opts = info["externalGradingOptions"]
    assert info["gradingMethod"] == "External" and {"uuid", "type", "title", "topic"} <= info.keys()
    assert opts["entrypoint"] == "/usr/local/bin/shadeplay-grade"
    dockerfile = (ROOT / "docker" / "prairielearn" / "Dockerfile").read_text()
    assert "COPY grade.sh /usr/local/bin/shadeplay-grade" in dockerfile
    # Longer than the assignment's own budget: a hanging shader is graded over budget, not killed.
    assert opts["timeout"] > load(EXAMPLE / "assignment.toml").time_budget_s


# GitHub Classroom -----------------------------------------------------------------------

def outcome(status: str, passed: dict[str, bool | None], points: dict[str, float] | None = None) -> dict:
    """An outcome of the example assignment (server/grader/outcome.py's shape), by hand."""
    a = load(EXAMPLE / "assignment.toml")
    scenes = []
    for s in a.scenes:
        p = (points or {}).get(s.name, s.points if passed.get(s.name) else 0.0)
        scenes.append({"name": s.name, "visibility": s.visibility, "status": "graded", "max_points": s.points,
                       "points": None if status == "not_gradable" else p, "passed": passed.get(s.name),
                       "metric": "flip", "threshold": 0.01, "value": 0.004 if passed.get(s.name) else 0.05,
                       "reason": "the highlight is too small" if not passed.get(s.name) else None})
    return {"student": "submission", "assignment": a.title, "status": status, "scenes": scenes,
            "format_errors": ["fragment shader line 22: `d2' undeclared"] if status == "format_error" else [],
            "message": "not graded (the service failed: a render process died)" if status == "not_gradable" else ""}


def test_the_classroom_check_passes_only_full_credit():
    names = [s.name for s in load(EXAMPLE / "assignment.toml").scenes]
    o = outcome("graded", {names[0]: True, names[1]: False, names[4]: True}, points={names[1]: 1.2})
    assert classroom.check([o], names[0])[0] == 0
    status, lines = classroom.check([o], names[1])
    assert status == 1 and "Partial credit" in lines[0] and "1.2 / 2 points" in lines[0]
    assert "the highlight is too small" in lines  # a visible scene says why
    assert classroom.check([o], names[2])[0] == 1
    status, lines = classroom.check([o], names[4])  # hidden: the verdict, not the details
    assert status == 0 and lines[-1] == "(details of this scene are hidden)"
    status, lines = classroom.check([outcome("format_error", {})], names[0])
    assert status == 1 and "fragment shader line 22: `d2' undeclared" in lines
    assert classroom.check([outcome("not_gradable", {})], names[0])[0] == 1
    status, lines = classroom.check([o], "No such scene")
    assert status == 2 and repr(names[0]) in lines[0]
    assert classroom.check([o, dict(o, student="bob")], names[0])[0] == 2
    assert classroom.check([o, dict(o, student="bob")], names[0], student="bob")[0] == 0


def test_the_classroom_check_without_grades_cannot_say(tmp_path, capsys):
    assert classroom.main([str(tmp_path / "grades.jsonl"), "The teapot"]) == 2
    assert "wrote no grades" in capsys.readouterr().out


def test_the_workflow_tests_each_scene_for_its_points_as_the_command_grader_runs_it(tmp_path):
    wf = yaml.safe_load(WORKFLOW.read_text())
    # GitHub Classroom reads points only from this workflow name and job name.
    assert wf["name"] == "Autograding Tests" and list(wf["jobs"]) == ["run-autograding-tests"]
    steps = wf["jobs"]["run-autograding-tests"]["steps"]
    tests = [s for s in steps if s.get("uses") == COMMAND_GRADER]
    a = load(EXAMPLE / "assignment.toml")
    assert [(t["with"]["test-name"], t["with"]["max-score"]) for t in tests] == [(s.name, s.points) for s in a.scenes]
    assert all(isinstance(t["with"]["max-score"], int) for t in tests)  # the action parseInt()s it
    reporter = next(s for s in steps if s.get("uses") == REPORTER)
    ids = [t["id"] for t in tests]
    assert reporter["with"]["runners"].split(",") == ids
    assert reporter["env"] == {f"{i.upper()}_RESULTS": f"${{{{ steps.{i}.outputs.result }}}}" for i in ids}
    grade = next(s for s in steps if s.get("name") == "Grade the submission")
    assert "--format jsonl --out .shadeplay/grades" in grade["run"]
    # The repository as the job leaves it: the grader's package under .shadeplay/src, its
    # venv, and the grades; two scenes passed, one with partial credit, the rest failed.
    work = tmp_path / "repo"
    (work / ".shadeplay" / "src").mkdir(parents=True)
    (work / ".shadeplay" / "src" / "server").symlink_to(ROOT / "server")
    (work / ".shadeplay" / "venv").symlink_to(Path(sys.executable).parents[1])
    (work / ".shadeplay" / "grades").mkdir()
    names = [s.name for s in a.scenes]
    full = {names[0], names[4]}
    o = outcome("graded", {n: n in full for n in names}, points={names[1]: 1.0})
    (work / ".shadeplay" / "grades" / "grades.jsonl").write_text(json.dumps(o) + "\n")
    env = {"PATH": os.environ["PATH"], "HOME": str(tmp_path)}  # the action passes no other variable
    for t in tests:
        out = subprocess.run(t["with"]["command"], shell=True, cwd=work, env=env, capture_output=True, text=True,
                             timeout=60)
        assert out.returncode == (0 if t["with"]["test-name"] in full else 1), (t["with"]["command"], out.stdout,
                                                                                  out.stderr)
        assert out.stdout.startswith(t["with"]["test-name"] + ":")
