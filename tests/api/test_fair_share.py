"""Fair share between identities through HTTP with tokens (SHADEPLAY_AUTH=required), on one
render process so that every job waits its turn where the test can see it:

* a sweep is its settings, one job each: another student's render is answered between
  them, while the sweep is still running;
* turns: a second student's render goes before the first student's next one, though it
  was sent later;
* one identity's waiting jobs are bounded (429 rate_limited, Retry-After), and another
  identity is still queued;
* a student past the render budget gets 429 with the seconds until it frees; another
  student and an instructor do not;
* async grades are claimed in turn between identities.

The state of the queues is read from the pool's fair share on the app's own event loop
(never guessed from sleeps)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.config import Settings
from server.jobs.sqlite import JobStore
from tests.live import wait_until

SMALL = {"width": 32, "height": 32, "msaa": 0}


def _client(tmp_path, **extra):
    app = create_app(Settings(auth="required", workers=1, test_hooks=True, asset_dir=str(tmp_path / "assets"),
                              jobs_db=str(tmp_path / "jobs.sqlite3"), **extra))
    tokens = {name: {"Authorization": f"Bearer {app.state.tokens.add(name, role)}"}
              for name, role in (("alice", "student"), ("bob", "student"), ("carol", "instructor"))}
    return app, tokens


def _share(client) -> dict:
    """The fair share's snapshot, taken on the app's event loop."""
    return client.portal.call(lambda: client.app.state.pool.fair_share.snapshot())


def _state(client, who: str, key: str) -> int:
    return _share(client).get(who, {}).get(key, 0)


def _scene(i: int) -> dict:
    """A small scene of its own (the PNG cache never answers it for another)."""
    return dict(SMALL, lights=[{"type": "point", "position": [2.0 + i * 1e-3, 2.0, 2.0]}])


def test_a_sweep_takes_turns_with_another_students_render(tmp_path):
    app, tokens = _client(tmp_path)
    sweep = {"scene": {"width": 64, "height": 64}, "repeats": 5,
             "knobs": {"msaa": [0, 4], "shading": ["flat", "gouraud", "phong"], "precision": ["rgba8", "rgba32f"]}}
    with TestClient(app) as client, ThreadPoolExecutor(2) as pool:
        swept = pool.submit(client.post, "/v1/tradeoff", json=sweep, headers=tokens["alice"])
        wait_until(lambda: _state(client, "alice", "running") == 1, 60, "the sweep on the render process")
        r = client.post("/v1/render", json=_scene(0), headers=tokens["bob"])
        assert r.status_code == 200 and r.content.startswith(b"\x89PNG")
        # Answered while the sweep still runs: it got the process between two of its jobs.
        assert not swept.done(), "bob's render waited for the whole sweep"
        answer = swept.result(timeout=300)
        assert answer.status_code == 200, answer.text
        body = answer.json()
        assert len(body["points"]) == 12 and all(len(p["times_ms"]) == 5 for p in body["points"])
        # Each setting is compared with the one reference: flat is the worst at equal msaa.
        by = {(p["settings"]["shading"], p["settings"]["msaa"], p["settings"]["precision"]): p["rmse"] for p in body["points"]}
        assert by[("flat", 0, "rgba8")] > by[("phong", 0, "rgba8")]
        assert body["frontier"] and body["renderer"]


def test_a_later_student_goes_before_the_first_students_next_job(tmp_path):
    app, tokens = _client(tmp_path)
    done: list[str] = []

    def render(who: str, i: int, sleep_s: float | None = None):
        headers = dict(tokens[who], **({"X-Shadeplay-Test-Sleep-S": str(sleep_s)} if sleep_s else {}))
        r = client.post("/v1/render", json=_scene(i), headers=headers)
        done.append(who)
        return r

    with TestClient(app) as client, ThreadPoolExecutor(4) as pool:
        first = pool.submit(render, "alice", 1, 1.0)
        wait_until(lambda: _state(client, "alice", "running") == 1, 60, "alice's first render running")
        # Her second job also holds the process a second: ``done`` is the order the answers
        # reach the client threads, and a fast second render once overtook bob's answer on a
        # loaded machine although the process had rendered bob's first (CI).
        second = pool.submit(render, "alice", 2, 1.0)
        wait_until(lambda: _state(client, "alice", "waiting") == 1, 60, "alice's second render waiting")
        late = pool.submit(render, "bob", 3)
        wait_until(lambda: _state(client, "bob", "waiting") == 1, 60, "bob's render waiting")
        assert all(f.result(timeout=120).status_code == 200 for f in (first, second, late))
    # Alice had her turn (1 s of it); bob, who had none, is next, though he asked last.
    assert done == ["alice", "bob", "alice"]


def test_one_identitys_waiting_jobs_are_bounded_and_another_still_queues(tmp_path):
    app, tokens = _client(tmp_path, max_queue_per_identity=1)
    with TestClient(app) as client, ThreadPoolExecutor(4) as pool:
        slow = dict(tokens["alice"], **{"X-Shadeplay-Test-Sleep-S": "5"})
        first = pool.submit(client.post, "/v1/render", json=_scene(1), headers=slow)
        wait_until(lambda: _state(client, "alice", "running") == 1, 60, "alice's first render running")
        second = pool.submit(client.post, "/v1/render", json=_scene(2), headers=tokens["alice"])
        wait_until(lambda: _state(client, "alice", "waiting") == 1, 60, "alice's second render waiting")
        r = client.post("/v1/render", json=_scene(3), headers=tokens["alice"])
        assert r.status_code == 429, r.text
        err = r.json()
        assert err["type"] == "rate_limited" and "SHADEPLAY_MAX_QUEUE_PER_IDENTITY" in err["message"]
        assert int(r.headers["retry-after"]) >= 1
        other = pool.submit(client.post, "/v1/render", json=_scene(4), headers=tokens["bob"])
        wait_until(lambda: _state(client, "bob", "waiting") == 1 or other.done(), 60, "bob's render queued")
        assert all(f.result(timeout=120).status_code == 200 for f in (first, second, other))


def test_a_student_past_the_render_budget_is_told_when_to_come_back(tmp_path):
    app, tokens = _client(tmp_path, render_seconds_per_minute=1.0)
    with TestClient(app) as client:
        for who in ("alice", "carol"):
            slow = dict(tokens[who], **{"X-Shadeplay-Test-Sleep-S": "1.2"})
            assert client.post("/v1/render", json=_scene(hash(who) % 100), headers=slow).status_code == 200
        assert _share(client)["alice"]["used_s"] >= 1.2
        r = client.post("/v1/render", json=_scene(7), headers=tokens["alice"])
        assert r.status_code == 429, r.text
        err = r.json()
        assert err["type"] == "rate_limited" and "SHADEPLAY_RENDER_SECONDS_PER_MINUTE" in err["message"]
        assert 1 <= int(r.headers["retry-after"]) <= 60
        # Every route that renders asks the budget first, an async grade's too.
        grade = {"submission": {"lighting": "phong"}, "reference": {"lighting": "blinn_phong"}, "async": True,
                 "scenes": [SMALL]}
        assert client.post("/v1/grade", json=grade, headers=tokens["alice"]).status_code == 429
        # Another student, and an instructor past the same use, are not refused.
        assert client.post("/v1/render", json=_scene(8), headers=tokens["bob"]).status_code == 200
        assert client.post("/v1/render", json=_scene(9), headers=tokens["carol"]).status_code == 200


def test_async_grades_are_claimed_in_turn_between_identities(tmp_path):
    clock = iter(range(1000, 2000))
    store = JobStore(tmp_path / "jobs.sqlite3", clock=lambda: float(next(clock)))
    a = [store.create("grade", {"n": i}, 1, "alice") for i in range(3)]
    b = [store.create("grade", {"n": i}, 1, "bob") for i in range(2)]
    c = store.create("grade", {"n": 0}, 1, "carol")
    order = []
    while (claimed := store.claim_next()) is not None:
        order.append(claimed[0])
        assert claimed[2] == {**{j: "alice" for j in a}, **{j: "bob" for j in b}, c: "carol"}[claimed[0]]
    # Oldest first among those never served, then whoever was served longest ago.
    assert order == [a[0], b[0], c, a[1], b[1], a[2]]
    # The turns name identities: they go with the retention of jobs (here a TTL of 0 s).
    assert store._exec("SELECT COUNT(*) FROM turns")[0][0] == 3
    store.purge(0)
    assert store._exec("SELECT COUNT(*) FROM turns")[0][0] == 0


def test_callers_without_a_token_are_one_anonymous_identity_with_its_own_budget(tmp_path):
    """SHADEPLAY_AUTH=optional: every caller without a token is the one anonymous student,
    with one budget between them; a student with a token is not held to it."""
    app = create_app(Settings(auth="optional", workers=1, test_hooks=True, render_seconds_per_minute=1.0,
                              asset_dir=str(tmp_path / "assets"), jobs_db=str(tmp_path / "jobs.sqlite3")))
    bob = {"Authorization": f"Bearer {app.state.tokens.add('bob', 'student')}"}
    with TestClient(app) as client:
        slow = {"X-Shadeplay-Test-Sleep-S": "1.2"}
        assert client.post("/v1/render", json=_scene(1), headers=slow).status_code == 200
        assert set(_share(client)) == {"anonymous"}
        # Any caller without a token (nothing tells them apart): the same budget, spent.
        r = client.post("/v1/render", json=_scene(2))
        assert r.status_code == 429 and r.json()["type"] == "rate_limited", r.text
        assert client.post("/v1/render", json=_scene(3), headers=bob).status_code == 200
