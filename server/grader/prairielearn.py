"""PrairieLearn's results.json for one submission, from its Outcome (server/grader/outcome.py).

What PrairieLearn reads, from "External Grading", "Grading results"
(https://prairielearn.readthedocs.io/en/latest/externalGrading/, now docs.prairielearn.com;
the source is github.com/PrairieLearn/PrairieLearn docs/externalGrading.md):
- a gradable result needs only ``score``, "a floating-point number in the range [0.0, 1.0]";
- ``"gradable": false`` marks the submission "invalid, not gradable": "no points will be
  awarded or lost, and the student will not be penalized an attempt"; ``format_errors``
  (a string or a list of strings) says why;
- ``message``, ``output``, ``images`` and ``tests[]`` (``name``, ``description``, ``points``,
  ``max_points``, ``message``, ``output``, ``images``) are what <pl-external-grader-results>
  shows; per-test points show only if every test has both ``points`` and ``max_points``;
- images are ``{"label": ..., "url": "data:image/png;base64,..."}``;
- "this file should be limited to 1 MB": the grader host refuses a results.json over
  1024 × 1024 bytes as a failed job (apps/grader-host/src/index.ts), so ``max_bytes``
  defaults to 1 000 000, a margin under it.

Choices:
- One test per scene: its points, the reason in words, the scores, and the student's render,
  the expected one and the FLIP difference as images.
- PrairieLearn has no visibility: a scene whose visibility is not "visible" is graded and
  counted (its points are in the score, and show), but listed without images, reason or scores.
  PrairieLearn shows the results.json written at grading time, so showing them later means
  regrading with the scene made visible in the assignment file.
- ``format_error``: ``gradable: false``, ``format_errors`` = the messages (stage and line), no
  tests: the student fixes the shader and loses no attempt.
- ``not_gradable`` (the service failed): ``gradable: false`` too, the documented way to
  record no points and charge no attempt; its format error says the grading service failed,
  not the student, and to submit again.  (A grader that exits non-zero or writes no file is
  also ungradable to PrairieLearn, but with "Could not read grading results" as the only word.)
- The size cap: images are shrunk together (every side halved, re-encoded as PNG) until the
  file fits; if it still does not at 16 pixels a side, they are dropped, and ``output`` says so.
  Text is shortened only past that (a pathological message), so the cap always holds.
"""

from __future__ import annotations

import base64
import io
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

from PIL import Image

from server.encode import PNG_DATA_URL, png_data_url
from server.grader.gradescope import (  # the scene in words
    band_text,
    error_lines,
    num,
    reason_text,
    scene_pairs,
    scores_text,
    service_failure,
    verdict,
)
from server.grader.jsonl import write_atomic

if TYPE_CHECKING:
    from server.grader.assignment import Assignment

MAX_BYTES = 1_000_000
MIN_SIDE = 16  # smaller than this an image tells nothing: drop it instead
IMAGE_LABELS = (("submission", "Yours"), ("reference", "Expected"), ("difference", "Difference (FLIP)"))
TEXT_CHARS = 2000  # each string, when text alone is over the cap


def hidden_note(visibility: str) -> str:
    return {"after_due_date": "details hidden until after the due date",
            "after_published": "details hidden until grades are published"}.get(visibility, "details hidden")


def _scene_test(spec, scene: dict) -> dict:
    test = {"name": spec.name, "description": band_text(scene), "points": scene.get("points") or 0.0,
            "max_points": spec.points}
    if spec.visibility != "visible":
        test["message"] = hidden_note(spec.visibility)
        return test
    test["message"] = verdict(scene) + (f". {r}" if (r := reason_text(scene)) else "")
    out = [s] if (s := scores_text(scene.get("scores") or {})) else []
    test["output"] = "\n".join(out + error_lines(scene))
    images = scene.get("images") or {}
    urls = [{"label": label, "url": images[key]} for key, label in IMAGE_LABELS if images.get(key)]
    if urls:
        test["images"] = urls
    return test


def _graded(assignment: Assignment, outcome: dict) -> dict:
    pairs = scene_pairs(assignment, outcome)
    tests = [_scene_test(spec, scene) for spec, scene in pairs]
    points = round(sum(t["points"] for t in tests), 6)
    max_points = assignment.max_points
    score = points / max_points if max_points else 1.0
    lines = [f"{t['name']}: {num(t['points'])} / {num(t['max_points'])}" for t in tests]
    return {"gradable": True, "score": min(max(score, 0.0), 1.0),
            "message": outcome.get("message") or f"{num(points)} / {num(max_points)} points",
            "output": "\n".join(lines), "tests": tests}


def _ungradable(format_errors: list[str], message: str) -> dict:
    return {"gradable": False, "score": 0.0, "format_errors": format_errors, "message": message, "tests": []}


def results(assignment: Assignment, outcome: dict, max_bytes: int = MAX_BYTES) -> dict:
    """results.json for one submission's outcome, its JSON under ``max_bytes``."""
    status = outcome["status"]
    if status == "format_error":
        messages = list(outcome.get("format_errors") or [])
        if not messages:
            messages = list(dict.fromkeys(m for _, s in scene_pairs(assignment, outcome) for m in error_lines(s)))
        data = _ungradable(messages or ["the submission could not be graded as handed in"],
                           "Your submission could not be graded as handed in: fix the errors below and submit "
                           "again (this attempt is not counted).")
    elif status == "not_gradable":
        why = service_failure(outcome)
        failed = f"The grading service failed (not your fault): {why}. Submit again; this attempt is not counted."
        data = _ungradable([failed], "Not graded: the grading service failed, not your submission. Submit again.")
    else:
        data = _graded(assignment, outcome)
    return fit(data, max_bytes)


def dumps(data: dict) -> str:
    """The JSON as written (compact: the cap is on these bytes)."""
    return json.dumps(data, separators=(",", ":"), sort_keys=True)


def size(data: dict) -> int:
    return len(dumps(data).encode("utf-8"))


def _image_lists(data: dict) -> list[list[dict]]:
    """Every ``images`` list in ``data``: the tests' and the top level's."""
    lists = [t["images"] for t in data.get("tests", []) if t.get("images")]
    return lists + ([data["images"]] if data.get("images") else [])


def _decode(url: str) -> Image.Image | None:
    """The PNG a data URL holds; None for anything else (it cannot be shrunk, only dropped)."""
    if not url.startswith(PNG_DATA_URL):
        return None
    try:
        img = Image.open(io.BytesIO(base64.b64decode(url[len(PNG_DATA_URL):], validate=True)))
        img.load()
        return img
    except (OSError, ValueError):
        return None


def _shrunk(img: Image.Image | None, factor: int) -> str | None:
    """``img`` ``factor`` times smaller a side (box-filtered: the mean of each block), as a
    PNG data URL; None when that is under MIN_SIDE."""
    if img is None or min(img.size) // factor < MIN_SIDE:
        return None
    buf = io.BytesIO()
    img.reduce(factor).save(buf, "PNG", compress_level=9)
    return png_data_url(buf.getvalue())


def _replace_images(data: dict, urls: list[str] | None, note: str) -> dict:
    """A copy of ``data`` (sharing its strings) with the images' URLs replaced in order, or
    with no images when ``urls`` is None, and ``note`` added to its output."""
    it = iter(urls or ())

    def images(lst: list[dict]) -> list[dict]:
        return [{**im, "url": next(it)} for im in lst]

    out = {k: v for k, v in data.items() if k not in ("tests", "images")}
    out["tests"] = []
    for t in data.get("tests", []):
        test = {k: v for k, v in t.items() if k != "images"}
        if t.get("images") and urls is not None:
            test["images"] = images(t["images"])
        out["tests"].append(test)
    if data.get("images") and urls is not None:
        out["images"] = images(data["images"])
    if note:
        out["output"] = (out.get("output", "") + "\n\n" + note).strip()
    return out


def _shorten(data: dict, chars: int) -> dict:
    def cut(v):
        if isinstance(v, str):
            return v if len(v) <= chars else v[: chars - 1] + "…"
        if isinstance(v, list):
            return [cut(x) for x in v]
        if isinstance(v, dict):
            return {k: cut(x) for k, x in v.items()}
        return v
    out = cut(data)
    if len(out.get("format_errors") or []) > 50:
        out["format_errors"] = out["format_errors"][:50] + [f"and {len(data['format_errors']) - 50} more"]
    return out


def fit(data: dict, max_bytes: int = MAX_BYTES) -> dict:
    """``data`` whose JSON is at most ``max_bytes``: images shrunk, then dropped, then text cut."""
    if size(data) <= max_bytes:
        return data
    originals = [im["url"] for lst in _image_lists(data) for im in lst]
    if originals:
        text_only = size(_replace_images(data, None, ""))
        decoded = {u: _decode(u) for u in dict.fromkeys(originals)}
        first = next((im for im in decoded.values() if im is not None), None)
        # Each halving of the side quarters a PNG, about (smoothed ones shrink faster): start
        # one short of the factor that estimate gives, and go on halving from there.
        budget = max(1, max_bytes - text_only - 200)
        image_bytes = sum(len(u) for u in originals)
        k = max(1, math.ceil(math.log(image_bytes / budget, 4)) - 1) if image_bytes > budget else 1
        while True:
            factor = 2 ** k
            small = {u: _shrunk(im, factor) for u, im in decoded.items()}
            if any(v is None for v in small.values()):
                break
            w, h = first.size
            note = (f"Images are shown at {w // factor}×{h // factor} pixels (rendered at {w}×{h}) to keep "
                    "these results under PrairieLearn's 1 MB limit.")
            shrunk = _replace_images(data, [small[u] for u in originals], note)
            if size(shrunk) <= max_bytes:
                return shrunk
            k += 1
        data = _replace_images(data, None, "Images were left out: even small, they would not fit "
                                           "PrairieLearn's 1 MB limit.")
        if size(data) <= max_bytes:
            return data
    chars = TEXT_CHARS
    while chars >= 40:
        cut = _shorten(data, chars)
        if size(cut) <= max_bytes:
            return cut
        chars //= 2
    # Only the numbers are left: the score must arrive whatever the text was.
    bare = {k: data[k] for k in ("gradable", "score") if k in data}
    bare["tests"] = [{k: t[k] for k in ("name", "points", "max_points") if k in t} for t in data.get("tests", [])]
    bare = _shorten(bare, 40)
    if "format_errors" in data:
        bare["format_errors"] = ["the errors were too long to show"]
    if size(bare) > max_bytes:
        raise ValueError(f"results cannot fit in {max_bytes} bytes")
    return bare


def write(path: str | Path, data: dict) -> None:
    """results.json at ``path``, atomically, as measured by :func:`size`."""
    write_atomic(path, dumps(data))
