"""POST /v1/grade (sync or async), GET /v1/jobs/{id}, POST /v1/compare."""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

from server.api.body import read_json
from server.api.deps import AssetsDep, JobsDep, RenderDep, SettingsDep
from server.api.models import Comparison, GradeResult, Job, JobQueued
from server.api.openapi import BODY, RENDERS, errors, json_body
from server.api.requests import CompareRequest, GradeRequest
from server.encode import decode_png
from server.errors import ShadeplayError, invalid
from server.quality.grading import check_request, grade, tolerance_of
from server.quality.metrics import compare
from server.scene.parse import parse_scene

router = APIRouter(tags=["grading"])



def renderer_fn(service):
    async def render(scene) -> bytes:
        return (await service.render(scene)).png

    return render


@router.post(
    "/v1/grade",
    operation_id="grade",
    openapi_extra=json_body(GradeRequest),
    response_model=None,
    responses={
        200: {"model": GradeResult, "description": "the grade: per scene its scores, heatmap and pass or fail "
                                                   "(a scene that could not be graded carries its error)"},
        202: {"model": JobQueued, "description": 'with "async": true, the job to poll at GET /v1/jobs/{id}',
              "links": {"getJob": {"operationId": "getJob", "parameters": {"job_id": "$response.body#/job"}}}},
        **errors(*BODY, 503),
    },
)
async def grade_route(request: Request, service: RenderDep, settings: SettingsDep, assets: AssetsDep, jobs: JobsDep):
    req = check_request(await read_json(request, settings.max_body_bytes), settings.max_grade_scenes)
    if req["async"]:
        job_id = await jobs.create("grade", req, len(req["scenes"]))
        return JSONResponse({"job": job_id, "status": "queued", "url": f"/v1/jobs/{job_id}"}, status_code=202)
    return await grade(req, service, settings, assets, concurrency=service.processes)  # pairs graded on the render processes


@router.get("/v1/jobs/{job_id}", operation_id="getJob", response_model=None, responses={200: {"model": Job}, **errors(404)})
async def job(job_id: str, jobs: JobsDep) -> dict:
    found = await jobs.get(job_id)
    if found is None:
        raise ShadeplayError("unknown_job", f"no job {job_id!r}", status=404)
    return found


@router.post("/v1/compare", operation_id="compare", openapi_extra=json_body(CompareRequest), response_model=None,
             responses={200: {"model": Comparison}, **errors(*BODY, *RENDERS)})
async def compare_route(request: Request, service: RenderDep, settings: SettingsDep, assets: AssetsDep) -> dict:
    body = await read_json(request, settings.max_body_bytes)
    if not isinstance(body, dict) or not {"a", "b"} <= set(body) or set(body) - {"a", "b", "tolerance"}:
        raise invalid([], 'a comparison is {"a": scene, "b": scene, "tolerance": levels}')
    tolerance = tolerance_of(body)
    a = parse_scene(body["a"], settings, prefix=("a",), assets=assets)
    b = parse_scene(body["b"], settings, prefix=("b",), assets=assets)
    if (a.width, a.height) != (b.width, b.height):
        raise invalid(["b", "width"], "both scenes need the same width and height")
    pa, pb = await asyncio.gather(service.render(a), service.render(b))
    c = await asyncio.to_thread(compare, decode_png(pa.png), decode_png(pb.png), tolerance)
    return {"scores": c.scores(), "heatmap": c.heatmap_data_url(), "etags": [pa.etag, pb.etag]}
