"""A crash is never a grade: a scene whose render process died (on every retry the pool
makes) is "infrastructure_error", with no score and passed null; the grade's score counts
the graded scenes only; a grade with no graded scene is a 502 (a failed job), never a 0.

The render processes are killed for real, by the test hook X-Shadeplay-Test-Crash-Scenes
(SHADEPLAY_TEST_HOOKS only): the process grading those scenes' pairs SIGKILLs itself.
"""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.config import Settings
from tests.support import wait_for_job

# Two scenes whose pairs differ (one crash kills one pair only), each graded as a pass.
SCENES = [{"width": 16, "height": 16, "msaa": 0}, {"width": 16, "height": 16, "msaa": 0, "background": [0.3, 0.2, 0.1]}]
BODY = {"submission": {"lighting": "blinn_phong"}, "reference": {"lighting": "blinn_phong"}, "scenes": SCENES,
        "metric": "max_abs", "threshold": 0}
CRASH = {"X-Shadeplay-Test-Crash-Scenes": "1"}


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    d = tmp_path_factory.mktemp("infra")
    settings = Settings(workers=2, asset_dir=str(d / "a"), jobs_db=str(d / "j.db"), test_hooks=True, log_level="WARNING")
    with TestClient(create_app(settings)) as c:
        yield c, settings


def _attempts_ok(scene: dict, settings) -> bool:
    # 1 until the pool retries a dead process's job; then every retry, each on a fresh process.
    return scene["attempts"] in (1, settings.crash_retries + 1)


def test_a_crashed_scene_is_not_graded_and_the_score_counts_the_graded(env):
    client, settings = env
    clean = client.post("/v1/grade", json=BODY).json()
    assert clean["score"] == 1.0 and clean["passed"] is True and clean["graded"] == 2 and clean["not_graded"] == 0
    assert all(s["status"] == "graded" and s["attempts"] == 1 for s in clean["scenes"])

    r = client.post("/v1/grade", json=BODY, headers=CRASH)
    assert r.status_code == 200, r.text
    out = r.json()
    ok, crashed = out["scenes"]
    assert ok["status"] == "graded" and ok["passed"] is True and ok["max_abs"] == 0
    assert crashed["status"] == "infrastructure_error" and crashed["passed"] is None, crashed
    assert crashed["error"]["type"] == "render_failed" and "flip" not in crashed and "max_abs" not in crashed
    assert _attempts_ok(crashed, settings) and "not graded" in crashed["reason"]
    # The score is the graded scenes' (1 of 1), not 1 of 2, and not "passed": one is unknown.
    assert out["score"] == 1.0 and out["passed"] is None and out["graded"] == 1 and out["not_graded"] == 1


def test_a_grade_with_no_graded_scene_is_a_502_not_a_zero(env):
    client, _ = env
    r = client.post("/v1/grade", json=BODY, headers={"X-Shadeplay-Test-Crash-Scenes": "0,1"})
    assert r.status_code == 502, r.text
    assert r.json()["type"] == "render_failed" and "no scene could be graded" in r.json()["message"]


def test_async_crashes_the_same_way(env):
    client, settings = env
    partial = client.post("/v1/grade", json=dict(BODY, **{"async": True}), headers=CRASH)
    whole = client.post("/v1/grade", json=dict(BODY, **{"async": True}), headers={"X-Shadeplay-Test-Crash-Scenes": "0,1"})
    assert partial.status_code == whole.status_code == 202
    job = wait_for_job(client, partial.json()["url"], timeout=120)
    assert job["status"] == "done", job
    result = job["result"]
    assert result["score"] == 1.0 and result["not_graded"] == 1 and result["scenes"][1]["status"] == "infrastructure_error"
    assert _attempts_ok(result["scenes"][1], settings)
    job = wait_for_job(client, whole.json()["url"], timeout=120)
    assert job["status"] == "failed" and "result" not in job, job
    assert job["error"]["type"] == "infrastructure_error" and "no scene could be graded" in job["error"]["message"]


def test_the_crash_hook_is_a_test_hook_only(tmp_path):
    with TestClient(create_app(Settings(workers=1, asset_dir=str(tmp_path / "a"), jobs_db=str(tmp_path / "j.db"),
                                        log_level="WARNING"))) as client:
        r = client.post("/v1/grade", json=BODY, headers=CRASH)
        assert r.status_code == 200 and r.json()["not_graded"] == 0 and r.json()["score"] == 1.0


def test_the_service_serves_after_the_crashes(env):
    client, _ = env
    assert client.post("/v1/render", json=SCENES[0]).status_code == 200
