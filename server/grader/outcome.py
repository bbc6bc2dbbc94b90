"""One submission's outcome: the service's grade read against the assignment, in the shape
every writer takes (Gradescope, PrairieLearn, the gradebooks, JSON lines, the report).

Three kinds (``status``), because a course must tell them apart:
- ``graded``: every scene got a verdict; ``points`` count.
- ``format_error``: the submission cannot be graded as handed in (a file missing, a source
  the service refuses, or a shader that does not compile or does not match the interface
  in every scene).  Zero points; PrairieLearn is told it is not gradable, so the student
  loses no attempt; Gradescope shows one failing test with the messages and their lines.
- ``not_gradable``: the service failed (a render process died on every retry, or it could
  not be reached in time).  ``points`` is None, never 0: grade it again.
"""

from __future__ import annotations

from server.grader.assignment import Assignment
from server.grader.client import Graded, GraderError
from server.grader.submissions import Submission

# A scene failing with one of these in every scene is the submission's form, not its shading.
FORMAT_ERRORS = ("shader_compile_error", "shader_interface_error", "shader_compiler_crashed")
SCORES = ("flip", "psnr", "max_abs", "ssim", "over_tolerance_pct")


def _where(e: dict) -> str:
    stage = e.get("stage")
    line = e.get("line")
    head = f"{stage} shader line {line}" if stage and line else (f"{stage} shader" if stage else "")
    text = e.get("message", "")
    if e.get("suggestion"):
        text += f" ({e['suggestion']})"
    return f"{head}: {text}" if head else text


def format_messages(error: dict) -> list[str]:
    """An error's messages, one per located problem (stage and line), else its message."""
    located = [_where(e) for e in error.get("errors") or [] if isinstance(e, dict) and e.get("message")]
    return located or [error.get("message") or error.get("type", "error")]


def _blank_scenes(assignment: Assignment, status: str, reason: str, zero: bool) -> list[dict]:
    """Every scene with no render: ``zero`` scores it 0 (the submission's fault), else None."""
    out = []
    for s in assignment.scenes:
        metric, threshold = assignment.scene_metric(s)
        out.append({"name": s.name, "visibility": s.visibility, "status": status, "max_points": s.points,
                    "points": 0.0 if zero else None, "credit": 0.0 if zero else None,
                    "passed": False if zero else None, "metric": metric, "threshold": threshold,
                    "zero_credit": s.zero_credit, "value": None, "scores": {}, "reason": reason, "error": None,
                    "images": None})
    return out


def _outcome(assignment: Assignment, sub: Submission, status: str, scenes: list[dict], seconds: float,
             format_errors: list[str] = (), message: str = "") -> dict:
    max_points = assignment.max_points
    points = None if status == "not_gradable" else round(sum(s["points"] or 0.0 for s in scenes), 6)
    if not message:
        if status == "graded":
            passed = sum(bool(s["passed"]) for s in scenes)
            message = f"{points:g} / {max_points:g} points: {passed} of {len(scenes)} scenes passed"
        elif status == "format_error":
            message = "not graded as handed in (0 points): " + "; ".join(format_errors)
    return {"student": sub.student, "submission": str(sub.path), "assignment": assignment.title,
            "fingerprint": sub.fingerprint, "status": status, "points": points, "max_points": max_points,
            "score": None if points is None else 0.0 if status == "format_error" else
                     (points / max_points if max_points else 1.0),
            "format_errors": list(format_errors), "message": message, "seconds": round(seconds, 3), "scenes": scenes}


def format_error(assignment: Assignment, sub: Submission, messages: list[str], seconds: float = 0.0) -> dict:
    return _outcome(assignment, sub, "format_error",
                    _blank_scenes(assignment, "not_run", "not graded: " + "; ".join(messages), zero=True),
                    seconds, messages)


def not_gradable(assignment: Assignment, sub: Submission, why: str, seconds: float) -> dict:
    return _outcome(assignment, sub, "not_gradable", _blank_scenes(assignment, "not_run", why, zero=False), seconds,
                    message=f"not graded ({why}): this is no verdict on the submission; grade it again")


def over_budget(assignment: Assignment, sub: Submission, seconds: float) -> dict:
    """The submission's own cost: its grade ran past the assignment's time budget."""
    why = (f"the grade took over the assignment's time budget of {assignment.time_budget_s:g} s "
           "(each scene's render is also limited by the service's render timeout)")
    return _outcome(assignment, sub, "graded", _blank_scenes(assignment, "graded", why, zero=True), seconds)


def from_graded(assignment: Assignment, sub: Submission, graded: Graded) -> dict:
    """The outcome of a submission the service answered."""
    if graded.status == 0:
        return over_budget(assignment, sub, graded.seconds)
    body = graded.body
    # A job's failure comes as {"error": {...}}; an HTTP error's body is the error itself.
    err = body["error"] if isinstance(body.get("error"), dict) else body
    if graded.status in (502, 504) or (graded.status >= 500):
        return not_gradable(assignment, sub, f"the service failed: {err.get('message', graded.status)}", graded.seconds)
    if graded.status != 200:
        loc = err.get("loc") or []
        if graded.status == 413 or (loc and loc[0] == "submission"):
            # The student's source refused (too long, a NUL character): the form of the submission.
            return format_error(assignment, sub, format_messages(err), graded.seconds)
        raise GraderError(f"the service refused the assignment's grade request ({graded.status}): {err.get('message')}")
    scenes = []
    for spec, r in zip(assignment.scenes, body["scenes"], strict=True):
        images = r.get("images") or None
        if images is not None and r.get("heatmap"):
            images = dict(images, difference=r["heatmap"])
        metric, threshold = assignment.scene_metric(spec)
        infra = r["status"] == "infrastructure_error"
        scenes.append({
            "name": spec.name, "visibility": spec.visibility, "status": r["status"], "max_points": spec.points,
            "points": None if infra else r["points"], "credit": None if infra else r["credit"], "passed": r["passed"],
            "metric": metric, "threshold": threshold, "zero_credit": spec.zero_credit, "value": r.get(metric),
            "scores": {k: r[k] for k in SCORES if r.get(k) is not None}, "reason": r.get("reason"),
            "error": r.get("error"), "images": images})
    if any(s["status"] == "infrastructure_error" for s in scenes):
        first = next(s for s in scenes if s["status"] == "infrastructure_error")
        return not_gradable(assignment, sub, f"the service failed on a scene: {first['reason']}", graded.seconds)
    errors = [s["error"] for s in scenes]
    if all(e and e.get("type") in FORMAT_ERRORS for e in errors):
        messages = list(dict.fromkeys(m for e in errors for m in format_messages(e)))
        # Every scene failed with its error: credit 0, so 0 points (the service's own rule).
        return _outcome(assignment, sub, "format_error", scenes, graded.seconds, messages)
    return _outcome(assignment, sub, "graded", scenes, graded.seconds)
