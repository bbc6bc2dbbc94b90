"""Admission by cost over HTTP: work that cannot finish within its timeout is refused with a
422 naming the field and the limit before any render process is used; what the suite
renders is admitted (server/admission.py, docs/reliability.md "Admission by cost")."""

from __future__ import annotations

import re
import time

from server.admission import Speed

HUGE = {"width": 4096, "height": 4096}


def _renders(client) -> tuple[int, str]:
    """What a render process would have touched: the pool's completed renders and the
    render-phase histogram of /metrics."""
    metrics = client.get("/metrics").text
    phases = "\n".join(l for l in metrics.splitlines() if l.startswith("shadeplay_render_phase_seconds_count"))
    return client.app.state.pool.rendered, phases


def _refused(client, path: str, body: dict, loc: list, setting: str = "SHADEPLAY_RENDER_TIMEOUT_S") -> dict:
    before = _renders(client)
    t0 = time.perf_counter()
    r = client.post(path, json=body)
    elapsed = time.perf_counter() - t0
    assert r.status_code == 422, r.text
    err = r.json()
    assert err["type"] == "validation_error" and err["loc"] == loc, err
    assert err["errors"][0]["type"] == "too_expensive"
    assert setting in err["message"] and f"{err['errors'][0]['limit_s']:g} s" in err["message"]
    assert err["errors"][0]["estimate_s"] > err["errors"][0]["limit_s"]
    assert re.search(r"estimated at [0-9.]+ s", err["message"])
    # Refused up front: no render process was used, and the answer did not wait for one
    # (the render timeout is the issue's figure: every pair used to run into it).
    assert _renders(client) == before
    assert elapsed < client.app.state.settings.render_timeout_s
    return err


def test_a_grade_of_4096_scenes_is_refused_before_any_render(client):
    body = {"submission": {"lighting": "phong"}, "reference": {}, "scenes": [{}, HUGE, HUGE]}
    err = _refused(client, "/v1/grade", body, ["scenes", 1, "width"])
    assert "limit of 5 s (50% of SHADEPLAY_RENDER_TIMEOUT_S = 10 s)" in err["message"]
    # An async grade is refused before it is queued: no job.
    _refused(client, "/v1/grade", dict(body, **{"async": True}), ["scenes", 1, "width"])


def test_a_supersampled_4096_render_is_refused(client):
    _refused(client, "/v1/render", dict(HUGE, msaa=8, quality={"supersample": 2}), ["quality", "supersample"])


def test_a_batch_is_refused_at_its_expensive_scene(client):
    scenes = [{"width": 32, "height": 32}] * 3 + [dict(HUGE, quality={"supersample": 2})]
    _refused(client, "/v1/render/batch", {"scenes": scenes}, ["scenes", 3, "quality", "supersample"])


def test_a_sweep_whose_reference_cannot_finish_is_refused(client):
    """The lecture's glossy lobe costs the float64 reference 0.5 ms a ray: 256² is 524 s."""
    scene = {"width": 256, "height": 256, "lights": [],
             "environment": {"cubemap": "builtin:sky", "skybox": False, "reflect": {"roughness": 0.5}}}
    _refused(client, "/v1/tradeoff", {"scene": scene, "repeats": 1, "knobs": {"environment": ["prefiltered"]}},
             ["scene", "width"], "SHADEPLAY_TRADEOFF_TIMEOUT_S")


def test_plain_4096_and_ordinary_scenes_are_admitted(client):
    """A plain 4096² render (msaa 0) takes 1.2 s in process here, up to 2.5 s on a loaded pool: admitted."""
    speed = Speed.of(client.app.state.pool)
    assert speed.processes == 2
    r = client.post("/v1/render", json=dict(HUGE, msaa=0))
    assert r.status_code == 200, r.text
    assert client.post("/v1/render", json={}).status_code == 200
    batch = client.post("/v1/render/batch", json={"scenes": [{"width": 64, "height": 64}, {"width": 999}, {}]})
    assert batch.status_code == 200, batch.text
