"""GitHub Classroom's per-test check: ``python -m server.grader.classroom GRADES.jsonl "scene name"``.

GitHub Classroom's command grader (classroom-resources/autograding-command-grader) runs one
command per test and gives the test's points when it exits 0, none otherwise.  The
workflow (docs/examples/github-classroom/) grades the submission once, with
``python -m server grade … --format jsonl``, and each test then runs this on the JSON line
it wrote: exit 0 when the scene got full credit, 1 when it did not (partial credit
included: the command grader knows only all or nothing), 2 when the grades cannot say (no
file, no such scene, more than one submission and no ``--student``).  What it prints goes
to the workflow's log, which the student reads; a scene that is not "visible" in the
assignment prints its verdict only.

It reads JSON and nothing else: no GL, no web app.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from server.grader.jsonl import read_jsonl

FULL, NOT_FULL, CANNOT_SAY = 0, 1, 2


def _points(x) -> str:
    return f"{float(x or 0):g}"


def check(outcomes: list[dict], scene: str, student: str | None = None) -> tuple[int, list[str]]:
    """The exit status and the lines to print for ``scene`` of the one outcome (or ``student``'s)."""
    if student is not None:
        outcomes = [o for o in outcomes if o.get("student") == student]
        if not outcomes:
            return CANNOT_SAY, [f"no submission of {student!r} in these grades"]
    if len(outcomes) != 1:
        return CANNOT_SAY, [f"these grades hold {len(outcomes)} submissions: name one with --student"]
    outcome = outcomes[0]
    names = [s.get("name") for s in outcome.get("scenes", [])]
    if scene not in names:
        return CANNOT_SAY, [(f"no scene named {scene!r} in the assignment {outcome.get('assignment')!r}; "
                             f"its scenes: {', '.join(map(repr, names))}")]
    s = outcome["scenes"][names.index(scene)]
    if outcome["status"] == "not_gradable":
        return NOT_FULL, [f"{scene}: not graded: {outcome.get('message') or 'the grading service failed'}",
                          "This is not a verdict on your shader: push again, or ask your instructor to rerun the workflow."]
    if outcome["status"] == "format_error":
        return NOT_FULL, [(f"{scene}: not graded (0 / {_points(s.get('max_points'))} points): "
                           "the submission could not be graded as handed in:"), *outcome.get("format_errors", [])]
    full = bool(s.get("passed"))
    word = "Passed" if full else ("Partial credit, which counts as failed here" if (s.get("points") or 0) > 0 else "Failed")
    lines = [f"{scene}: {word}: {_points(s.get('points'))} / {_points(s.get('max_points'))} points"]
    if s.get("visibility", "visible") == "visible":
        if s.get("reason"):
            lines.append(s["reason"])
        if s.get("value") is not None:
            lines.append(f"{s.get('metric')} {s['value']:.4g}, full credit at {s.get('threshold'):g}")
    else:
        lines.append("(details of this scene are hidden)")
    return (FULL if full else NOT_FULL), lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m server.grader.classroom",
                                 description="exit 0 iff the scene got full credit in grades.jsonl")
    ap.add_argument("grades", type=Path, help="the grades.jsonl of python -m server grade --format jsonl")
    ap.add_argument("scene", help="the scene's name, as the assignment file gives it")
    ap.add_argument("--student", help="the submission, when the file holds more than one")
    args = ap.parse_args(argv)
    try:
        outcomes = read_jsonl(args.grades)
    except OSError as exc:
        print(f"{args.grades}: {exc.strerror}: the grading step wrote no grades (its log says why)")
        return CANNOT_SAY
    except ValueError as exc:
        print(f"{args.grades} is not JSON lines: {exc}")
        return CANNOT_SAY
    status, lines = check(outcomes, args.scene, args.student)
    print("\n".join(lines))
    return status


if __name__ == "__main__":
    sys.exit(main())
