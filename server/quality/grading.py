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
from collections.abc import Callable
from typing import Any, Protocol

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
