"""The grader's side of ``POST /v1/grade``: a running service, or one embedded in the command.

:class:`Remote` talks to a service by URL (with a bearer token when it asks for one) and
grades through async jobs (``"async": true``, then ``GET /v1/jobs/{id}``): a class's
grades survive a dropped connection and take their turns among the service's other users.
:class:`Embedded` starts the service's own app in this process, with its render
processes, and calls it through httpx's ASGI transport: the same routes, limits and
answers, with no server to run and no port opened.  Its grades are synchronous (nobody
else queues on it, so there is nothing to wait in line for).

Both retry a 503 (starting, or the queue full) and a 429 (a limit on jobs or the render
budget) after the ``Retry-After`` the service gives, within the submission's time budget,
and answer a :class:`Graded` (the grade, or the 4xx that refused the submission).
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import tempfile
import time
from dataclasses import dataclass
from typing import Any

import httpx

RETRY_STATUSES = (429, 503)
MAX_RETRY_AFTER_S = 60.0
POLL_S = (0.05, 1.0)  # a job's polls: from 50 ms, doubling to one a second


class GraderError(Exception):
    """Nothing can be graded (the service refuses the token, is unreachable, or refuses
    the assignment itself): the command stops and says why."""


@dataclass
class Graded:
    status: int  # 200: ``body`` is the grade; 4xx: the service's error for this submission; 0: over the budget
    body: dict[str, Any]
    seconds: float


def _retry_after(r: httpx.Response) -> float:
    try:
        return min(MAX_RETRY_AFTER_S, max(0.05, float(r.headers.get("retry-after", "1"))))
    except ValueError:
        return 1.0


class _Client:
    client: httpx.AsyncClient
    use_jobs = True

    async def _send(self, method: str, url: str, deadline: float, **kw) -> httpx.Response | None:
        """The answer, after any 429/503 was waited out; None once past ``deadline``."""
        while True:
            try:
                r = await self.client.request(method, url, **kw)
            except httpx.TransportError as exc:
                raise GraderError(f"the service at {self.client.base_url} cannot be reached: {exc!r}") from None
            if r.status_code in (401, 403):
                asked = "refused this token" if "authorization" in self.client.headers else "asks for a token"
                raise GraderError(f"the service {asked} ({r.status_code}): {_message(r)}; "
                                  "give an instructor's token with --token or SHADEPLAY_TOKEN")
            if r.status_code not in RETRY_STATUSES:
                return r
            wait = _retry_after(r)
            if time.monotonic() + wait > deadline:
                return None
            await asyncio.sleep(wait)

    async def _ready(self, within_s: float, what: str) -> None:
        """Wait out /readyz's 503s (render processes starting), up to ``within_s``."""
        r = await self._send("GET", "/readyz", time.monotonic() + within_s)
        if r is None or r.status_code != 200:
            raise GraderError(f"{what} is not ready: {_message(r) if r else f'still starting after {within_s:g} s'}")

    async def grade(self, body: dict, budget_s: float) -> Graded:
        start = time.monotonic()
        deadline = start + budget_s
        if not self.use_jobs:
            try:
                r = await asyncio.wait_for(self._send("POST", "/v1/grade", deadline, json=body), budget_s)
            except TimeoutError:
                return Graded(0, {}, time.monotonic() - start)
            if r is None:
                return _busy(start)
            return Graded(r.status_code, _json(r), time.monotonic() - start)
        r = await self._send("POST", "/v1/grade", deadline, json=dict(body, **{"async": True}))
        if r is None:
            return _busy(start)
        if r.status_code != 202:
            return Graded(r.status_code, _json(r), time.monotonic() - start)
        url = _json(r)["url"]
        poll, running_since = POLL_S[0], None
        while True:
            await asyncio.sleep(poll)
            poll = min(POLL_S[1], poll * 2)
            r = await self._send("GET", url, deadline + 3600)  # a poll is never what runs out the budget
            job = _json(r)
            if r.status_code != 200:
                return Graded(r.status_code, job, time.monotonic() - start)
            if job["status"] == "done":
                return Graded(200, job["result"], time.monotonic() - start)
            if job["status"] == "failed":
                return Graded(502, {"error": job.get("error") or {}}, time.monotonic() - start)
            # The budget is the submission's: it counts from when its job starts running,
            # not while it waits behind other users' work.
            if job["status"] == "running" and running_since is None:
                running_since = time.monotonic()
            if running_since is not None and time.monotonic() - running_since > budget_s:
                with contextlib.suppress(httpx.HTTPError):
                    await self.client.delete(url)
                return Graded(0, {}, time.monotonic() - start)


def _json(r: httpx.Response) -> dict:
    try:
        out = r.json()
        return out if isinstance(out, dict) else {"error": {"message": str(out)}}
    except ValueError:
        return {"error": {"type": "http_error", "message": f"HTTP {r.status_code}: {r.text[:300]}"}}


def _message(r: httpx.Response) -> str:
    body = _json(r)
    err = body["error"] if isinstance(body.get("error"), dict) else body
    return err.get("message") or f"HTTP {r.status_code}"


def _busy(start: float) -> Graded:
    """The service kept answering 429/503 until the budget ran out: its state, not the submission's cost."""
    return Graded(503, {"error": {"type": "busy", "message": "the service stayed busy (429/503) past the "
                                                              "submission's time budget"}}, time.monotonic() - start)


class Remote(_Client):
    def __init__(self, url: str, token: str | None = None, timeout_s: float = 120.0) -> None:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.client = httpx.AsyncClient(base_url=url.rstrip("/"), headers=headers, timeout=timeout_s)

    async def __aenter__(self) -> Remote:
        await self._ready(60, f"the service at {self.client.base_url}")
        return self

    async def __aexit__(self, *exc) -> None:
        await self.client.aclose()


class Lazy:
    """A service started only when a submission needs grading: a run in which every
    submission is unchanged since the last (resumed) starts no render process."""

    def __init__(self, service: _Client) -> None:
        self.service, self._started, self._lock = service, False, asyncio.Lock()
        self.workers = getattr(service, "workers", None)

    async def grade(self, body: dict, budget_s: float) -> Graded:
        async with self._lock:
            if not self._started:
                await self.service.__aenter__()
                self._started = True
        return await self.service.grade(body, budget_s)

    async def __aenter__(self) -> Lazy:
        return self

    async def __aexit__(self, *exc) -> None:
        if self._started:
            await self.service.__aexit__(*exc)


class Embedded(_Client):
    """The service's app in this process: ``workers`` render processes, its jobs and
    uploads in a temporary folder deleted at the end, no authentication (nobody else can
    reach it: no port is opened)."""

    use_jobs = False

    def __init__(self, workers: int | None = None, **settings: Any) -> None:
        self.workers = workers or max(1, min(os.cpu_count() or 1, 8))
        self.settings = settings
        self._stack = contextlib.AsyncExitStack()

    async def __aenter__(self) -> Embedded:
        from server.app import create_app
        from server.config import Settings

        tmp = self._stack.enter_context(tempfile.TemporaryDirectory(prefix="shadeplay-grade-"))
        # Its log is the command's: warnings and errors only, in words (no access log per grade).
        settings = Settings(**{"host": "127.0.0.1", "auth": "off", "workers": self.workers,
                               "log_level": "WARNING", "log_format": "text",
                               "asset_dir": os.path.join(tmp, "assets"), "jobs_db": os.path.join(tmp, "jobs.sqlite3"),
                               **self.settings})
        app = create_app(settings)
        await self._stack.enter_async_context(app.router.lifespan_context(app))
        self.client = await self._stack.enter_async_context(
            httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://embedded", timeout=None))
        await self._ready(120, "the embedded service")  # once a render process has rendered
        return self

    async def __aexit__(self, *exc) -> None:
        await self._stack.aclose()
