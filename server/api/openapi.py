"""What /openapi.json says beyond what FastAPI infers: request bodies (the routes read
their own, to reject NaN with a loc and enforce the byte limit while reading, and parse
them with the models of server/api/requests.py), binary answers, every error status with
the error model, and the scene's schema with this deployment's limits written in.
docs/api.md is the reader's side.
"""

from __future__ import annotations

import copy
from typing import Any, Iterable

from pydantic import BaseModel
from pydantic.json_schema import models_json_schema

from server.api.models import DOCUMENTED, Error
from server.api.requests import FIELD_SCHEMAS, JSON_BODIES, REF, AssetUpload
from server.config import Settings
from server.scene.baked import MAX_BAKE_SIDE
from server.scene.presets import MATERIAL_PRESETS
from server.scene.schema import MAX_MAGNITUDE, Scene

SCENE_REF = {"$ref": REF.format(model="Scene")}
BINARY = {"type": "string", "format": "binary"}


def ref(model: type[BaseModel]) -> dict:
    return {"$ref": REF.format(model=model.__name__)}


def body(schema: dict, media_type: str = "application/json") -> dict:
    """A route's openapi_extra: its request body, for a route that reads the body itself."""
    return {"requestBody": {"required": True, "content": {media_type: {"schema": schema}}}}


def json_body(model: type[BaseModel]) -> dict:
    return body(ref(model))


def form_body(model: type[BaseModel]) -> dict:
    return body(ref(model), "multipart/form-data")


def binary(description: str, *media_types: str, headers: dict | None = None) -> dict:
    """A response whose body is a file (PNG, ZIP, ...): a string of format binary."""
    out: dict[str, Any] = {"description": description, "content": {m: {"schema": BINARY} for m in media_types}}
    if headers:
        out["headers"] = headers
    return out


def header(description: str, required: bool = False) -> dict:
    return {"description": description, "required": required, "schema": {"type": "string"}}


# What each error status means, whichever route answers it (the Error's "type" says which case).
ERRORS = {
    401: "unauthorized: no bearer token where this deployment needs one, or a token it does not know (unknown, "
         "revoked or malformed); WWW-Authenticate says which",
    403: "forbidden: the token's role is too low for this route (insufficient_scope)",
    404: "not found: unknown_asset, unknown_job",
    429: "rate_limited: this identity is past one of its limits (docs/reliability.md, fair share): "
         "SHADEPLAY_MAX_JOBS_PER_IDENTITY async grades queued or running, SHADEPLAY_MAX_QUEUE_PER_IDENTITY "
         "jobs waiting for a render process, or a student's SHADEPLAY_RENDER_SECONDS_PER_MINUTE; "
         "Retry-After says when to try again",
    413: "body_too_large (SHADEPLAY_MAX_BODY_BYTES, SHADEPLAY_MAX_UPLOAD_BYTES) or too_large (an upload's mesh "
         "or image over its limit)",
    422: "the request breaks the contract or a limit: invalid_json, validation_error (with loc and errors), "
         "invalid_upload, invalid_asset, or a shader that does not compile",
    502: "render_failed: a render process died or failed (it has been replaced)",
    503: "not_ready (starting or stopping) or queue_full (every render process busy and the queue full), busy "
         "(every CPU worker busy and its queue full) or worker_lost (a CPU worker died); Retry-After says when to retry",
    507: "insufficient_storage: the service's disk is below its free-space floor (SHADEPLAY_MIN_FREE_MB)",
    504: "request_timeout: no answer within the route's budget (SHADEPLAY_REQUEST_TIMEOUT_S, or "
         "SHADEPLAY_LONG_REQUEST_TIMEOUT_S for batches, grades and sweeps), or render_timeout "
         "(SHADEPLAY_RENDER_TIMEOUT_S)",
}
RETRY_AFTER = {"Retry-After": header("seconds to wait before retrying", required=True)}
WWW_AUTHENTICATE = {"WWW-Authenticate": header('the bearer challenge: Bearer realm="shadeplay", '
                                                'with error="invalid_token" or "insufficient_scope" where one applies',
                                                required=True)}
AUTHENTICATED = (401,)  # a route that needs an identity (server/auth/http.py)
ADMIN = (401, 403)  # a route for admins only
BODY = (413, 422)  # a route that reads a body
RENDERS = (429, 502, 503, 504)  # a route that waits on a render process (429: the caller's fair share)


def errors(*statuses: int) -> dict[int, dict]:
    """The ``responses`` entries of a route's error statuses, each with the error model.
    504 (the route's budget) is every route's, and listed by document() where not here."""
    out: dict[int, dict] = {}
    for status in sorted(set(statuses)):
        out[status] = {"model": Error, "description": ERRORS[status]}
        if status in (429, 503, 507):
            out[status]["headers"] = RETRY_AFTER
        if status in (401, 403):
            out[status]["headers"] = WWW_AUTHENTICATE
    return out


# --- the scene's schema, as this deployment validates it ----------------------------

_BOUNDS = {"ge": "minimum", "le": "maximum", "gt": "exclusiveMinimum", "lt": "exclusiveMaximum"}


def _numbers(node: Any) -> None:
    """Every number in the scene within ±MAX_MAGNITUDE, as the contract's FiniteFloat checks
    (an after-validator, which pydantic cannot put in a schema); bounds that pydantic left
    under their Python names (ge: 0 on a tuple's items) written as JSON Schema's."""
    if isinstance(node, list):
        for item in node:
            _numbers(item)
        return
    if not isinstance(node, dict):
        return
    if node.get("type") in ("number", "integer"):
        for py, js in _BOUNDS.items():
            if py in node:
                node.setdefault(js, node.pop(py))
    if node.get("type") == "number":
        low = max(node.get("minimum", -MAX_MAGNITUDE), node.get("exclusiveMinimum", -MAX_MAGNITUDE))
        high = min(node.get("maximum", MAX_MAGNITUDE), node.get("exclusiveMaximum", MAX_MAGNITUDE))
        if low <= -MAX_MAGNITUDE:
            node["minimum"] = -MAX_MAGNITUDE
        if high >= MAX_MAGNITUDE:
            node["maximum"] = MAX_MAGNITUDE
    for key, value in node.items():
        if key not in ("default", "examples", "const", "enum"):
            _numbers(value)


def _limit(prop: dict, key: str, value: int, default: Any, required: list, name: str) -> None:
    """Bound a property at this deployment's limit; a default beyond it is no default here
    (the field must be given), and the property is then required."""
    prop[key] = min(prop.get(key, value), value)
    if default is not None and default > value:
        prop.pop("default", None)
        if name not in required:
            required.append(name)


def scene_components(settings: Settings) -> dict[str, dict]:
    """The Scene and the models it is made of, as components: the contract's own JSON
    Schema (as GET /v1/schema serves it) with what its validators check and JSON Schema can
    say written in: magnitudes, material presets, and this deployment's limits."""
    schema = Scene.model_json_schema(ref_template=REF)
    components = schema.pop("$defs", {})
    components["Scene"] = schema
    _numbers(components)
    props, required = schema["properties"], schema.setdefault("required", [])
    _limit(props["width"], "maximum", settings.max_width, props["width"].get("default"), required, "width")
    _limit(props["height"], "maximum", settings.max_height, props["height"].get("default"), required, "height")
    for side in ("width", "height"):
        props[side]["description"] = (f"pixels, at most {getattr(settings, 'max_' + side)} "
                                      f"(SHADEPLAY_MAX_{side.upper()}); width × height at most "
                                      f"{settings.max_pixels} (SHADEPLAY_MAX_PIXELS)")
    props["lights"]["maxItems"] = min(props["lights"].get("maxItems", settings.max_lights), settings.max_lights)
    if not required:
        del schema["required"]
    preset = components["Material"]["properties"]["preset"]
    for option in preset.get("anyOf", [preset]):
        if option.get("type") == "string":
            option["enum"] = sorted(MATERIAL_PRESETS)
    return components


def request_components(settings: Settings) -> dict[str, dict]:
    """The request bodies' models (and what they are made of but the scene's), with this
    deployment's limits."""
    _, top = models_json_schema([(m, "validation") for m in (*JSON_BODIES, AssetUpload)], ref_template=REF)
    components = top.get("$defs", {})
    for component in components.values():
        for prop in component.get("properties", {}).values():
            if "$ref" in prop:  # a field parsed by a validator but documented as a model: no title, as a model's field
                prop.pop("title", None)
    for (model, field), schema in FIELD_SCHEMAS.items():
        components[model]["properties"][field] = copy.deepcopy(schema)
    components["BatchRequest"]["properties"]["scenes"]["maxItems"] = settings.max_batch
    components["GradeRequest"]["properties"]["scenes"]["maxItems"] = settings.max_grade_scenes
    bake = components["BakeRequest"]
    _limit(bake["properties"]["size"], "maximum", min(MAX_BAKE_SIDE, settings.max_texture_side),
           bake["properties"]["size"].get("default"), bake.setdefault("required", []), "size")
    return components


def document(spec: dict, settings: Settings) -> dict:
    """FastAPI's document completed: components for the scene, the request bodies and the
    models no route names; the error model on every operation (504 and any other status as
    ``default``); FastAPI's own validation-error schemas, which no route answers, removed."""
    schemas = spec.setdefault("components", {}).setdefault("schemas", {})
    requests = request_components(settings)
    scene = scene_components(settings)
    _, documented = models_json_schema([(m, "validation") for m in DOCUMENTED], ref_template=REF)
    for name, schema in (*documented.get("$defs", {}).items(), *requests.items()):
        if name not in scene:
            schemas[name] = schema
    schemas.update(scene)
    for name in ("HTTPValidationError", "ValidationError"):
        schemas.pop(name, None)
    error = {"description": "an error (any other status: 500 internal_error)",
             "content": {"application/json": {"schema": ref(Error)}}}
    for path in spec.get("paths", {}).values():
        for op in path.values():
            responses = op.setdefault("responses", {})
            fastapi_422 = responses.get("422", {}).get("content", {}).get("application/json", {}).get("schema", {})
            if fastapi_422.get("$ref", "").endswith("/HTTPValidationError"):
                del responses["422"]  # a path parameter's, which a plain string cannot fail
            responses.setdefault("504", dict(copy.deepcopy(error), description=ERRORS[504]))
            responses["default"] = copy.deepcopy(error)
            for answer in responses.values():  # JSON first: a client generator takes the first it knows
                content = answer.get("content", {})
                if "application/json" in content:
                    answer["content"] = dict(sorted(content.items(), key=lambda item: item[0] != "application/json"))
    spec["components"]["schemas"] = dict(sorted(schemas.items()))
    if settings.auth_mode == "off":
        _without_auth(spec)
    return spec


def _without_auth(spec: dict) -> None:
    """With auth off every caller is the local admin: no operation takes a token or answers
    401 or 403, so the document (this deployment's, as its limits are) says none does."""
    spec["components"].pop("securitySchemes", None)
    for path in spec.get("paths", {}).values():
        for op in path.values():
            op.pop("security", None)
            for status in ("401", "403"):
                op["responses"].pop(status, None)


def operation_ids(spec: dict) -> Iterable[str]:
    return (op["operationId"] for path in spec["paths"].values() for op in path.values())
