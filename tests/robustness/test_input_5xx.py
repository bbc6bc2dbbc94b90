"""Input that once got a 5xx, each class now a 422 naming its field (``loc``) and the limit:

* an integer of more digits than Python converts (4,301): a 500 on every JSON route, and
  the connection it came on was reset;
* a grade threshold of 1e400 (inf) or 10**400 (no float): a 500, and as a job every GET of it;
* a ragged matrix in ``shader.uniforms``: a 502, and a string there answered with the
  validator's internal names;
* a stored job that holds a non-finite number (written before the check): GET of it a 500.
"""

from __future__ import annotations

import http.client
import json
import sqlite3

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.config import Settings
from server.jobs import JobStore
from tests.live import LiveServer, wait_until
from tests.support import wait_for_job

LONG = "1" * 4301  # one digit over sys.get_int_max_str_digits()
JSON = {"Content-Type": "application/json"}
# Every JSON route, its body with the long integer in a field it reads.
LONG_BODIES = {
    "/v1/render": '{"width": %s}',
    "/v1/render/batch": '{"scenes": [{"width": %s}]}',
    "/v1/grade": '{"submission": {}, "reference": {}, "threshold": %s}',
    "/v1/compare": '{"a": {}, "b": {}, "tolerance": %s}',
    "/v1/bake": '{"scene": {}, "size": %s}',
    "/v1/tradeoff": '{"scene": {}, "repeats": %s}',
    "/v1/shader": '{"width": %s}',
}
FRAGMENT = "#version 330\nuniform mat2 u_m;\nout vec4 c;\nvoid main() { c = vec4(u_m[0][0]); }\n"
SMALL = [{"width": 8, "height": 8, "msaa": 0}]


@pytest.fixture(scope="module")
def paths(tmp_path_factory):
    d = tmp_path_factory.mktemp("input5xx")
    return {"asset_dir": str(d / "a"), "jobs_db": str(d / "j.db")}


@pytest.fixture(scope="module")
def client(paths):
    with TestClient(create_app(Settings(workers=1, log_level="WARNING", **paths)), raise_server_exceptions=False) as c:
        yield c


@pytest.mark.parametrize("path", list(LONG_BODIES))
def test_an_integer_past_pythons_digit_limit_is_a_422_saying_where(client, path):
    r = client.post(path, content=(LONG_BODIES[path] % LONG).encode(), headers=JSON)
    assert r.status_code == 422, (r.status_code, r.text[:300])
    err = r.json()
    assert err["type"] == "invalid_json" and "4300 digits" in err["message"] and "line 1 column" in err["message"]
    # One digit fewer is a number like any other: refused by its field's own check (a
    # batch's scene in the manifest).
    r = client.post(path, content=(LONG_BODIES[path] % LONG[1:]).encode(), headers=JSON)
    assert r.status_code == (200 if path == "/v1/render/batch" else 422), r.text[:300]


def test_the_connection_survives_the_long_integer():
    """Over a live server on one keep-alive connection: the next request on it is answered
    (a 500 there once reset the connection)."""
    server = LiveServer(workers=1)
    try:
        conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=60)
        conn.request("POST", "/v1/render", body=LONG_BODIES["/v1/render"] % LONG, headers=JSON)
        first = conn.getresponse()
        body = json.loads(first.read())
        port = conn.sock.getsockname()[1]
        assert first.status == 422 and body["type"] == "invalid_json", body
        assert first.getheader("connection", "").lower() != "close"
        conn.request("POST", "/v1/render", body=json.dumps(SMALL[0]), headers=JSON)
        second = conn.getresponse()
        assert second.status == 200 and second.read()[:8] == b"\x89PNG\r\n\x1a\n"
        assert conn.sock.getsockname()[1] == port  # the same connection, not a new one
        conn.close()
        assert "Traceback" not in server.log()
    finally:
        server.stop()


@pytest.mark.parametrize("threshold", ["1e400", "-1e400", "Infinity", "NaN", "1" + "0" * 400, "true", '"0.1"'])
@pytest.mark.parametrize("run_async", [False, True])
def test_a_threshold_that_is_no_finite_number_is_refused(client, threshold, run_async):
    body = '{"submission": {}, "reference": {}, "scenes": %s, "threshold": %s, "async": %s}' % (
        json.dumps(SMALL), threshold, json.dumps(run_async))
    r = client.post("/v1/grade", content=body.encode(), headers=JSON)
    assert r.status_code == 422, (r.status_code, r.text[:300])  # never a 202: no job is stored
    assert r.json()["loc"] == ["threshold"] and "number" in r.json()["message"]


@pytest.mark.parametrize("path, body, loc", [
    ("/v1/grade", {"submission": {}, "reference": {}, "tolerance": 1e300}, ["tolerance"]),
    ("/v1/grade", {"submission": {}, "reference": {}, "async": "yes"}, ["async"]),
    ("/v1/compare", {"a": {}, "b": {}, "tolerance": 10**400}, ["tolerance"]),
    ("/v1/bake", {"scene": {}, "size": 1e300}, ["size"]),
    ("/v1/bake", {"scene": {}, "size": 10**400}, ["size"]),
    ("/v1/tradeoff", {"scene": {"width": 16, "height": 16}, "repeats": 10**400}, ["repeats"]),
    ("/v1/tradeoff", {"scene": {"width": 16, "height": 16}, "knobs": {"environment": [10**400]}}, ["knobs", "environment"]),
])
def test_every_number_of_the_envelopes_is_checked(client, path, body, loc):
    raw = json.dumps(body).replace("1e+300", "1e400")  # json.dumps cannot write inf itself
    r = client.post(path, content=raw.encode(), headers=JSON)
    assert r.status_code == 422, (r.status_code, r.text[:300])
    assert r.json()["loc"] == loc


@pytest.mark.parametrize("value, says", [
    ([[1, 0], [0, 1, 0]], "rows are all the same length"),
    ([[1, 0, 0], [0, 1], [0, 0, 1]], "rows are all the same length"),
    ([[1, 0], [0]], "a matrix of 2 to 4 rows"),
    ("identity", "a string is not a uniform value"),
    (True, "true or false is not a uniform value"),
    ([1, [0, 1]], "numbers and lists mixed"),
    ([[1, 0], [0, 1e10]], "row 1, column 1: 1e+10 is beyond"),
])
def test_a_uniform_of_no_accepted_shape_is_a_422_in_words(client, value, says):
    r = client.post("/v1/render", json={"width": 8, "height": 8, "shader": {"fragment": FRAGMENT, "uniforms": {"u_m": value}}})
    assert r.status_code == 422, (r.status_code, r.text[:300])
    err = r.json()
    assert err["type"] == "validation_error" and err["loc"] == ["shader", "uniforms", "u_m"], err
    assert says in err["message"], err["message"]
    assert "function-after" not in r.text and "list[" not in r.text  # no validator internals


def test_a_square_matrix_uniform_still_renders(client):
    r = client.post("/v1/render", json={"width": 8, "height": 8, "msaa": 0,
                                        "shader": {"fragment": FRAGMENT, "uniforms": {"u_m": [[0.5, 0], [0, 1]]}}})
    assert r.status_code == 200, r.text[:300]


def test_a_stored_job_never_makes_its_get_a_500(client, paths):
    """Rows written before the checks (a threshold of inf; a result holding Infinity), as an
    older service left them in the database: each GET answers, the job failed with a reason."""
    store = JobStore(paths["jobs_db"])
    try:
        old = {"submission": {}, "reference": {}, "scenes": SMALL, "metric": "flip", "threshold": float("inf"),
               "tolerance": 2, "async": True}
        queued = store.create("grade", old, 1)
        done = store.create("grade", dict(old, threshold=0.01), 1)
        # As an old service finished it: "Infinity" in the stored result; nobody runs it now.
        with sqlite3.connect(paths["jobs_db"]) as db:
            db.execute("UPDATE jobs SET status = 'done', result = ? WHERE id = ?",
                       ('{"threshold": Infinity, "score": 1.0}', done))
    finally:
        store.close()
    job = wait_for_job(client, f"/v1/jobs/{queued}")
    assert job["status"] == "failed" and job["error"]["loc"] == ["threshold"], job
    r = client.get(f"/v1/jobs/{done}")
    assert r.status_code == 200, r.text[:300]
    assert r.json()["status"] == "failed" and r.json()["error"]["type"] == "invalid_job"


# The GPU-memory class another part of the issue refuses up front (docs/reliability.md):
# 4096² with msaa 2, supersample 2 and rgba32f needs far more than a render process may use.
HUGE = {"width": 4096, "height": 4096, "msaa": 2, "quality": {"supersample": 2, "precision": "rgba32f"}}


def test_a_scene_past_the_render_memory_is_a_4xx(client):
    r = client.post("/v1/render", json=HUGE)
    assert 400 <= r.status_code < 500, (r.status_code, r.text[:300])
    assert "loc" in r.json()
    wait_until(lambda: client.get("/livez").status_code == 200, 10, "the service answers")
