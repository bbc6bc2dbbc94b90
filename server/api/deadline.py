"""Every request answered within its route's budget (Settings.budget_s).

A request still without a response at its budget gets a JSON 504 ``request_timeout`` from
here.  Its work is not cancelled: a render or a sweep keeps its render process until that
finishes or hits its own timeout (cancelling a job mid-render would lose the process's
place in the pool), and a finished render still fills the PNG cache, so a retry may be
answered from it.  Whatever the abandoned handler sends later is dropped.

This is what lets a proxy in front be set to wait a fixed time longer than each budget
(docker/nginx.conf): the client always gets the service's own answer, never the proxy's.
"""

from __future__ import annotations

import asyncio
import json
import logging
import uuid

from server.logs import request_id_var

log = logging.getLogger("shadeplay.api")


class _Guard:
    """The send of one request under its budget: whether its answer started, and whether it
    was abandoned (a 504 sent in its place: what it sends later is dropped)."""

    __slots__ = ("abandoned", "send", "started")

    def __init__(self, send) -> None:
        self.send, self.started, self.abandoned = send, False, False

    async def __call__(self, message) -> None:
        if self.abandoned:
            return
        if message["type"] == "http.response.start":
            self.started = True
        await self.send(message)


class Deadline:
    """The handler runs in the request's own task under a timer, which sends the 504 from a
    task of its own if it fires first: a task and an ``asyncio.wait`` per request, as
    before, cost 24–35 µs, the timer 5–7 µs (docs/benchmarks.md, "The HTTP stack").  So
    the server's graceful shutdown waits for an abandoned handler as for any other."""

    def __init__(self, app, settings) -> None:
        self.app, self.settings = app, settings
        self._answering: set[asyncio.Task] = set()  # 504s being sent

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        budget = self.settings.budget_s(scope["path"])
        guard = _Guard(send)
        timer = asyncio.get_running_loop().call_later(budget, self._expired, guard, scope, budget)
        try:
            await self.app(scope, receive, guard)
        except Exception:
            if not guard.abandoned:
                raise
            # Its client has had the 504: nobody else would hear of this.
            log.exception("an abandoned request's handler failed")
        finally:
            timer.cancel()

    def _expired(self, guard: _Guard, scope, budget: float) -> None:
        if guard.started:
            return  # answering: let it finish
        guard.abandoned = True
        task = asyncio.ensure_future(self._answer_late(guard.send, scope, budget))
        self._answering.add(task)
        task.add_done_callback(self._answering.discard)

    async def _answer_late(self, send, scope, budget: float) -> None:
        setting = "SHADEPLAY_LONG_REQUEST_TIMEOUT_S" if budget == self.settings.long_request_timeout_s else "SHADEPLAY_REQUEST_TIMEOUT_S"
        rid = request_id_var.get() or uuid.uuid4().hex
        log.warning("request past its budget of %g s: answered 504, its work goes on", budget,
                    extra={"path": scope["path"], "request_id": rid})
        body = json.dumps({
            "type": "request_timeout",
            "message": f"no answer within this route's budget of {budget:g} s ({setting}); the work was not "
                       "cancelled, and a render may be answered from the cache if retried",
            "request_id": rid,
        }).encode()
        await send({"type": "http.response.start", "status": 504,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})
