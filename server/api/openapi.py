"""OpenAPI request bodies for routes that read their body themselves (to reject NaN with
a loc, enforce the byte limit while reading, and apply the configured limits)."""

from __future__ import annotations

SCENE_REF = {"$ref": "#/components/schemas/Scene"}


def body(schema: dict, media_type: str = "application/json") -> dict:
    return {"requestBody": {"required": True, "content": {media_type: {"schema": schema}}}}


def object_of(properties: dict, required: list[str]) -> dict:
    return {"type": "object", "required": required, "additionalProperties": False, "properties": properties}
