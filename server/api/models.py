"""The JSON answers of the API as pydantic models: what /openapi.json documents.

Each is its route's ``response_model``; the routes build the bodies themselves and send
them as a JSONResponse, which FastAPI does not re-validate or re-serialise, so the wire
stays exactly what the routes send (docs/api.md says why).  tests/api/test_openapi_models.py
checks real answers against these models and against the document.

A field that a body leaves out when it does not apply (never sends as null) is declared
with :func:`absent`: optional in the schema, and not nullable there.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field
from pydantic.json_schema import SkipJsonSchema

from server.quality.metrics import Metric
from server.quality.requests import absent
from server.scene.schema import Attenuation, Conventions, Scene


class Answer(BaseModel):
    """A body whose every field is listed: an unlisted one is a documentation bug."""

    model_config = ConfigDict(extra="forbid")


class Open(BaseModel):
    """A body that may gain fields from a part of the service that reports them as it finds
    them (the render process's GL description)."""

    model_config = ConfigDict(extra="allow")


Vec3 = list[float]
Pair = Annotated[list[int], Field(min_length=2, max_length=2)]


# --- errors ------------------------------------------------------------------------


class ErrorItem(Answer):
    """One of a scene's validation errors."""

    loc: list[str | int] = Field(description="the JSON path of the field at fault")
    message: str
    type: str = Field(description="pydantic's error type, e.g. greater_than_equal")


class ShaderErrorItem(Answer):
    """One of a student shader's compile, link or interface errors (docs/shader-interface.md)."""

    stage: str | None = Field(description="vertex, fragment or link")
    line: int | None = Field(description="the line in the student's source")
    column: int | None
    message: str
    name: str | None | SkipJsonSchema[None] = absent("the identifier at fault")
    suggestion: str | None | SkipJsonSchema[None] = absent("e.g. did you mean `u_light_position`?")
    loc: list[str | int] | SkipJsonSchema[None] = absent("the JSON path of the scene field at fault")
    fix: dict[str, object] | SkipJsonSchema[None] = absent(
        "where the service knows one: fields to merge into the request's `shader` that supply the name, "
        'e.g. {"dialect": "learnopengl"}; sending the shader with them merged in is the suggestion applied')


class ErrorDetail(Answer):
    """An error as it is embedded in another answer (a graded scene, a job, a batch's
    manifest): the error shape without the request id."""

    type: str = Field(description="stable and machine-readable: validation_error, invalid_json, body_too_large, "
                                  "not_ready, queue_full, render_timeout, render_failed, unknown_asset, ...")
    message: str = Field(description="for a person: what is wrong and how to fix it")
    loc: list[str | int] | SkipJsonSchema[None] = absent("the JSON path of the field at fault, where one is")
    errors: list[ErrorItem | ShaderErrorItem] | SkipJsonSchema[None] = absent("every problem, where there are several")


class Error(ErrorDetail):
    """Every error answer of every route, whatever its status (server/api/errors.py)."""

    request_id: str | None = Field(description="the X-Request-Id of the request (sent or made up), to find it in the log")


# --- health ------------------------------------------------------------------------


class Liveness(Answer):
    status: Literal["alive"]
    render_processes: int = Field(description="render processes alive now (0 while starting)")
    jobs: str = Field(description="the job backend: sqlite, or redis")


class GlInfo(Open):
    """What GL a render process got (its fields are the render process's)."""

    renderer: str | None
    version: str | None
    vendor: str | None
    max_samples: int
    resources: dict[str, int] = Field(description="GL objects held, by kind")
    rss_bytes: int | None = Field(description="the render process's resident memory")


class ShareOf(Answer):
    """One identity's place in the render processes' fair share (server/worker/fair_share.py)."""

    waiting: int = Field(description="its jobs waiting for a render process")
    running: int = Field(description="its jobs on a render process now")
    used_s: float = Field(description="render processes' seconds its jobs took in the last minute")


class Health(Answer):
    status: Literal["ok"]
    workers: int
    worker_pids: list[int]
    restarts: int
    gl: GlInfo
    fair_share: dict[str, ShareOf] = Field(
        default_factory=dict, description="per identity with work now or in the last minute (by its name)")


class Readiness(Answer):
    status: Literal["ready"]
    rendered: int = Field(description="renders done since start, warm-up renders included")


# --- meta --------------------------------------------------------------------------


class ServerDefaults(Answer):
    """What the server owns that a form fills in for a student: the models with physical
    units, their default attenuation (1/d²) and the conventions' defaults."""

    physical_models: list[str] = Field(description="lighting models whose point and spot lights fall off as 1/d²")
    physical_default_attenuation: Attenuation = Field(description="their attenuation when a light gives none")
    conventions: Conventions = Field(description="the conventions a scene gets when it gives none")


class SceneSchema(BaseModel):
    """The scene contract as JSON Schema (draft 2020-12), exactly as the service validates it,
    with the server's defaults under "x-shadeplay" (a JSON Schema extension keyword)."""

    model_config = ConfigDict(extra="allow")

    x_shadeplay: ServerDefaults = Field(alias="x-shadeplay")


class MaterialPreset(Answer):
    name: str
    ambient: Vec3
    diffuse: Vec3
    specular: Vec3
    shininess: float
    source: str = Field(description="where the numbers come from")


class Materials(Answer):
    materials: list[MaterialPreset]


class ShaderSources(Answer):
    """Per stage, the file behind each GLSL source-string number (compile errors read "N:LINE")."""

    vertex: list[str]
    fragment: list[str]


class ShaderProgram(Answer):
    key: dict[str, str | int | bool | None] = Field(description="the program's feature key: what the scene's "
                                                                 "program is compiled for")
    vertex: str = Field(description="the vertex stage's GLSL, as compiled")
    fragment: str = Field(description="the fragment stage's GLSL, as compiled")
    sources: ShaderSources


# --- assets ------------------------------------------------------------------------


class NormalStats(Answer):
    given: bool = Field(description="the file had vertex normals")
    renormalised: int
    recomputed: int
    defaulted: int


class Asset(Answer):
    """An asset's metadata: the fields of its kind, and for an upload what ingest repaired."""

    id: str = Field(description='"sha256:<64 hex>" (content-addressed) or "builtin:<name>"')
    kind: Literal["mesh", "image", "cubemap"]
    builtin: bool | SkipJsonSchema[None] = absent("true for a built-in asset (left out for uploads)")
    name: str | SkipJsonSchema[None] = absent("an upload: the file name the caller uploaded it under (a cubemap's +x "
                                              "face's), or the one it was shared under; left out where none was given")
    bytes: int | SkipJsonSchema[None] = absent("the stored size (uploads)")
    width: int | SkipJsonSchema[None] = absent("image")
    height: int | SkipJsonSchema[None] = absent("image")
    face_size: int | SkipJsonSchema[None] = absent("cubemap: each face's side")
    vertices: int | SkipJsonSchema[None] = absent("mesh")
    faces: int | SkipJsonSchema[None] = absent("mesh: triangles")
    has_uvs: bool | SkipJsonSchema[None] = absent("mesh")
    bounds: Annotated[list[Vec3], Field(min_length=2, max_length=2)] | SkipJsonSchema[None] = absent(
        "mesh upload: [min, max] corners")
    degenerate_faces: int | SkipJsonSchema[None] = absent("mesh upload")
    normals: NormalStats | SkipJsonSchema[None] = absent("mesh upload: what happened to its normals")
    subnormals_flushed: int | SkipJsonSchema[None] = absent("mesh upload")
    uvs_dropped: int | SkipJsonSchema[None] = absent("mesh upload: UVs that were not finite or too large")


class AssetList(Answer):
    builtin: list[Asset]
    uploaded: list[str] = Field(description="the ids of the uploaded assets")


class BakeResult(Answer):
    asset: Asset = Field(description="the stored map (an image asset)")
    scene: Scene = Field(description="the scene that shows the map: unlit, the map as its diffuse map")
    coverage: float = Field(description="the share of the map's texels that some triangle covers")
    uv_area: float = Field(description="the mesh's UV area, as a share of the unit square")
    timings_ms: dict[str, float]


# --- grading -----------------------------------------------------------------------


class Scores(Answer):
    """Every metric of one comparison (docs/autograding.md)."""

    flip: float = Field(description="mean ꟻLIP, 0 (same) to 1")
    psnr: float = Field(description="dB, 100 for identical images")
    max_abs: int = Field(description="the largest difference in 8-bit levels")
    over_tolerance_pct: float = Field(description="% of pixels differing by more than the tolerance")
    ssim: float
    worst_pixel: Pair = Field(description="[row, column] of the largest difference")


class GradeImages(Answer):
    """A graded scene's two renders (with "include_images": true)."""

    submission: str = Field(description="the submission's render, a data:image/png;base64 URL (8 bits)")
    reference: str = Field(description="the reference's render (or uploaded image), a data:image/png;base64 URL; "
                                       "for a submission equal to its reference, the same image")


class GradedScene(Answer):
    """One scene's grade: its scores and heatmap, or the error that stopped it; or, when the
    service failed on it (its render process died on every retry), no grade at all."""

    index: int
    name: str = Field(description="its rubric entry's name, or \"scene <index>\" without a rubric")
    status: Literal["graded", "infrastructure_error"] = Field(
        description="graded (passed or failed, the scene's own error included), or infrastructure_error: "
                    "the service failed on it, which is no verdict on the scene (grade again)")
    passed: bool | None = Field(description="null when the scene was not graded (infrastructure_error)")
    attempts: int = Field(description="render processes its pair was tried on: 0 when the scene was refused before "
                                      "rendering, more than 1 when one died and it was retried on a fresh one")
    reason: str | None = Field(description="why it failed or was not graded (null when it passed)")
    flip: float | SkipJsonSchema[None] = absent()
    psnr: float | SkipJsonSchema[None] = absent()
    max_abs: int | SkipJsonSchema[None] = absent()
    over_tolerance_pct: float | SkipJsonSchema[None] = absent()
    ssim: float | SkipJsonSchema[None] = absent()
    worst_pixel: Pair | SkipJsonSchema[None] = absent("[row, column] of the largest difference")
    heatmap: str | SkipJsonSchema[None] = absent("the ꟻLIP error map, a data:image/png;base64 URL")
    error: ErrorDetail | SkipJsonSchema[None] = absent("what stopped this scene (the others are still graded)")
    images: GradeImages | SkipJsonSchema[None] = absent(
        'with "include_images": true, where both images exist (not for a scene whose reference or submission '
        "could not be rendered, nor one not graded)")
    metric: Metric = Field(description="the metric that decided this scene: its rubric entry's, else the request's")
    threshold: float = Field(description="this scene's threshold: full credit at or past it")
    max_points: float = Field(description="the scene's points: its rubric entry's, 1 without a rubric")
    credit: float | None = Field(
        description="0 to 1: 1 when it passed; with the rubric's zero_credit, linear from 1 at the threshold to 0 at "
                    "zero_credit, (zero_credit − value) / (zero_credit − threshold) clipped; else 0 when it failed. "
                    "Null when not graded (infrastructure_error)")
    points: float | None = Field(description="points earned: max_points × credit, rounded to 6 decimals; 0 for a "
                                             "scene whose error stopped it; null when not graded")


class GradeResult(Answer):
    metric: Metric = Field(description="the request's metric (each scene says its own)")
    threshold: float = Field(description="the request's threshold (each scene says its own)")
    tolerance: int
    score: float = Field(description="points / max_points, 0 to 1, over the graded scenes (a scene the service "
                                     "failed on counts neither way); without a rubric, the share of the graded "
                                     "scenes that passed.  When every graded scene is worth 0 points, their mean credit")
    passed: bool | None = Field(description="true: every scene passed; false: a graded scene failed; null: none "
                                            "failed but some could not be graded")
    graded: int = Field(description="scenes graded (status graded)")
    not_graded: int = Field(description="scenes the service failed on (status infrastructure_error)")
    points: float = Field(description="points earned over the graded scenes (without a rubric: scenes passed)")
    max_points: float = Field(description="the graded scenes' points together (without a rubric: scenes graded); "
                                          "a scene not graded is left out, never counted as 0")
    gradable: bool = Field(description="false when a scene could not be graded (infrastructure_error): this is no "
                                       "grade to record, but the service's failure; grade again")
    scenes: list[GradedScene]


class JobQueued(Answer):
    job: str = Field(description="the job's id")
    status: Literal["queued"]
    url: str = Field(description="where to poll it: /v1/jobs/{id}")


class Job(Answer):
    id: str
    kind: str = Field(description="grade")
    status: Literal["queued", "running", "done", "failed"]
    done: int = Field(description="scenes graded so far")
    total: int | None
    attempts: int
    result: GradeResult | SkipJsonSchema[None] = absent("once done: the grade, as POST /v1/grade answers it")
    error: ErrorDetail | SkipJsonSchema[None] = absent("once failed")


class Comparison(Answer):
    scores: Scores
    heatmap: str = Field(description="the ꟻLIP error map, a data:image/png;base64 URL")
    etags: list[str] = Field(description="the two renders' ETags", min_length=2, max_length=2)


# --- render ------------------------------------------------------------------------


class BatchEntry(Answer):
    index: int
    status: int = Field(description="200, or the status the scene alone would have got; 503 infrastructure_error "
                                    "when its render process died on every try (send it again)")
    attempts: int = Field(description="render tries: 0 when the scene was not rendered (invalid, or past the "
                                      "output limit), more than 1 when a render process died and it was retried")
    file: str | SkipJsonSchema[None] = absent("its PNG in the ZIP, NNN.png")
    etag: str | SkipJsonSchema[None] = absent()
    error: ErrorDetail | SkipJsonSchema[None] = absent()


class BatchManifest(Answer):
    """manifest.json, the last member of the ZIP that POST /v1/render/batch streams."""

    count: int
    ok: int
    failed: int = Field(description="scenes that failed because of the scene (its status 4xx or 504)")
    infrastructure_errors: int = Field(description="scenes not rendered because of the service (status 503): not the scene's failure")
    results: list[BatchEntry]


# --- quality -----------------------------------------------------------------------


class TradeoffPoint(Answer):
    settings: dict[str, bool | int | str] = Field(description="knob -> the value of this point (msaa may be a bool, as in the scene)")
    scene: Scene = Field(description="the scene as rendered at this point")
    bake_ms: float | SkipJsonSchema[None] = absent("with the bake knob: the bake's time")
    time_ms: float = Field(description="median over the repeats")
    times_ms: list[float]
    rmse: float
    max_abs: float
    flip: float
    pixels_per_triangle: float
    pareto: bool = Field(description="no other point is both faster and closer")


class TradeoffReference(Answer):
    kind: str
    samples_per_pixel: int
    seconds: float


class TradeoffResult(Answer):
    units: dict[str, str]
    reference: TradeoffReference
    repeats: int
    renderer: str | None
    points: list[TradeoffPoint]
    frontier: list[int] = Field(description="indices of the Pareto points, fastest first")


# Every model above, for the document (server/api/openapi.py registers the ones no route
# names, such as the batch manifest).
DOCUMENTED = (BatchManifest,)
