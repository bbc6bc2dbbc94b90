"""Gradescope's results.json for one submission, from its Outcome (server/grader/outcome.py).

What Gradescope reads, from its "Autograder Specifications"
(https://gradescope-autograders.readthedocs.io/en/latest/specs/, the source of which is
github.com/gradescope/autograder_samples docs/specs.md): a top-level ``score`` (optional,
"required if not on each test case"; it "overrides total of tests if specified"),
``execution_time`` (seconds), ``output`` with its ``output_format``, ``visibility``,
``stdout_visibility``, ``extra_data``, and ``tests[]``, each with ``score``, ``max_score``,
``status`` ("passed" or "failed", overriding the styling that score < max_score gives),
``name`` (+ ``name_format``), ``number``, ``output`` (+ ``output_format``: "text", "html",
"simple_format", "md" or "ansi"), ``tags``, ``visibility`` ("hidden": never shown to
students; "after_due_date"; "after_published"; "visible", the default) and ``extra_data``.
A missing or malformed results.json is "The autograder failed to execute correctly"
(docs/troubleshooting.md), so the wrapper writes :func:`crash_results` when the grader dies.

Choices:
- One test per assignment scene, named by the scene, worth its points, with the scene's
  visibility.  Outputs are Markdown ("md"): the verdict, the reason in words, the partial
  credit band and the scores; compiler messages go in code blocks so a student's
  identifiers are shown as written.  No images: Gradescope renders them only through
  "html" outputs, and three data URLs per scene would make results.json megabytes; the
  class report (and PrairieLearn) carry the images.
- ``format_error``: one extra **visible** failing test, "The shader compiles and matches the
  interface" (worth 0, so the scenes still add up to the assignment's points), carrying
  every message with its stage and line, and every scene test at 0 "not graded: see the
  compile test" (a visible pre-submission check, as the specs suggest for compilation).
- ``not_gradable`` (the service failed, not the student): Gradescope has no "ungradable"
  state; any results.json it accepts records a score (the tests' total when none is
  given), and a missing one shows "failed to execute" with nothing for the student to read.
  The least harmful documented behaviour is the first, made loud: one visible failing
  test worth 0, "The grading service failed (not your fault): this submission must be
  regraded", no scene tests (so no scene shows a zero as if it were a verdict), top-level
  ``output`` saying to regrade, and ``extra_data.shadeplay.status`` = "not_gradable" so the
  instructor can find them; "Regrade All Submissions" on the Manage Submissions page
  (docs/best_practices.md) reruns them.  The 0 recorded until then is not a grade: the
  caller decides the process's exit status and says so on stdout (instructors only).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

from server.grader.jsonl import write_atomic

if TYPE_CHECKING:
    from server.grader.assignment import Assignment

# The rest of the grader (pydantic, numpy, the service's modules) is imported where it is
# used: the run_autograder wrapper writes crash_results() when the grader cannot even start,
# so this module must import with the standard library alone.

COMPILE_TEST = "The shader compiles and matches the interface"
SERVICE_TEST = "The grading service failed (not your fault): this submission must be regraded"
CRASH_TEST = "The autograder itself failed (not your fault): this submission must be regraded"
CRASH_MESSAGE_CHARS = 4000  # of the crash's message (a traceback's tail), so results.json stays small
MD_SPECIALS = set("\\`*_[]<>|#")


def md_text(text: str) -> str:
    """``text`` as literal Markdown inline text (the reason carries scene names and symbols)."""
    return "".join("\\" + c if c in MD_SPECIALS else c for c in text)


def md_code(lines: list[str]) -> str:
    """A fenced block holding ``lines`` verbatim: its fence longer than any backtick run inside."""
    body = "\n".join(lines)
    run = longest = 0
    for c in body:
        run = run + 1 if c == "`" else 0
        longest = max(longest, run)
    fence = "`" * max(3, longest + 1)
    return f"{fence}text\n{body}\n{fence}"


def num(x: float) -> str:
    """A number as people read it: 7.5, 10, 0.3333 (four decimals at most)."""
    text = f"{round(float(x), 4):.4f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def scores_text(scores: dict) -> str:
    """The scene's scores in words, the ones it has."""
    parts = []
    if scores.get("flip") is not None:
        parts.append(f"FLIP {scores['flip']:.4g}")
    if scores.get("psnr") is not None:
        parts.append(f"PSNR {scores['psnr']:.1f} dB")
    if scores.get("ssim") is not None:
        parts.append(f"SSIM {scores['ssim']:.4f}")
    if scores.get("max_abs") is not None:
        parts.append(f"largest difference {scores['max_abs']:g}/255")
    if scores.get("over_tolerance_pct") is not None:
        parts.append(f"{scores['over_tolerance_pct']:.3g}% of pixels over the tolerance")
    return ", ".join(parts)


def verdict(scene: dict) -> str:
    """"Passed", "Partial credit" or "Failed", with the points: the scene's first line."""
    points, max_points = scene.get("points") or 0.0, scene["max_points"]
    word = "Passed" if scene.get("passed") else ("Partial credit" if points > 0 else "Failed")
    return f"{word}: {num(points)} / {num(max_points)} points"


def band_text(scene: dict) -> str:
    """The scene's rule in words: full credit at the threshold, none past zero_credit."""
    from server.quality.metrics import LOWER_IS_BETTER

    metric, threshold, zero = scene["metric"], scene["threshold"], scene.get("zero_credit")
    better = "at most" if LOWER_IS_BETTER.get(metric, True) else "at least"
    rule = f"Full credit for {metric} {better} {threshold:g}"
    if zero is None:
        return rule + "; none otherwise."
    worse = "at or above" if LOWER_IS_BETTER.get(metric, True) else "at or below"
    return rule + f"; none {worse} {zero:g}; partial credit, in proportion, between."


def reason_text(scene: dict) -> str:
    """Why the scene got its points, in words (the service's reason, else made from the value)."""
    if scene.get("reason"):
        return scene["reason"]
    value = scene.get("value")
    if value is None:
        return ""
    side = "within" if scene.get("passed") else "past"
    return f"{scene['metric']} {value:.4g} is {side} the threshold {scene['threshold']:g}."


def error_lines(scene: dict) -> list[str]:
    from server.grader.outcome import format_messages

    return format_messages(scene["error"]) if scene.get("error") else []


def service_failure(outcome: dict) -> str:
    """Why a not_gradable outcome was not graded: its scenes' reason (outcome.py puts the
    cause there), else its message."""
    why = next((s["reason"] for s in outcome.get("scenes", []) if s.get("reason")), None)
    return (why or outcome.get("message") or "the grading service failed").rstrip(".")


def scene_pairs(assignment: Assignment, outcome: dict) -> list[tuple]:
    """Each assignment scene with its outcome scene, by name (the assignment is the authority
    on points and visibility; the outcome on what happened)."""
    by_name = {s["name"]: s for s in outcome.get("scenes", [])}
    missing = [s.name for s in assignment.scenes if s.name not in by_name]
    if missing:
        raise ValueError(f"the outcome of {outcome.get('student')!r} has no scene named {missing[0]!r}: "
                         f"it was graded against another assignment than {assignment.title!r}")
    return [(s, by_name[s.name]) for s in assignment.scenes]


def _scene_test(number: int, spec, scene: dict) -> dict:
    out = [f"**{md_text(verdict(scene))}**"]
    if reason := reason_text(scene):
        out.append(md_text(reason))
    out.append(md_text(band_text(scene)))
    if text := scores_text(scene.get("scores") or {}):
        out.append("Scores: " + md_text(text) + ".")
    if errors := error_lines(scene):
        out.append(md_code(errors))
    points = scene.get("points") or 0.0
    return {"name": spec.name, "name_format": "text", "number": str(number), "score": points,
            "max_score": spec.points, "status": "passed" if scene.get("passed") else "failed",
            "output": "\n\n".join(out), "output_format": "md", "visibility": spec.visibility,
            "tags": [scene["metric"]],
            "extra_data": {"credit": scene.get("credit"), "value": scene.get("value"), "metric": scene["metric"],
                           "threshold": scene["threshold"], "zero_credit": scene.get("zero_credit")}}


def _extra(outcome: dict) -> dict:
    return {"shadeplay": {"status": outcome["status"], "points": outcome.get("points"),
                          "max_points": outcome.get("max_points"), "fingerprint": outcome.get("fingerprint"),
                          "assignment": outcome.get("assignment")}}


def _top(outcome: dict, score: float, output: str, tests: list[dict]) -> dict:
    return {"score": score, "execution_time": round(float(outcome.get("seconds") or 0.0), 3),
            "output": output, "output_format": "md", "stdout_visibility": "hidden",
            "extra_data": _extra(outcome), "tests": tests}


def results(assignment: Assignment, outcome: dict) -> dict:
    """results.json for one submission's outcome."""
    status = outcome["status"]
    if status == "not_gradable":
        text = (f"**This submission was not graded:** {md_text(service_failure(outcome))}.\n\n"
                "The 0 shown is not a grade: nothing was decided about your shader. "
                "Your instructor must regrade it (Manage Submissions → Regrade All Submissions); "
                "you may also submit again.")
        test = {"name": SERVICE_TEST, "name_format": "text", "number": "0", "score": 0.0, "max_score": 0.0,
                "status": "failed", "output": text, "output_format": "md", "visibility": "visible"}
        return _top(outcome, 0.0, text, [test])

    pairs = scene_pairs(assignment, outcome)
    if status == "format_error":
        messages = list(outcome.get("format_errors") or [])
        if not messages:  # an outcome from before format_errors was filled: the scenes' own
            messages = list(dict.fromkeys(m for _, s in pairs for m in error_lines(s)))
        text = ("**Your submission could not be graded as handed in** (0 points). "
                "Fix these and submit again:\n\n" + md_code(messages or ["(no message)"]))
        tests = [{"name": COMPILE_TEST, "name_format": "text", "number": "0", "score": 0.0, "max_score": 0.0,
                  "status": "failed", "output": text, "output_format": "md", "visibility": "visible"}]
        for i, (spec, _) in enumerate(pairs, 1):
            tests.append({"name": spec.name, "name_format": "text", "number": str(i), "score": 0.0,
                          "max_score": spec.points, "status": "failed", "output": "not graded: see the compile test",
                          "output_format": "text", "visibility": spec.visibility})
        return _top(outcome, 0.0, text, tests)

    tests = [_scene_test(i, spec, scene) for i, (spec, scene) in enumerate(pairs, 1)]
    total = round(sum(t["score"] for t in tests), 6)
    shown = [t for t in tests if t["visibility"] == "visible"]
    if len(shown) == len(tests):
        summary = md_text(outcome.get("message") or f"{num(total)} / {num(assignment.max_points)} points")
    else:
        # Gradescope hides the total while tests are hidden; the output must not tell it either.
        rest = len(tests) - len(shown)
        summary = md_text(f"{num(sum(t['score'] for t in shown))} / {num(sum(t['max_score'] for t in shown))} "
                          f"points on the {len(shown)} scene{'s' * (len(shown) != 1)} shown here; "
                          f"{'another scene is' if rest == 1 else f'{rest} other scenes are'} graded and "
                          f"count{'s' * (rest == 1)}, and not shown here.")
    return _top(outcome, total, summary, tests)


def crash_results(message: str) -> dict:
    """What the wrapper writes when the grader itself crashed: a results.json that says so."""
    tail = message[-CRASH_MESSAGE_CHARS:] if message else "(no message)"
    text = ("**The autograder crashed before it could grade this submission.** This is not your fault, "
            "and the 0 shown is not a grade: tell your instructor. "
            "Instructors: fix the autograder, then rerun it (Manage Submissions → Regrade All Submissions).\n\n"
            + md_code(tail.splitlines() or [tail]))
    test = {"name": CRASH_TEST, "name_format": "text", "number": "0", "score": 0.0, "max_score": 0.0,
            "status": "failed", "output": text, "output_format": "md", "visibility": "visible"}
    return {"score": 0.0, "output": text, "output_format": "md", "stdout_visibility": "hidden",
            "extra_data": {"shadeplay": {"status": "crashed"}}, "tests": [test]}


def dumps(data: dict) -> str:
    return json.dumps(data, indent=1, sort_keys=True) + "\n"


def write(path: str | Path, data: dict) -> None:
    """results.json at ``path``, atomically (the harness never reads half a file)."""
    write_atomic(path, dumps(data))
