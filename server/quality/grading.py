"""Grading: render a submission and a reference over the instructor's scenes, compare.

A request names a submission (fields laid over each scene: usually ``{"shader": …}``), a
reference (fields laid over each scene — a built-in variant such as
``{"lighting": "blinn_phong"}`` or a reference shader — or ``{"image": id}`` /
``{"images": [ids]}`` of uploaded reference images), up to 32 scenes, a metric and its
threshold.  Every scene gets all metrics, pass/fail on the chosen one, a heatmap and, when
it fails, a reason.  Nothing in a result depends on time or order, so a re-run gives the
same bytes.

A rubric (one entry per scene) gives each scene a name, points, its own metric and
threshold, and optionally a partial-credit band; without one each scene is worth 1 point on
the request's metric, so the score in points is the fraction passed, as it always was.

A scene whose render process died (on every retry the pool makes) is not graded: it is
``"status": "infrastructure_error"`` with ``passed``, ``points`` and ``credit`` null, the
score counts the graded scenes only, and the grade is not ``gradable``.  A grade with no
graded scene is no grade (:class:`NothingGraded`).

With SHADEPLAY_GRADE_REFERENCE_CACHE on and a PairGrader that has ``reference_png``
(RenderService), each reference scene is rendered through the PNG cache (keyed by its ETag)
and its pair sent with the PNG: a class's submissions render each reference once.
"""

from __future__ import annotations

import asyncio
import copy
import math
from collections.abc import Callable
from typing import Any, Protocol

from server.encode import png_data_url
from server.errors import RenderFailed, ShadeplayError, public_message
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


class PairGrader(Protocol):
    """What renders and compares a pair where the renderer is: RenderService (on a render
    process), or the queue worker's PngPairs (server/render/grading.py).  A pair is
    server/protocol.py's GradePair as a dict.  One that also has ``async reference_png(scene)
    -> bytes`` (RenderService: through its PNG cache) gets rendered references from it."""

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


def scoring(request: dict, index: int) -> dict:
    """Scene ``index``'s name, metric, threshold, points and partial-credit band: its rubric
    entry (filled in by GradeRequest.request()), or the request's with 1 point and none."""
    rubric = request.get("rubric")
    if rubric:
        entry = rubric[index]
        return {"name": entry["name"], "metric": entry["metric"], "threshold": entry["threshold"],
                "max_points": entry["points"], "zero_credit": entry.get("zero_credit")}
    return {"name": f"scene {index}", "metric": request["metric"], "threshold": request["threshold"],
            "max_points": 1.0, "zero_credit": None}


def credit(entry: dict, rule: dict) -> float:
    """A graded scene's credit, 0 to 1, from its reported score on its metric:
    credit = 1 when the value passes the threshold, else
    clip((zero − value) / (zero − threshold), 0, 1): full at the threshold, none at
    zero_credit, linear between.  Without zero_credit, or with no value (the scene's error), 0."""
    if entry["passed"]:
        return 1.0
    zero, value = rule["zero_credit"], entry.get(rule["metric"])
    if zero is None or value is None:
        return 0.0
    # zero lies strictly on the failing side (GradeRequest checks it): never a division by 0.
    c = (zero - value) / (zero - rule["threshold"])
    # A failed scene never reads as full credit, even where float rounding would give 1.
    return min(max(c, 0.0), math.nextafter(1.0, 0.0))


def _scored(index: int, rule: dict, result: dict) -> dict:
    """The scene's answer: the pair's result with the scene's name, rule, points and credit."""
    entry = {"index": index, "name": rule["name"], **result,
             "metric": rule["metric"], "threshold": rule["threshold"], "max_points": rule["max_points"]}
    if entry["status"] == "graded":
        entry["credit"] = credit(entry, rule)
        entry["points"] = round(rule["max_points"] * entry["credit"], 6)
    else:  # not graded: no verdict, so no points either way
        entry["credit"] = entry["points"] = None
    return entry


def _reference_failed(exc: ShadeplayError) -> dict:
    """A cached reference's own failure, answered as the render process answers it uncached."""
    return {"status": "graded", "passed": False, "error": exc.to_dict(),
            "reason": f"the reference could not be rendered: {exc.message}", "attempts": getattr(exc, "attempts", 1)}


async def grade(
    request: dict, render: PairGrader, settings, assets, progress: Callable[[int], None] | None = None,
    concurrency: int = 2,
) -> dict:
    """Each pair rendered and compared by ``render``, ``concurrency`` pairs at once.  Scenes
    whose pairs are the same (same reference, same submission, same metric and threshold)
    are graded once; a submission equal to its reference is rendered once."""
    tolerance = request["tolerance"]
    ref_spec = request["reference"]
    include_images = bool(request.get("include_images"))
    crash_scenes = set((request.get("debug") or {}).get("crash_scenes") or ())
    sleep_s = (request.get("debug") or {}).get("sleep_s")
    rules = [scoring(request, i) for i in range(len(request["scenes"]))]
    # References through the PNG cache, where the grader has one (and the cache may hold
    # anything: else the PNG would only cost a job and a trip); 16-bit PNGs are not the
    # render's 8-bit pixels, so such a reference is rendered with its pair as before.
    cache = settings.grade_reference_cache and settings.png_cache_bytes > 0 and hasattr(render, "reference_png")
    cached: set[tuple] = set()  # the keys of the pairs whose reference comes from the cache
    pairs: dict[tuple, dict] = {}  # pair key -> the pair, graded once
    entries: list[dict | tuple] = []  # per scene: its finished entry, or its pair's key

    for index, base in enumerate(request["scenes"]):
        metric, threshold = rules[index]["metric"], rules[index]["threshold"]
        try:
            image_id = ref_spec.get("image") or (ref_spec.get("images") or [None] * (index + 1))[index]
            if image_id:
                asset_meta(assets, image_id, "image", ["reference", "image"])
                reference, ref_key = {"image": image_id}, ("image", image_id)
            else:
                ref_scene = parse_scene(overlay(base, ref_spec), settings, prefix=("scenes", index), assets=assets)
                reference, ref_key = {"scene": ref_scene}, ("scene", scene_hash(ref_scene))
        except ShadeplayError as exc:
            entries.append({"status": "graded", "passed": False, "attempts": 0, "error": exc.to_dict(),
                            "reason": f"the reference could not be rendered: {exc.message}"})
            continue
        try:
            sub_scene = parse_scene(overlay(base, request["submission"]), settings, prefix=("scenes", index), assets=assets)
        except ShadeplayError as exc:
            entries.append({"status": "graded", "passed": False, "attempts": 0, "error": exc.to_dict(),
                            "reason": exc.message})
            continue
        sub_key = ("scene", scene_hash(sub_scene))
        # The metric and threshold decide the pair's passed and reason: scenes alike but for
        # their rubric's metric are two pairs.
        key = (ref_key, sub_key, metric, threshold)
        pair = pairs.setdefault(key, {"reference": reference, "submission": None if sub_key == ref_key else sub_scene,
                                      "metric": metric, "threshold": threshold, "tolerance": tolerance})
        if include_images:
            pair["images"] = True
        if cache and "scene" in reference and reference["scene"].quality.png_bits == 8:
            cached.add(key)
        if index in crash_scenes:
            # Test hook (SHADEPLAY_TEST_HOOKS only): the render process grading it is killed.
            pair["debug"] = {"crash": True}
        if sleep_s:
            pair.setdefault("debug", {})["sleep_s"] = sleep_s  # test hook: the pair's process sleeps first
        entries.append(key)

    gate = asyncio.Semaphore(concurrency)
    finished = sum(isinstance(e, dict) for e in entries)
    weight = {key: entries.count(key) for key in pairs}  # scenes each pair stands for
    ref_locks: dict[tuple, asyncio.Lock] = {}
    ref_pngs: dict[tuple, bytes | BaseException] = {}

    async def reference_png(key: tuple) -> bytes:
        """The pair's reference PNG from the cache, asked once per grade (pairs sharing a
        reference, e.g. a rubric's two metrics over one scene, wait for the first)."""
        async with ref_locks.setdefault(key[0], asyncio.Lock()):
            if key[0] not in ref_pngs:
                try:
                    ref_pngs[key[0]] = await render.reference_png(pairs[key]["reference"]["scene"])
                except (ShadeplayError, RenderFailed) as exc:
                    ref_pngs[key[0]] = exc
        got = ref_pngs[key[0]]
        if isinstance(got, BaseException):
            raise got
        return got

    async def graded_pair(key: tuple) -> dict:
        pair, png = pairs[key], None
        if key in cached:
            try:
                png = await reference_png(key)
            except ShadeplayError as exc:  # the reference's own failure (its shader does not compile)
                return _reference_failed(exc)
            except RenderFailed as exc:
                return _not_graded(exc)
            pair = dict(pair, reference={"png": png})
        try:
            result = dict(await render.grade_pair(pair))
            attempts = result.pop("attempts", 1)  # the pool's: processes the pair was tried on
            result = {"status": "graded", **result, "attempts": attempts}
        except ShadeplayError as exc:  # the pool's: a timeout (the scene's cost), a full queue
            return {"status": "graded", "passed": False, "attempts": getattr(exc, "attempts", 1),
                    "error": exc.to_dict(), "reason": exc.message}
        except RenderFailed as exc:  # the render process died, on every retry
            return _not_graded(exc)
        if "images" in result:
            # The render process leaves out what it was sent: the cached reference's PNG.
            images = result["images"]
            ref_url = images.get("reference") or png_data_url(png)
            result["images"] = {"submission": images.get("submission") or ref_url, "reference": ref_url}
        return result

    async def gated(key: tuple) -> dict:
        nonlocal finished
        async with gate:  # as many pairs at once as there are render processes
            result = await graded_pair(key)
        finished += weight[key]
        if progress is not None:
            progress(finished)
        return result

    keys = list(pairs)
    graded = dict(zip(keys, await asyncio.gather(*(gated(k) for k in keys))))
    results = [_scored(i, rules[i], e if isinstance(e, dict) else copy.deepcopy(graded[e])) for i, e in enumerate(entries)]
    scored = [r for r in results if r["status"] == "graded"]
    not_graded = len(results) - len(scored)
    if not scored:
        first = results[0]["error"]["message"]
        raise NothingGraded(f"no scene could be graded: the render processes failed on all {len(results)} "
                            f"({first}); this is no verdict on the submission: grade again")
    passed = sum(r["passed"] for r in scored)
    points = round(sum(r["points"] for r in scored), 6)
    max_points = sum(r["max_points"] for r in scored)
    return {
        "metric": request["metric"],
        "threshold": request["threshold"],
        "tolerance": tolerance,
        # Points over the graded scenes' points: a scene the service failed on counts neither
        # way.  Without a rubric (1 point a scene, no partial credit) the fraction passed.
        # Graded scenes all worth 0 points: their mean credit.
        "score": points / max_points if max_points else sum(r["credit"] for r in scored) / len(scored),
        # True: every scene passed; false: a graded scene failed; null: none failed, but
        # some could not be graded.
        "passed": True if passed == len(results) else (False if passed < len(scored) else None),
        "graded": len(scored),
        "not_graded": not_graded,
        "points": points,
        "max_points": max_points,
        # False when the service failed on a scene: this is no grade to record (grade again).
        "gradable": not_graded == 0,
        "scenes": results,
    }
