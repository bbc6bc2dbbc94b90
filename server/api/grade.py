"""POST /v1/grade (sync or async), GET and DELETE /v1/jobs/{id}, POST /v1/compare."""

from __future__ import annotations

import json

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse, Response

from server.admission import SAFETY, admit_grade, pair_cost, refuse, speed_of
from server.api.body import read_json
from server.api.deps import AssetsDep, BudgetDep, IdentityDep, JobsDep, RenderDep, SettingsDep
from server.api.models import Comparison, GradeResult, Job, JobQueued
from server.api.openapi import BODY, RENDERS, errors, json_body
from server.api.requests import CompareRequest, GradeRequest, parse
from server.errors import ShadeplayError
from server.jobs import job_limit, visible
from server.quality.grading import grade

router = APIRouter(tags=["grading"])

SCORES = ("flip", "psnr", "max_abs", "over_tolerance_pct", "ssim", "worst_pixel")


def crash_hook(request: Request, settings) -> dict | None:
    """Test hooks of a grade, honoured only with SHADEPLAY_TEST_HOOKS: X-Shadeplay-Test-Crash-Scenes:
    0,2 kills the render process that grades those scenes' pairs (tests of "a crash is never
    a grade"); X-Shadeplay-Test-Sleep-S makes each pair's render process sleep that long first
    (a grade that is surely still running when a test acts on it)."""
    if not settings.test_hooks:
        return None
    debug = {}
    raw = request.headers.get("x-shadeplay-test-crash-scenes")
    if raw is not None:
        try:
            debug["crash_scenes"] = sorted({int(p) for p in raw.split(",") if p.strip()})
        except ValueError:
            raise ShadeplayError("validation_error", "X-Shadeplay-Test-Crash-Scenes is a list of scene indices: 0,2") from None
    raw = request.headers.get("x-shadeplay-test-sleep-s")
    if raw is not None:
        try:
            debug["sleep_s"] = float(raw)
        except ValueError:
            raise ShadeplayError("validation_error", "X-Shadeplay-Test-Sleep-S is not a number") from None
        if not 0.0 <= debug["sleep_s"] <= 60.0:  # NaN fails too
            raise ShadeplayError("validation_error", "X-Shadeplay-Test-Sleep-S is 0 to 60 seconds")
    return debug or None


@router.post(
    "/v1/grade",
    operation_id="grade",
    openapi_extra=json_body(GradeRequest),
    response_model=GradeResult,
    responses={
        200: {"description": "the grade: per scene its scores, heatmap, pass or fail and points (and its renders "
                             "with include_images); a scene that could not be graded carries its error"},
        202: {"model": JobQueued, "description": 'with "async": true, the job to poll at GET /v1/jobs/{id}',
              "links": {"getJob": {"operationId": "getJob", "parameters": {"job_id": "$response.body#/job"}}}},
        **errors(*BODY, *RENDERS, 429, 507),  # 502: no scene could be graded; 429: too many jobs; 507: no room
    },
)
async def grade_route(request: Request, service: RenderDep, settings: SettingsDep, assets: AssetsDep,
                      jobs: JobsDep, identity: BudgetDep) -> JSONResponse:
    req = parse(GradeRequest, await read_json(request, settings.max_body_bytes), settings).request()
    admit_grade(req, settings, speed_of(request), assets)  # admission by cost, before anything is queued
    debug = crash_hook(request, settings)
    if debug:
        req["debug"] = debug
    if req["async"]:
        assets.require_named(req)  # run later on every asset: checked against the caller's now
        job_id = await jobs.create("grade", req, len(req["scenes"]), identity.name, job_limit(settings, identity))
        return JSONResponse({"job": job_id, "status": "queued", "url": f"/v1/jobs/{job_id}"}, status_code=202)
    # Pairs graded on the render processes.
    return JSONResponse(await grade(req, service, settings, assets, concurrency=service.processes))


def _json_safe(job: dict) -> dict:
    """A stored job as JSON can carry it.  A result holding a non-finite number (stored before
    such thresholds were refused) made every GET of the job a 500: it reads as failed."""
    try:
        json.dumps(job, allow_nan=False)
        return job
    except ValueError:
        safe = {k: job[k] for k in ("id", "kind", "done", "total", "attempts") if k in job}
        return dict(safe, status="failed", error={
            "type": "invalid_job", "message": "this job's stored result holds a number JSON cannot carry (a "
                                              "non-finite threshold, refused since): send the grade again"})


async def _own_job(job_id: str, jobs, identity) -> dict:
    """The job, if ``identity`` may see it; another's is the same 404 as an unknown id."""
    found = await jobs.get(job_id)
    if found is None or not visible(found, identity):
        raise ShadeplayError("unknown_job", f"no job {job_id!r}", status=404)
    return found


@router.get("/v1/jobs/{job_id}", operation_id="getJob", response_model=Job, responses=errors(404))
async def job(job_id: str, jobs: JobsDep, identity: IdentityDep) -> JSONResponse:
    found = await _own_job(job_id, jobs, identity)
    found.pop("identity", None)  # whose it is: the caller, or an admin is asking
    return JSONResponse(_json_safe(found))


@router.delete("/v1/jobs/{job_id}", operation_id="deleteJob", status_code=204, response_class=Response,
               responses=errors(404))
async def delete_job(job_id: str, jobs: JobsDep, identity: IdentityDep) -> Response:
    """The job's request, result and heatmaps deleted now: queued, it never runs; running,
    its result is discarded.  Its creator's or an admin's."""
    await _own_job(job_id, jobs, identity)
    if not await jobs.delete(job_id):  # gone meanwhile (its TTL, or another DELETE)
        raise ShadeplayError("unknown_job", f"no job {job_id!r}", status=404)
    return Response(status_code=204)


@router.post("/v1/compare", operation_id="compare", openapi_extra=json_body(CompareRequest), response_model=Comparison,
             responses=errors(*BODY, *RENDERS))
async def compare_route(request: Request, service: RenderDep, settings: SettingsDep, assets: AssetsDep,
                        _: BudgetDep) -> JSONResponse:
    body = parse(CompareRequest, await read_json(request, settings.max_body_bytes), settings, assets)
    a, b = body.a, body.b
    # A graded pair (a the reference, as compare(a, b) always took it): both rendered and
    # compared on one render process, so the web process holds only the answer, never the
    # images or the metrics (FLIP at 4096² held the GIL for 20 s and the web process at 4 GB).
    same = service.etag(a) == service.etag(b)
    # Admission by cost, as a grade's pair: within one render timeout, or refused up front.
    speed = speed_of(request)
    cost = pair_cost(a, None if same else b, assets, speed.max_samples)
    if cost.ms * speed.factor > SAFETY * settings.render_timeout_s * 1e3:
        raise refuse(cost, speed, settings.render_timeout_s, "SHADEPLAY_RENDER_TIMEOUT_S",
                     "comparing these scenes (both rendered and compared on one render process)", ("a",))
    pair = {"reference": {"scene": a}, "submission": None if same else b,
            "metric": "flip", "threshold": 0.0, "tolerance": body.tolerance}
    out = await service.grade_pair(pair)
    if "error" in out:
        e = out["error"]
        raise ShadeplayError(e["type"], e["message"], loc=e.get("loc"), errors=e.get("errors"))
    return JSONResponse({"scores": {k: out[k] for k in SCORES}, "heatmap": out["heatmap"],
                         "etags": [service.etag(a), service.etag(b)]})
