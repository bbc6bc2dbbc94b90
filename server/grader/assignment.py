"""The assignment file: what an instructor writes once, and every grader reads.

A TOML file (or JSON with the same keys) (docs/autograding.md; its JSON Schema is docs/schemas/assignment.schema.json,
``python -m server grade --schema``) that names the reference (built-in scene fields, or the
instructor's own shader beside the file), the files a submission must hold and the
names they use (the dialect), the scenes with their points, visibility, metric, threshold
and partial-credit band, and the time one submission's grade may take.

:meth:`Assignment.grade_request` turns it and one submission's files into the body of
``POST /v1/grade``: what the command line, the Gradescope and the PrairieLearn graders send.
Nothing here imports GL or the web app: a grader container without them can read it.
"""

from __future__ import annotations

import copy
import json
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic.json_schema import SkipJsonSchema

from server.errors import ShadeplayError
from server.quality.grading import DEFAULT_THRESHOLDS, MAX_SCENES, overlay
from server.quality.metrics import Metric, passes
from server.scene.schema import DEFAULT_DIALECT, DIALECTS, Scene

# Gradescope's visibilities (its results.json); PrairieLearn shows every test, so a hidden
# scene there is graded but listed without its images or reason (server/grader/prairielearn.py).
Visibility = Literal["visible", "hidden", "after_due_date", "after_published"]
MAX_BUDGET_S = 3600.0
MAX_SOURCE_BYTES = 256 * 1024  # a student's shader file; the service's own limit is per source too
FileName = Annotated[str, Field(min_length=1, max_length=200, pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SubmissionFiles(Strict):
    """What a submission holds: its fragment shader (and vertex shader) by file name."""

    fragment: FileName | SkipJsonSchema[None] = Field(None, description="the student's fragment shader's file name")
    vertex: FileName | SkipJsonSchema[None] = Field(None, description="the student's vertex shader's file name")
    dialect: Literal[DIALECTS] = Field(DEFAULT_DIALECT, description="whose names the student's shaders use")
    scene: dict[str, Any] = Field(default_factory=dict,
                                  description="scene fields laid over every scene for the submission only "
                                              '(e.g. {space = "world"})')

    @model_validator(mode="after")
    def _one_stage(self) -> SubmissionFiles:
        if self.fragment is None and self.vertex is None:
            raise ValueError("name the submission's fragment or vertex shader file (or both)")
        return self


class Reference(Strict):
    """The expected answer: built-in scene fields ({lighting = "blinn_phong"}), or the
    instructor's shader, its files relative to the assignment file."""

    scene: dict[str, Any] = Field(default_factory=dict, description="scene fields laid over every scene "
                                                                    'for the reference, e.g. {lighting = "blinn_phong"}')
    fragment: str | SkipJsonSchema[None] = Field(None, description="the reference fragment shader, a path relative to this file")
    vertex: str | SkipJsonSchema[None] = Field(None, description="the reference vertex shader, a path relative to this file")
    dialect: Literal[DIALECTS] = DEFAULT_DIALECT


class GradedScene(Strict):
    """One scene: how much it is worth, who sees it, and what passes."""

    name: str = Field(min_length=1, max_length=200)
    points: float = Field(1.0, ge=0, le=1e6, allow_inf_nan=False)
    visibility: Visibility = "visible"
    metric: Metric | SkipJsonSchema[None] = Field(None, description="default: the assignment's metric")
    threshold: float | SkipJsonSchema[None] = Field(None, allow_inf_nan=False,
                                    description="full credit at or past this; default: the metric's default")
    zero_credit: float | SkipJsonSchema[None] = Field(None, allow_inf_nan=False,
                                      description="no credit from here on; between it and threshold, linear partial credit")
    scene: dict[str, Any] = Field(default_factory=dict, description="the scene's fields (docs/scene.md)")


class Assignment(Strict):
    title: str = Field(min_length=1, max_length=200)
    time_budget_s: float = Field(300.0, gt=0, le=MAX_BUDGET_S, allow_inf_nan=False,
                                 description="the most one submission's grade may take, all its scenes together")
    metric: Metric = "flip"
    tolerance: int = Field(2, ge=0, le=255, description="per-pixel difference counted in over_tolerance_pct")
    submission: SubmissionFiles
    reference: Reference = Field(default_factory=Reference)
    scenes: list[GradedScene] = Field(min_length=1, max_length=MAX_SCENES)
    # Where the file was read from: reference shaders are relative to it.
    base: Path = Field(Path("."), exclude=True)

    @field_validator("scenes")
    @classmethod
    def _names_unique(cls, scenes: list[GradedScene]) -> list[GradedScene]:
        seen = set()
        for s in scenes:
            if s.name in seen:
                raise ValueError(f"two scenes are named {s.name!r}: a scene's name is its test's name")
            seen.add(s.name)
        return scenes

    @model_validator(mode="after")
    def _bands(self) -> Assignment:
        for i, s in enumerate(self.scenes):
            metric, threshold = self.scene_metric(s)
            if s.zero_credit is not None and passes(metric, s.zero_credit, threshold):
                side = "above" if metric in ("flip", "max_abs") else "below"
                raise ValueError(f"scenes[{i}] ({s.name!r}): zero_credit {s.zero_credit:g} must be {side} its "
                                 f"{metric} threshold {threshold:g} (full credit there, none from zero_credit on)")
        return self

    def scene_metric(self, s: GradedScene) -> tuple[str, float]:
        metric = s.metric or self.metric
        return metric, float(DEFAULT_THRESHOLDS[metric] if s.threshold is None else s.threshold)

    @property
    def max_points(self) -> float:
        return sum(s.points for s in self.scenes)

    def reference_fields(self) -> dict:
        """The reference as /v1/grade's ``reference``: scene fields, with the shader's sources read."""
        ref = copy.deepcopy(self.reference.scene)
        if self.reference.fragment or self.reference.vertex:
            shader = {"dialect": self.reference.dialect}
            for stage in ("fragment", "vertex"):
                name = getattr(self.reference, stage)
                if name:
                    shader[stage] = _read(self.base / name, ["reference", stage])
            ref = overlay(ref, {"shader": shader})
        return ref

    def grade_request(self, sources: dict[str, str], include_images: bool = True) -> dict:
        """``POST /v1/grade``'s body for one submission: ``sources`` its shaders by stage."""
        shader = {"dialect": self.submission.dialect, **sources}
        rubric = []
        for s in self.scenes:
            metric, threshold = self.scene_metric(s)
            entry = {"name": s.name, "points": s.points, "metric": metric, "threshold": threshold}
            if s.zero_credit is not None:
                entry["zero_credit"] = s.zero_credit
            rubric.append(entry)
        return {"submission": overlay(self.submission.scene, {"shader": shader}), "reference": self.reference_fields(),
                "scenes": [copy.deepcopy(s.scene) for s in self.scenes], "rubric": rubric, "metric": self.metric,
                "tolerance": self.tolerance, "include_images": include_images}

    def check_scenes(self) -> None:
        """Every scene, as the reference and as the submission sees it, is a scene of the
        contract (field names and types; limits and assets are the service's to check)."""
        ref = self.reference_fields()
        placeholder = {"shader": {"dialect": self.submission.dialect,
                                  **{st: "void main() {}" for st in ("fragment", "vertex") if getattr(self.submission, st)}}}
        for i, s in enumerate(self.scenes):
            for side, top in (("reference", ref), ("submission", overlay(self.submission.scene, placeholder))):
                try:
                    Scene.model_validate(overlay(s.scene, top))
                except ValidationError as exc:
                    first = exc.errors()[0]
                    where = ".".join(str(p) for p in first["loc"])
                    raise ShadeplayError("invalid_assignment", f"scenes[{i}] ({s.name!r}) as the {side} sees it: "
                                         f"{where}: {first['msg']}", loc=["scenes", i, "scene", *first["loc"]]) from None


def _read(path: Path, loc: list) -> str:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ShadeplayError("invalid_assignment", f"{'.'.join(loc)} = {path}: {exc.strerror}", loc=loc) from None
    if len(data) > MAX_SOURCE_BYTES:
        raise ShadeplayError("invalid_assignment", f"{'.'.join(loc)} = {path} is {len(data)} bytes, "
                             f"over {MAX_SOURCE_BYTES}", loc=loc)
    return data.decode("utf-8", errors="replace")


def load(path: str | Path) -> Assignment:
    """The assignment file, checked: a ShadeplayError ``invalid_assignment`` names the key."""
    path = Path(path)
    # TOML is what instructors write; JSON (the same keys) is what programs that make
    # assignments write.
    as_json = path.suffix.lower() == ".json"
    try:
        text = path.read_text(encoding="utf-8")
        raw = json.loads(text) if as_json else tomllib.loads(text)
    except OSError as exc:
        raise ShadeplayError("invalid_assignment", f"{path}: {exc.strerror}") from None
    except (tomllib.TOMLDecodeError, ValueError) as exc:
        raise ShadeplayError("invalid_assignment", f"{path} is not {'JSON' if as_json else 'TOML'}: {exc}") from None
    if not isinstance(raw, dict):
        raise ShadeplayError("invalid_assignment", f"{path}: an assignment is a table of keys")
    raw.pop("$schema", None)  # an editor's pointer to the schema
    try:
        assignment = Assignment.model_validate({**raw, "base": path.resolve().parent})
    except ValidationError as exc:
        first = exc.errors()[0]
        msg = first["msg"].removeprefix("Value error, ")
        where = ".".join(str(p) for p in first["loc"])
        raise ShadeplayError("invalid_assignment", f"{path}: {where + ': ' if where else ''}{msg}",
                             loc=list(first["loc"])) from None
    assignment.check_scenes()
    assignment.reference_fields()  # the reference's files exist and are readable
    return assignment


def json_schema() -> dict:
    """The published schema of the assignment file (docs/schemas/assignment.schema.json)."""
    def drop_null_defaults(node: Any) -> Any:  # TOML has no null: a key left out is the default
        if isinstance(node, dict):
            return {k: drop_null_defaults(v) for k, v in node.items() if not (k == "default" and v is None)}
        return [drop_null_defaults(v) for v in node] if isinstance(node, list) else node

    schema = drop_null_defaults(Assignment.model_json_schema(mode="validation"))
    schema["properties"].pop("base", None)
    schema["properties"]["$schema"] = {"type": "string", "description": "this schema's path or URL, for editors"}
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "$id": "https://shadeplay.invalid/schemas/assignment.schema.json",
            "description": "A shadeplay assignment file (TOML): docs/autograding.md", **schema}


def schema_text() -> str:
    return json.dumps(json_schema(), indent=2, sort_keys=True) + "\n"
