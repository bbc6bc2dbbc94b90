"""The one project error type.

Anything that can fail because of what a client sent raises :class:`ShadeplayError`
with a stable ``type``, a message a student can act on and, where a field is at
fault, its ``loc`` (a JSON path into the request).  ``server/api/errors.py`` turns
it into the HTTP response in one place; nothing else builds error responses.
"""

from __future__ import annotations

from typing import Any, Sequence


class ShadeplayError(Exception):
    """A failure caused by the request, carrying everything the response needs."""

    def __init__(
        self,
        type: str,
        message: str,
        *,
        status: int = 422,
        loc: Sequence[str | int] | None = None,
        errors: list[dict[str, Any]] | None = None,
        headers: dict[str, str] | None = None,
    ) -> None:
        super().__init__(message)
        self.type = type
        self.message = message
        self.status = status
        self.loc = list(loc) if loc is not None else None
        self.errors = errors
        self.headers = headers or {}

    def to_dict(self) -> dict[str, Any]:
        body: dict[str, Any] = {"type": self.type, "message": self.message}
        if self.loc is not None:
            body["loc"] = self.loc
        if self.errors:
            body["errors"] = self.errors
        return body


def invalid(loc: Sequence[str | int], message: str) -> ShadeplayError:
    """A 422 for the field at ``loc``, its dotted path leading the message ("scene.mesh: ...")."""
    path = ".".join(str(p) for p in loc)
    return ShadeplayError("validation_error", f"{path}: {message}" if path else message, loc=loc)


def is_int(value: Any) -> bool:
    """A JSON integer: Python's int, but not bool (which is an int to Python)."""
    return isinstance(value, int) and not isinstance(value, bool)


class RenderFailed(Exception):
    """A render process died or answered with an internal error (a bug, not input)."""
