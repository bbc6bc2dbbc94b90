"""Every request's context, outermost of the service's middlewares: its id (the client's
X-Request-Id, or one made up), set on ``request_id_var`` for the logs and sent back; the
request counter by route template; the access log line with who asked.

A plain ASGI middleware rather than ``@app.middleware("http")``: Starlette's
BaseHTTPMiddleware runs the app in a task group of its own and passes every message through
a memory stream, which cost a /livez as much as the rest of the request did
(docs/benchmarks.md, "The HTTP stack").  The line is logged when the response's last bytes
are handed to the server, so a 504 from Deadline is logged at the budget even though the
abandoned handler goes on.
"""

from __future__ import annotations

import logging
import time
import uuid

from server.logs import request_id_var
from server.metrics import Metrics

access_log = logging.getLogger("shadeplay.access")
MAX_REQUEST_ID = 128  # characters of a client's X-Request-Id kept


class RequestContext:
    def __init__(self, app, metrics: Metrics) -> None:
        self.app, self.metrics = app, metrics
        # The counter's child per (method, route, status): prometheus_client's labels() takes
        # a lock and checks its arguments on every call.
        self._counters: dict[tuple[str, str, str], object] = {}

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        rid = ""
        for name, value in scope["headers"]:
            if name == b"x-request-id":
                rid = value[:MAX_REQUEST_ID].decode("latin-1")
                break
        rid = rid or uuid.uuid4().hex
        raw_rid = rid.encode("latin-1")
        # request.state.request_id for the error answers (server/api/errors.py).
        scope.setdefault("state", {})["request_id"] = rid
        t0 = time.perf_counter()
        status = 0

        async def send_with_id(message) -> None:
            nonlocal status
            kind = message["type"]
            if kind == "http.response.start":
                status = message["status"]
                message["headers"] = [*(h for h in message.get("headers", ()) if h[0].lower() != b"x-request-id"),
                                      (b"x-request-id", raw_rid)]
                await send(message)
            elif kind == "http.response.pathsend" or (kind == "http.response.body" and not message.get("more_body")):
                try:
                    await send(message)
                finally:
                    self._log(scope, status, t0, rid)
            else:
                await send(message)

        token = request_id_var.set(rid)
        try:
            await self.app(scope, receive, send_with_id)
        finally:
            request_id_var.reset(token)

    def _log(self, scope, status: int, t0: float, rid: str) -> None:
        # The route template, not the path, keeps the label set small.
        route = scope.get("route")
        key = (scope["method"], getattr(route, "path", None) or "unmatched", str(status))
        counter = self._counters.get(key)
        if counter is None:
            counter = self._counters[key] = self.metrics.requests.labels(*key)
        counter.inc()
        if not access_log.isEnabledFor(logging.INFO):
            return
        # The caller's name where a route resolved one (server/auth/http.py), never the token.
        identity = scope["state"].get("identity")
        access_log.info(
            "request",
            extra={
                "method": key[0],
                "path": scope["path"],
                "status": status,
                "duration_ms": round((time.perf_counter() - t0) * 1e3, 3),
                "request_id": rid,
                "identity": identity.name if identity is not None else None,
            },
        )
