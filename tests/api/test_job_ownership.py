"""Whose a job is, through HTTP with tokens (SHADEPLAY_AUTH=required, the SQLite backend and
a real render process): two students and an admin.  Another's job is the same 404 as an
unknown id; an admin reads and deletes any; DELETE removes a job, and one deleted while it
runs is stopped and never written again."""

from __future__ import annotations

import logging

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.config import Settings
from tests.live import wait_until

UNKNOWN = "0" * 32


def bearer(token: str) -> dict:
    # One request id for all, so that two answers can be compared byte for byte.
    return {"Authorization": f"Bearer {token}", "X-Request-Id": "same"}


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    d = tmp_path_factory.mktemp("ownership")
    app = create_app(Settings(auth="required", workers=1, asset_dir=str(d / "assets"), jobs_db=str(d / "jobs.sqlite3")))
    store = app.state.tokens
    tokens = {name: bearer(store.add(name, role)) for name, role in
              (("alice", "student"), ("bob", "student"), ("carol", "instructor"), ("root", "admin"))}
    with TestClient(app) as client:
        yield client, tokens


def _grade(client, headers, scenes: int = 1, side: int = 16) -> str:
    body = {"submission": {"lighting": "phong"}, "reference": {"lighting": "blinn_phong"}, "async": True,
            "scenes": [{"width": side + i, "height": side} for i in range(scenes)]}
    r = client.post("/v1/grade", json=body, headers=headers)
    assert r.status_code == 202, r.text[:300]
    return r.json()["job"]


def _wait(client, headers, job_id: str, status: str, poll: float = 0.05) -> dict:
    """The job, once it reaches ``status`` (bounded)."""
    seen = {}

    def reached() -> bool:
        seen["job"] = client.get(f"/v1/jobs/{job_id}", headers=headers).json()
        return seen["job"]["status"] == status

    wait_until(reached, 60, f"job {job_id} {status}", poll=poll)
    return seen["job"]


def _as_unknown(client, method: str, job_id: str, headers) -> None:
    """Answered exactly as an unknown id is, the id aside."""
    got = client.request(method, f"/v1/jobs/{job_id}", headers=headers)
    unknown = client.request(method, f"/v1/jobs/{UNKNOWN}", headers=headers)
    assert got.status_code == unknown.status_code == 404
    assert got.content.replace(job_id.encode(), UNKNOWN.encode()) == unknown.content
    assert got.headers["content-type"] == unknown.headers["content-type"]


def test_a_job_is_its_creators_and_an_admins(api):
    client, t = api
    job_id = _grade(client, t["alice"])
    done = _wait(client, t["alice"], job_id, "done")
    assert "identity" not in done  # whose it is is not part of the answer
    for reader in ("bob", "carol"):  # another student, and an instructor: as if it did not exist
        _as_unknown(client, "GET", job_id, t[reader])
        _as_unknown(client, "DELETE", job_id, t[reader])
    assert client.get(f"/v1/jobs/{job_id}", headers=t["root"]).json() == done
    assert client.get(f"/v1/jobs/{job_id}").status_code == 401  # no token at all
    # Deleted by its owner: gone for everyone.
    r = client.delete(f"/v1/jobs/{job_id}", headers=t["alice"])
    assert r.status_code == 204 and r.content == b""
    for reader in ("alice", "root"):
        _as_unknown(client, "GET", job_id, t[reader])
    _as_unknown(client, "DELETE", job_id, t["alice"])


def test_an_admin_deletes_anyones_job(api):
    client, t = api
    job_id = _grade(client, t["bob"])
    assert client.delete(f"/v1/jobs/{job_id}", headers=t["root"]).status_code == 204
    _as_unknown(client, "GET", job_id, t["bob"])


def test_a_job_deleted_while_it_runs_is_stopped_and_not_written_again(api, caplog):
    client, t = api
    caplog.set_level(logging.INFO, logger="shadeplay.jobs")
    running = _grade(client, t["alice"], scenes=12, side=192)
    _wait(client, t["alice"], running, "running", poll=0.01)
    assert client.delete(f"/v1/jobs/{running}", headers=t["alice"]).status_code == 204
    # The runner is free at once for the next job, which it grades.
    after = _grade(client, t["alice"])
    _wait(client, t["alice"], after, "done")
    assert any(running in r.getMessage() and "deleted while it ran" in r.getMessage() for r in caplog.records)
    _as_unknown(client, "GET", running, t["root"])
