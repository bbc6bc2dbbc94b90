"""The two middlewares every request goes through (server/api/context.py, server/api/deadline.py),
as plain ASGI: the request id made up or echoed, the access log line and the counter by
route template; a request past its budget answered 504 at the budget while its handler
goes on, logged then, and whatever the handler sends later dropped.

The budget tests drive RequestContext(Deadline(app)) directly with a small ASGI app whose
handler waits on events the test sets: every wait is for a message or a log record."""

from __future__ import annotations

import asyncio
import json
import logging
import re
import uuid

import pytest
from fastapi.testclient import TestClient

from server.api.context import RequestContext
from server.api.deadline import Deadline
from server.app import create_app
from server.config import Settings
from server.logs import request_id_var
from server.metrics import Metrics

BOUND_S = 30  # bounds a hang, asserts no speed


@pytest.fixture(scope="module")
def app():
    return create_app(Settings(workers=1))  # no lifespan here: nothing is rendered


def access_records(caplog) -> list[logging.LogRecord]:
    return [r for r in caplog.records if r.name == "shadeplay.access"]


def test_a_request_id_is_made_up_echoed_or_cut_and_logged(app, caplog):
    c = TestClient(app)
    caplog.set_level(logging.INFO, logger="shadeplay.access")
    made_up = c.get("/livez").headers["x-request-id"]
    assert re.fullmatch(r"[0-9a-f]{32}", made_up)
    assert c.get("/livez", headers={"X-Request-Id": "trace-me-42"}).headers["x-request-id"] == "trace-me-42"
    long = "r" * 300
    assert c.get("/livez", headers={"X-Request-Id": long}).headers["x-request-id"] == long[:128]
    assert c.get("/livez", headers={"X-Request-Id": ""}).headers["x-request-id"] != ""  # empty: made up
    lines = access_records(caplog)
    assert [r.request_id for r in lines[:3]] == [made_up, "trace-me-42", long[:128]]
    first = lines[0]
    assert (first.method, first.path, first.status, first.identity) == ("GET", "/livez", 200, None)
    assert first.duration_ms >= 0


def test_an_error_answer_carries_the_request_id_of_its_header(app):
    r = TestClient(app).get("/v1/assets/sha256:" + "0" * 64, headers={"X-Request-Id": "err-7"})
    assert r.status_code == 404 and r.headers["x-request-id"] == "err-7" == r.json()["request_id"]


def test_requests_are_counted_by_route_template_and_the_rest_as_unmatched(app):
    c = TestClient(app)
    registry = app.state.metrics.registry

    def count(route: str, status: str) -> float:
        labels = {"method": "GET", "route": route, "status": status}
        return registry.get_sample_value("shadeplay_http_requests_total", labels) or 0.0

    before = count("/v1/assets/{asset_id}", "404"), count("unmatched", "404")
    for _ in range(3):
        assert c.get(f"/v1/assets/sha256:{uuid.uuid4().hex * 2}").status_code == 404
    assert c.get("/no-such-file.js").status_code == 404  # the static mount: no route template
    assert (count("/v1/assets/{asset_id}", "404"), count("unmatched", "404")) == (before[0] + 3, before[1] + 1)


# --- The budget ----------------------------------------------------------------------------

BUDGET_S = 0.2
SETTINGS = Settings(render_timeout_s=0.1, request_timeout_s=BUDGET_S, tradeoff_timeout_s=0.1, long_request_timeout_s=BUDGET_S * 2)


class Handler:
    """An ASGI app that answers 200 once ``release`` is set (or starts its answer first,
    with ``start_first``), and then fails if told to."""

    def __init__(self, start_first: bool = False, fail: bool = False) -> None:
        self.release, self.finished = asyncio.Event(), asyncio.Event()
        self.start_first, self.fail = start_first, fail

    async def __call__(self, scope, receive, send) -> None:
        self.seen_id = request_id_var.get()  # what its log lines carry (server/logs.py)
        try:
            if self.start_first:
                await send({"type": "http.response.start", "status": 200, "headers": [(b"content-length", b"4")]})
            await self.release.wait()
            if self.fail:
                raise RuntimeError("the abandoned handler's own failure")
            if not self.start_first:
                await send({"type": "http.response.start", "status": 200, "headers": [(b"content-length", b"4")]})
            await send({"type": "http.response.body", "body": b"late"})
        finally:
            self.finished.set()


class Watched(Deadline):
    """Deadline, telling the test when a budget has run out."""

    expired: asyncio.Event

    def _expired(self, guard, scope, budget) -> None:
        super()._expired(guard, scope, budget)
        self.expired.set()


class Client:
    """One request through RequestContext(Watched(handler)): the messages sent back."""

    def __init__(self, handler: Handler, path: str = "/v1/render") -> None:
        self.metrics = Metrics()
        self.deadline = Watched(handler, SETTINGS)
        self.deadline.expired = asyncio.Event()
        self.app = RequestContext(self.deadline, self.metrics)
        self.sent: list[dict] = []
        self.answered = asyncio.Event()
        scope = {"type": "http", "method": "POST", "path": path, "headers": [(b"x-request-id", b"late-1")], "state": {}}
        self.call = asyncio.ensure_future(self.app(scope, self._receive, self._send))

    async def _receive(self) -> dict:
        return {"type": "http.request", "body": b"", "more_body": False}

    async def _send(self, message: dict) -> None:
        self.sent.append(message)
        if message["type"] == "http.response.body" and not message.get("more_body"):
            self.answered.set()

    def status(self) -> int:
        return self.sent[0]["status"]

    def count(self, status: str) -> float:
        return self.metrics.registry.get_sample_value(
            "shadeplay_http_requests_total", {"method": "POST", "route": "unmatched", "status": status}) or 0.0


def run(coro):
    return asyncio.run(asyncio.wait_for(coro, BOUND_S))


@pytest.mark.parametrize("path, setting, budget", [("/v1/render", "SHADEPLAY_REQUEST_TIMEOUT_S", BUDGET_S),
                                                   ("/v1/render/batch", "SHADEPLAY_LONG_REQUEST_TIMEOUT_S", BUDGET_S * 2)])
def test_past_its_budget_a_request_is_answered_504_logged_then_and_its_handler_goes_on(caplog, path, setting, budget):
    caplog.set_level(logging.INFO)

    async def scenario() -> None:
        handler = Handler()
        client = Client(handler, path)
        await client.answered.wait()
        # Answered and logged while the handler still waits.
        assert not handler.finished.is_set()
        assert client.status() == 504
        headers = dict(client.sent[0]["headers"])
        body = json.loads(client.sent[1]["body"])
        assert headers[b"x-request-id"] == b"late-1" and headers[b"content-type"] == b"application/json"
        assert body["type"] == "request_timeout" and body["request_id"] == "late-1"
        assert setting in body["message"] and f"{budget:g} s" in body["message"]
        assert [(r.status, r.request_id) for r in access_records(caplog)] == [(504, "late-1")]
        assert client.count("504") == 1
        # The handler finishes; what it sends is dropped, and nothing more is logged.
        handler.release.set()
        await client.call
        assert handler.finished.is_set() and len(client.sent) == 2
        assert len(access_records(caplog)) == 1 and client.count("200") == 0

    run(scenario())


def test_an_answer_begun_within_the_budget_is_let_finish_past_it(caplog):
    caplog.set_level(logging.INFO, logger="shadeplay.access")

    async def scenario() -> None:
        handler = Handler(start_first=True)
        client = Client(handler)
        await client.deadline.expired.wait()
        handler.release.set()
        await client.call
        assert client.status() == 200 and client.sent[1]["body"] == b"late" and len(client.sent) == 2
        assert handler.seen_id == "late-1"
        assert [r.status for r in access_records(caplog)] == [200]

    run(scenario())


def test_an_abandoned_handler_that_fails_is_logged_and_not_raised(caplog):
    caplog.set_level(logging.INFO)

    async def scenario() -> None:
        handler = Handler(fail=True)
        client = Client(handler)
        await client.answered.wait()
        handler.release.set()
        await client.call  # no exception reaches the server: its client had the 504
        assert client.status() == 504
        failed = [r for r in caplog.records if r.getMessage() == "an abandoned request's handler failed"]
        assert len(failed) == 1 and "the abandoned handler's own failure" in str(failed[0].exc_info[1])

    run(scenario())


def test_a_handler_that_fails_in_time_raises_as_before():
    async def scenario() -> None:
        handler = Handler(fail=True)
        client = Client(handler)
        handler.release.set()
        with pytest.raises(RuntimeError, match="own failure"):
            await client.call
        assert client.sent == []  # ServerErrorMiddleware, outside these, answers the 500

    run(scenario())
