"""The one project error type.

Anything that can fail because of what a client sent raises :class:`ShadeplayError`
with a stable ``type``, a message a student can act on and, where a field is at
fault, its ``loc`` (a JSON path into the request).  ``server/api/errors.py`` turns
it into the HTTP response in one place; nothing else builds error responses.
"""

from __future__ import annotations

import re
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


# What a message for a person must not contain: addresses, object reprs, exception class
# names, tracebacks, a method's "self", or a tuple/list/dict repr.
INTERNALS = re.compile(r"0x[0-9a-f]{6,}|<[^>]*object at|\b[A-Z][a-zA-Z]+(Error|Exception)\b|Traceback|\bself\b|[(\[{]'")


def public_message(message: str, fallback: str) -> str:
    """``message`` when it reads as a sentence for a person, else ``fallback``."""
    return fallback if INTERNALS.search(message) else message


class RenderFailed(Exception):
    """A render process died or answered with an internal error (a bug, not input): the
    service's failure, never a verdict on a scene.

    ``attempts`` (int): the render processes the job was tried on before this was raised,
    1 plus the crash retries spent (``SHADEPLAY_CRASH_RETRIES``, server/worker/pool.py).
    Helpers that report one outcome per scene (grading, batch) turn a RenderFailed into an
    ``infrastructure_error`` entry with no score, carrying this count.
    """

    def __init__(self, message: str, attempts: int = 1) -> None:
        super().__init__(message)
        self.attempts = attempts
