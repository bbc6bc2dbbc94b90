"""Grading: render a submission and a reference over the instructor's scenes, compare.

A request names a submission (fields laid over each scene: usually ``{"shader": …}``), a
reference (fields laid over each scene — a built-in variant such as
``{"lighting": "blinn_phong"}`` or a reference shader — or ``{"image": id}`` /
``{"images": [ids]}`` of uploaded reference images), up to 32 scenes, a metric and its
threshold.  Every scene gets all metrics, pass/fail on the chosen one, a heatmap and, when
it fails, a reason.  Nothing in a result depends on time or order, so a re-run gives the
same bytes.

A scene whose render process died (on every retry the pool makes) is not graded: it is
``"status": "infrastructure_error"`` with ``passed`` null, and the score counts the graded
scenes only.  A grade with no graded scene is no grade (:class:`NothingGraded`).
"""

from __future__ import annotations

import asyncio
import copy
import math
import sys
from typing import Any, Callable, Protocol

from server.errors import RenderFailed, ShadeplayError, invalid, is_int, public_message
from server.quality.metrics import METRICS
from server.scene.parse import asset_meta, parse_scene, scene_hash

MAX_SCENES = 32
# Chosen from the measured margins of the student-mistake corpus (docs/autograding.md).
DEFAULT_THRESHOLDS = {"flip": 0.01, "psnr": 50.0, "max_abs": 4, "ssim": 0.995}


def overlay(base: Any, top: Any) -> Any:
    """``top``'s fields laid over ``base``'s, objects merged key by key, the rest replaced."""
    if isinstance(base, dict) and isinstance(top, dict):
        out = copy.deepcopy(base)
        for k, v in top.items():
            out[k] = overlay(out.get(k), v) if k in out else copy.deepcopy(v)
        return out
    return copy.deepcopy(top)


def tolerance_of(body: dict) -> int:
    """The request's "tolerance": 8-bit levels a pixel may differ by (default 2)."""
    tolerance = body.get("tolerance", 2)
    if not is_int(tolerance) or not 0 <= tolerance <= 255:
        raise invalid(["tolerance"], "an integer number of 8-bit levels, 0 to 255")
    return tolerance


def finite_number(value: Any, loc: list) -> float:
    """A JSON number that is finite as a float: 1e400 parses as inf and 10**400 has no float,
    and either would make an answer JSON cannot carry (once a 500)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise invalid(loc, "a number")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise invalid(loc, f"a finite number, within ±{sys.float_info.max:.4g} (a float's range)")
    return number


def check_request(body: Any, max_scenes: int = MAX_SCENES) -> dict:
    """The request's envelope (each scene is validated when it is graded)."""
    if not isinstance(body, dict):
        raise invalid([], "a grade request is a JSON object")
    allowed = {"submission", "reference", "scenes", "metric", "threshold", "tolerance", "async"}
    for k in body:
        if k not in allowed:
            raise invalid([k], f"unknown field; the fields are {', '.join(sorted(allowed))}")
    for k in ("submission", "reference"):
        if not isinstance(body.get(k), dict):
            raise invalid([k], "required: an object of scene fields (or, for reference, {\"image\": id})")
    scenes = body.get("scenes", [{}])
    if not isinstance(scenes, list) or not scenes or not all(isinstance(s, dict) for s in scenes):
        raise invalid(["scenes"], "a list of 1 to 32 scene objects")
    if len(scenes) > max_scenes:
        raise invalid(["scenes"], f"{len(scenes)} scenes is over the limit of {max_scenes} (SHADEPLAY_MAX_GRADE_SCENES)")
    metric = body.get("metric", "flip")
    if metric not in METRICS:
        raise invalid(["metric"], f"one of {', '.join(METRICS)}")
    threshold = finite_number(body.get("threshold", DEFAULT_THRESHOLDS[metric]), ["threshold"])
    tolerance = tolerance_of(body)
    run_async = body.get("async", False)
    if not isinstance(run_async, bool):
        raise invalid(["async"], "true (answer 202 with a job to poll) or false")
    ref = body["reference"]
    if "images" in ref and (not isinstance(ref["images"], list) or len(ref["images"]) != len(scenes)):
        raise invalid(["reference", "images"], "one reference image id per scene")
    # An id that is no string names no asset (the lookup would fail with a 500).
    if ref.get("image") and not isinstance(ref["image"], str):
        raise invalid(["reference", "image"], "an uploaded image asset's id (a string)")
    for i, image_id in enumerate(ref.get("images") or []):
        if image_id and not isinstance(image_id, str):
            raise invalid(["reference", "images", i], "an uploaded image asset's id (a string)")
    return {"submission": body["submission"], "reference": ref, "scenes": scenes, "metric": metric,
            "threshold": threshold, "tolerance": tolerance, "async": run_async}


class PairGrader(Protocol):
    """What renders and compares a pair where the renderer is: RenderService (on a render
    process), or the queue worker's PngPairs (server/render/grading.py).  A pair is
    server/protocol.py's GradePair as a dict."""

    async def grade_pair(self, pair: dict) -> dict: ...


class NothingGraded(RenderFailed):
    """No scene of a grade could be graded: every pair's render process failed (a crash is
    the service's, never a grade of 0).  502 for a synchronous grade, a failed job else."""


def _not_graded(exc: RenderFailed) -> dict:
    """A pair whose render process died (on every retry): no grade, the service's error.  A
    render_timeout is no such thing: it is the scene's own cost, graded as a failed scene."""
    attempts = getattr(exc, "attempts", 1)
    msg = public_message(str(exc), "the render process failed; see the service log")
    return {"status": "infrastructure_error", "passed": None, "attempts": attempts,
            "error": {"type": "render_failed", "message": msg},
            "reason": f"not graded: the service failed on {attempts} attempt{'s' * (attempts != 1)} ({msg}); "
                      "this is no verdict on the scene: grade again"}


async def grade(
    request: dict, render: PairGrader, settings, assets, progress: Callable[[int], None] | None = None,
    concurrency: int = 2,
) -> dict:
    """Each pair rendered and compared by ``render``, ``concurrency`` pairs at once.  Scenes
    whose pairs are the same (same reference, same submission) are graded once; a
    submission equal to its reference is rendered once."""
    metric, threshold, tolerance = request["metric"], request["threshold"], request["tolerance"]
    ref_spec = request["reference"]
    crash_scenes = set((request.get("debug") or {}).get("crash_scenes") or ())
    pairs: dict[tuple, dict] = {}  # pair key -> the pair, graded once
    entries: list[dict | tuple] = []  # per scene: its finished entry, or its pair's key

    for index, base in enumerate(request["scenes"]):
        try:
            image_id = ref_spec.get("image") or (ref_spec.get("images") or [None] * (index + 1))[index]
            if image_id:
                asset_meta(assets, image_id, "image", ["reference", "image"])
                reference, ref_key = {"image": image_id}, ("image", image_id)
            else:
                ref_scene = parse_scene(overlay(base, ref_spec), settings, prefix=("scenes", index), assets=assets)
                reference, ref_key = {"scene": ref_scene}, ("scene", scene_hash(ref_scene))
        except ShadeplayError as exc:
            entries.append({"index": index, "status": "graded", "passed": False, "attempts": 0, "error": exc.to_dict(),
                            "reason": f"the reference could not be rendered: {exc.message}"})
            continue
        try:
            sub_scene = parse_scene(overlay(base, request["submission"]), settings, prefix=("scenes", index), assets=assets)
        except ShadeplayError as exc:
            entries.append({"index": index, "status": "graded", "passed": False, "attempts": 0, "error": exc.to_dict(),
                            "reason": exc.message})
            continue
        sub_key = ("scene", scene_hash(sub_scene))
        key = (ref_key, sub_key)
        pairs.setdefault(key, {"reference": reference, "submission": None if sub_key == ref_key else sub_scene,
                               "metric": metric, "threshold": threshold, "tolerance": tolerance})
        if index in crash_scenes:
            # Test hook (SHADEPLAY_TEST_HOOKS only): the render process grading it is killed.
            pairs[key]["debug"] = {"crash": True}
        entries.append(key)

    gate = asyncio.Semaphore(concurrency)
    finished = sum(isinstance(e, dict) for e in entries)
    weight = {key: entries.count(key) for key in pairs}  # scenes each pair stands for

    async def gated(key: tuple) -> dict:
        nonlocal finished
        async with gate:  # as many pairs at once as there are render processes
            try:
                result = dict(await render.grade_pair(pairs[key]))
                attempts = result.pop("attempts", 1)  # the pool's: processes the pair was tried on
                result = {"status": "graded", **result, "attempts": attempts}
            except ShadeplayError as exc:  # the pool's: a timeout (the scene's cost), a full queue
                result = {"status": "graded", "passed": False, "attempts": getattr(exc, "attempts", 1),
                          "error": exc.to_dict(), "reason": exc.message}
            except RenderFailed as exc:  # the render process died, on every retry
                result = _not_graded(exc)
        finished += weight[key]
        if progress is not None:
            progress(finished)
        return result

    keys = list(pairs)
    graded = dict(zip(keys, await asyncio.gather(*(gated(k) for k in keys))))
    results = [e if isinstance(e, dict) else {"index": i, **copy.deepcopy(graded[e])} for i, e in enumerate(entries)]
    scored = [r for r in results if r["status"] == "graded"]
    not_graded = len(results) - len(scored)
    if not scored:
        first = results[0]["error"]["message"]
        raise NothingGraded(f"no scene could be graded: the render processes failed on all {len(results)} "
                            f"({first}); this is no verdict on the submission: grade again")
    passed = sum(r["passed"] for r in scored)
    return {
        "metric": metric,
        "threshold": threshold,
        "tolerance": tolerance,
        # Over the graded scenes only: a scene the service failed on counts neither way.
        "score": passed / len(scored),
        # True: every scene passed; false: a graded scene failed; null: none failed, but
        # some could not be graded.
        "passed": True if passed == len(results) else (False if passed < len(scored) else None),
        "graded": len(scored),
        "not_graded": not_graded,
        "scenes": results,
    }
