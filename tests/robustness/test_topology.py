"""The compose topology, run for real without Docker, on loopback: Debian's nginx with
docker/nginx.conf (only its addresses changed), Debian's redis-server with the repository's
redis.conf and ACL (docker/redis-start.sh), two web replicas and two queue workers.  Under
a mixed load of renders, batches and async grades through nginx, one web replica and one
queue worker are killed with SIGKILL.  Measured and asserted:

* no async job is lost: every one created finishes, the killed worker's job by a retry;
* no request fails but those in flight on the killed replica, and those answer nginx's JSON
  502 at once (no hang);
* nginx stops sending to the dead replica (at most one try per fail_timeout, each moved
  to the live one without the client seeing it).

The replicas run as compose runs them, with SHADEPLAY_AUTH=required (tokens in a shared
SHADEPLAY_TOKENS_FILE made with `python -m server token add`): every request of the load
carries a student's bearer token, and nginx passes the service's 401s and 403s, with their
WWW-Authenticate challenge, through unchanged.

The figures printed at the end are those of docs/reliability.md.  Every wait is for an
event, bounded by the configured timeouts.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import statistics
import threading
import time
import uuid
from dataclasses import dataclass, field

import httpx2 as httpx
import pytest

from server.auth.http import REALM
from server.config import Settings
from server.jobs.rq import CLAIM_TTL_S, REAP_S
from tests.robustness.servers import (
    START_S, Nginx, Proc, RedisServer, add_token, queue_worker, wait_for_workers, wait_ready, wait_until, web_replica)

FAIL_TIMEOUT_S = 10  # the server lines' fail_timeout in the templated nginx.conf
SLOW_S = 1.5         # a slow render's test-hook sleep: keeps requests in flight on both replicas
GRADE_SLEEP_S = 0.25  # each grade pair's test-hook sleep: a grade runs for a second or more (4 pairs)
# A killed worker's job is handed back within its claim's TTL and the next reap, then runs
# again (a grade here takes a few seconds): generous bounds, derived from those settings.
RECOVERY_S = CLAIM_TTL_S + REAP_S + 60
SETTINGS = Settings()


@dataclass
class Call:
    kind: str
    rid: str
    t0: float
    t1: float = math.nan
    status: int | None = None
    error: str | None = None
    body_type: str | None = None
    json_body: bool = False
    job: str | None = None
    job_status: str | None = None
    rid_back: str | None = None


@dataclass
class Load:
    url: str
    headers: dict[str, str] = field(default_factory=dict)  # sent with every request (the bearer token)
    calls: list[Call] = field(default_factory=list)
    stop: threading.Event = field(default_factory=threading.Event)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def send(self, client: httpx.Client, kind: str, method: str, path: str, **kw) -> Call:
        call = Call(kind, uuid.uuid4().hex, time.monotonic())
        with self.lock:
            self.calls.append(call)
        headers = {**self.headers, **kw.pop("headers", {}), "X-Request-Id": call.rid}
        try:
            r = client.request(method, self.url + path, headers=headers, **kw)
            call.status = r.status_code
            call.rid_back = r.headers.get("x-request-id")
            if r.headers.get("content-type", "").startswith("application/json"):
                body = r.json()
                call.json_body = True
                call.body_type = body.get("type") if r.status_code >= 400 else None
                call.job = body.get("job") if r.status_code == 202 else None
                call.job_status = body.get("status") if method == "GET" else None
        except httpx.HTTPError as exc:
            call.error = f"{type(exc).__name__}: {exc}"
        call.t1 = time.monotonic()
        return call

    def in_flight(self, kind: str | None = None) -> list[Call]:
        with self.lock:
            return [c for c in self.calls if math.isnan(c.t1) and (kind is None or c.kind == kind)]

    def done(self, kind: str) -> int:
        with self.lock:
            return sum(1 for c in self.calls if c.kind == kind and not math.isnan(c.t1))


def _loop(load: Load, kind: str, method: str, path: str, limit: int, **kw) -> None:
    # Each request is bounded by its route's budget (the service answers within it) + nginx's margin.
    timeout = SETTINGS.budget_s(path) + 30
    with httpx.Client(timeout=timeout) as client:
        for _ in range(limit):
            if load.stop.is_set():
                return
            load.send(client, kind, method, path, **kw)


def _grades(load: Load) -> None:
    """Async grades one after the other until the load stops: create one, poll it (GET,
    through nginx) until it has finished, then the next; so that a grade is always running
    on some worker.  Each pair's render process sleeps GRADE_SLEEP_S first (the test hook),
    so a grade runs for a second or more however fast grading gets, and a worker seen grading is
    still grading when it is killed (once, when grades took milliseconds, 40 of them ended
    before a kill's moment came)."""
    slow = {"X-Shadeplay-Test-Sleep-S": str(GRADE_SLEEP_S)}
    with httpx.Client(timeout=SETTINGS.budget_s("/v1/grade") + 30) as client:
        while not load.stop.is_set():
            job = load.send(client, "grade", "POST", "/v1/grade", json=GRADE, headers=slow).job
            while job and not load.stop.is_set():
                poll = load.send(client, "poll", "GET", f"/v1/jobs/{job}")
                if poll.status == 200 and poll.job_status in ("done", "failed"):
                    break
                time.sleep(0.1)  # the polling interval of a client, not a synchronisation


SCENE = {"width": 48, "height": 48, "lighting": "blinn_phong"}
GRADE = {"submission": {"lighting": "phong"}, "reference": {"lighting": "blinn_phong"},
         "scenes": [dict(SCENE, width=96, height=96, material={"shininess": s}) for s in (8, 16, 32, 64)], "async": True}


@pytest.fixture(scope="module")
def topology(tmp_path_factory):
    d = tmp_path_factory.mktemp("topology")
    procs: list[Proc] = []
    redis = RedisServer(d / "redis")
    base = dict(os.environ, SHADEPLAY_ASSET_DIR=str(d / "assets"), SHADEPLAY_LOG_LEVEL="INFO", **redis.env())
    try:
        # Queue workers take no HTTP, so no token; the web replicas share one tokens file.
        workers = [queue_worker(f"worker-{i}", d, base) for i in range(2)]
        procs += workers
        # One student's token stands for the class's load: that student's render budget and
        # waiting limit, which would refuse it as one student's, are lifted here (the fair
        # share has tests of its own: tests/api/test_fair_share.py, tests/robustness/test_fairness.py).
        web_env = dict(base, SHADEPLAY_TEST_HOOKS="1", SHADEPLAY_PNG_CACHE_BYTES="0", SHADEPLAY_JOBS_DB=str(d / "j.db"),
                       SHADEPLAY_AUTH="required", SHADEPLAY_TOKENS_FILE=str(d / "tokens.json"),
                       SHADEPLAY_RENDER_SECONDS_PER_MINUTE="0", SHADEPLAY_MAX_QUEUE_PER_IDENTITY="64")
        tokens = {role: add_token(f"{role}-one", role, web_env) for role in ("student", "admin")}
        replicas = [web_replica(f"web-{i}", d, web_env) for i in range(2)]
        procs += [p for p, _ in replicas]
        for proc, port in replicas:
            wait_ready(proc, port)
        wait_for_workers(redis.client(), 2)
        nginx = Nginx(d, [port for _, port in replicas])
        procs.append(nginx.proc)
        wait_until(lambda: _answers(nginx.url + "/livez"), 30, "nginx answering")
        yield {"redis": redis, "workers": workers, "replicas": replicas, "nginx": nginx, "dir": d, "tokens": tokens}
    finally:
        for p in procs:
            if p.alive():
                try:
                    os.killpg(p.pid, signal.SIGTERM)  # the replica and its render processes
                except ProcessLookupError:
                    pass
            p.stop()
        redis.stop()


def _answers(url: str) -> bool:
    try:
        return httpx.get(url, timeout=5).status_code == 200
    except httpx.TransportError:
        return False


def _access_log_naming(nginx: Nginx, rids) -> list[str]:
    """nginx's access log once it has a line for each of these request ids.  nginx writes a
    request's line after the answer's last byte, so a client that has its answer may read
    the log a moment before the line is there (a loaded CI machine did)."""
    rids = set(rids)

    def logged() -> list[str] | None:
        lines = nginx.access_log()
        seen = {m.group(1) for line in lines if (m := re.search(r" rid=(\w+)$", line))}
        return lines if rids <= seen else None

    return wait_until(logged, 30, "nginx's access log naming every request", poll=0.05)


def bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def _busy_worker(redis, workers: list[Proc]):
    """A queue worker (of ours) that is running a grade right now, and that job's id."""
    from rq.registry import StartedJobRegistry

    pids = {w.pid: w for w in workers}
    for job_id in StartedJobRegistry("shadeplay-grade", connection=redis).get_job_ids(cleanup=False):
        name = redis.hget(f"rq:job:{job_id}", "worker_name")
        pid = redis.hget(f"rq:worker:{name.decode()}", "pid") if name else None
        if pid and int(pid) in pids and redis.hget(f"rq:job:{job_id}", "status") == b"started":
            return pids[int(pid)], job_id
    return None


def test_nginx_passes_the_bearer_token_and_the_services_refusals(topology):
    """Through nginx to replicas with SHADEPLAY_AUTH=required: /livez is open; no token or an
    unknown one is the service's JSON 401 with its challenge; a student's token renders but
    is refused /healthz (403), an admin's is not.  Each case is sent once to every live
    replica (nginx's round robin), and the access log shows each one answered it."""
    nginx, tokens = topology["nginx"], topology["tokens"]
    live = {f"127.0.0.1:{port}" for proc, port in topology["replicas"] if proc.alive()}
    cases = [
        ("GET", "/livez", {}, 200, None),
        ("POST", "/v1/render", {}, 401, REALM),
        ("GET", "/v1/assets", bearer("spt_" + "A" * 43), 401, REALM + ', error="invalid_token"'),
        ("POST", "/v1/render", bearer(tokens["student"]), 200, None),
        ("GET", "/healthz", bearer(tokens["student"]), 403, REALM + ', error="insufficient_scope"'),
        ("GET", "/healthz", bearer(tokens["admin"]), 200, None),
    ]
    sent: dict[str, tuple] = {}
    with httpx.Client(base_url=nginx.url, timeout=60) as client:
        for method, path, headers, status, challenge in cases:
            for _ in live:
                rid = uuid.uuid4().hex
                sent[rid] = (method, path, status)
                r = client.request(method, path, json=SCENE if method == "POST" else None,
                                   headers={**headers, "X-Request-Id": rid})
                assert r.status_code == status, (method, path, r.status_code, r.text[:300])
                assert r.headers.get("www-authenticate") == challenge, (path, r.headers)
                if status >= 400:
                    body = r.json()
                    assert body["type"] == ("unauthorized" if status == 401 else "forbidden"), body
                    assert body["request_id"] == rid == r.headers["x-request-id"]
                    if status == 401:
                        assert body["loc"] == ["header", "Authorization"]
    answered: dict[tuple, set[str]] = {}
    for line in _access_log_naming(nginx, sent):
        m = re.search(r"upstream=(.*) upstream_status=(.*) rid=(\w+)", line)
        if m and m.group(3) in sent:
            # The last replica tried (a dead one's refused connection comes first) gave the answer.
            addr, status = (g.split(",")[-1].strip() for g in m.group(1, 2))
            assert int(status) == sent[m.group(3)][2], line  # the replica's own answer, not nginx's
            answered.setdefault(sent[m.group(3)], set()).add(addr)
    assert all(answered.get(key) == live for key in set(sent.values())), (live, answered)


def test_topology_survives_a_killed_replica_and_worker(topology):
    nginx, redis_server = topology["nginx"], topology["redis"]
    redis = redis_server.client()
    (victim, victim_port), (_survivor, survivor_port) = topology["replicas"]
    student = bearer(topology["tokens"]["student"])
    load = Load(nginx.url, headers=student)
    slow = {"headers": {"X-Shadeplay-Test-Sleep-S": str(SLOW_S)}}
    threads = (
        [threading.Thread(target=_loop, args=(load, "render", "POST", "/v1/render", 400), kwargs={"json": SCENE})
         for _ in range(2)]
        + [threading.Thread(target=_loop, args=(load, "slow render", "POST", "/v1/render", 400), kwargs={"json": SCENE, **slow})
           for _ in range(4)]
        + [threading.Thread(target=_loop, args=(load, "batch", "POST", "/v1/render/batch", 200),
                            kwargs={"json": {"scenes": [SCENE, dict(SCENE, lighting="phong"), dict(SCENE, width=32)]}})]
        + [threading.Thread(target=_grades, args=(load,)) for _ in range(2)]
    )
    for t in threads:
        t.start()
    try:
        # Kill when the load is under way: renders and batches done, a grade running on a
        # worker, and slow renders in flight (one of them on the replica that dies).
        wait_until(lambda: load.done("render") >= 10 and load.done("batch") >= 2, START_S, "load under way", poll=0.05)
        # The victim's log names each slow request it has received (the test hook logs it with
        # its request id): kill while one of them is still in flight, not on a guess; and the
        # worker's grade is the one it runs at that moment (not one it has finished since).
        worker, worker_job = wait_until(
            lambda: any(c.rid in victim.log() for c in load.in_flight("slow render")) and _busy_worker(redis, topology["workers"]),
            START_S, "a slow render in flight on the victim and a worker grading", poll=0.05)
        killed_at, killed_wall = time.monotonic(), time.time()
        os.kill(victim.pid, signal.SIGKILL)
        os.kill(worker.pid, signal.SIGKILL)
        victim.process.wait(10)
        dead_at = time.monotonic()  # reaped: dead by now (maybe not yet when os.kill returned)
        worker.process.wait(10)
        # In flight at the kill: sent before the victim was dead and not answered before the
        # kill.  Not "unanswered now": a request the kill cut short is answered (nginx's 502)
        # within milliseconds, and was once answered before this line ran.  Not "sent before
        # os.kill returned": SIGKILL lands a moment after os.kill returns, and a render sent in that
        # moment was proxied to the victim and answered 502 (seen once, in a CI run).
        with load.lock:
            in_flight_at_kill = {c.rid for c in load.calls if c.t0 <= dead_at and not c.t1 < killed_at}
        # Load goes on past nginx's fail_timeout (so the dead replica is tried again) and past
        # the killed worker's claim (so its job is handed back).
        wait_until(lambda: time.monotonic() - killed_at > max(2 * FAIL_TIMEOUT_S, CLAIM_TTL_S + 2 * REAP_S) + 1, 60,
                   "load after the kill", poll=0.2)
    finally:
        load.stop.set()
        for t in threads:
            t.join(SETTINGS.long_request_timeout_s + 60)
    stopped_at = time.monotonic()

    calls = load.calls
    assert all(not math.isnan(c.t1) for c in calls), "a request never ended"
    # The client's own X-Request-Id went through nginx to the service and back (nginx's own
    # 502s carry it too); one that is not a plain token is replaced.
    assert all(c.rid_back == c.rid for c in calls if c.status), [(c.rid, c.rid_back) for c in calls if c.rid_back != c.rid][:3]
    odd = httpx.get(nginx.url + "/livez", headers={"X-Request-Id": "no spaces <please>"}, timeout=30)
    assert odd.status_code == 200 and re.fullmatch(r"[0-9a-f]{32}", odd.headers["x-request-id"])
    # Which replica nginx sent each request to, and when, from its access log.
    upstream: dict[str, str] = {}
    for line in _access_log_naming(nginx, {c.rid for c in calls}):
        m = re.search(r"upstream=(.*) upstream_status=.* rid=(\w+)", line)
        if m:
            upstream[m.group(2)] = m.group(1)
    victim_addr = f"127.0.0.1:{victim_port}"

    failed = [c for c in calls if c.status not in (200, 202)]
    on_victim = [c for c in failed if c.rid in in_flight_at_kill and upstream.get(c.rid, "").split(",")[-1].strip() == victim_addr]
    # 1. Only requests in flight on the killed replica failed, each a JSON 502/503, at once.
    assert failed == on_victim, [(c.kind, c.status, c.error, upstream.get(c.rid)) for c in failed if c not in on_victim]
    assert on_victim, "no request was in flight on the killed replica: the kill showed nothing"
    for c in on_victim:
        # An answer whose head nginx had already sent ends cut short: a batch's ZIP (streamed
        # as its scenes finish) often, any other answer when the kill lands between its head
        # and its body (seen once in nine runs, on a job poll).  The client sees the body end
        # early; every other request in flight there gets nginx's JSON 502.
        cut_short = re.search(r"incomplete chunked read|received \d+ bytes, expected \d+", c.error or "")
        streamed = c.status is None and cut_short is not None
        assert streamed or (c.status in (502, 503) and c.json_body and c.body_type in ("bad_gateway", "not_ready")), c
        assert c.t1 - killed_at < 5, f"answered {c.t1 - killed_at:.1f} s after the kill"
    # 2. nginx stopped sending to the dead replica: requests begun after the kill all
    #    succeeded, and the dead replica was tried at most once per fail_timeout.
    after = [c for c in calls if c.t0 > killed_at + 0.5]
    assert after and all(c.status in (200, 202) for c in after)
    tried_dead = [c for c in after if victim_addr in upstream.get(c.rid, "")]
    window = stopped_at - killed_at
    assert len(tried_dead) <= math.ceil(window / FAIL_TIMEOUT_S) + 1, len(tried_dead)
    assert all(upstream[c.rid].strip().endswith(f"127.0.0.1:{survivor_port}") for c in tried_dead)
    # 3. No async job is lost: every grade created finishes; the killed worker's by a retry.
    jobs = [c.job for c in calls if c.job]
    assert worker_job in jobs and len(jobs) >= 3

    def finished() -> list[dict] | None:
        got = [httpx.get(f"{nginx.url}/v1/jobs/{j}", headers=student, timeout=30).json() for j in jobs]
        return got if all(g["status"] in ("done", "failed") for g in got) else None

    final = wait_until(finished, RECOVERY_S + 60 * len(jobs) / 2, "every async grade finished", poll=0.5)
    assert [g["status"] for g in final] == ["done"] * len(jobs), [(g["id"], g["status"], g.get("error")) for g in final]
    retried = {g["id"]: g for g in final if g["attempts"] > 1}
    assert worker_job in retried
    all_done_at = time.monotonic()
    from datetime import datetime

    ended = datetime.fromisoformat(redis.hget(f"rq:job:{worker_job}", "ended_at").decode().replace("Z", "+00:00"))
    worker_job_done_s = ended.timestamp() - killed_wall
    assert 0 < worker_job_done_s < RECOVERY_S

    # The figures (docs/reliability.md).
    def lat(kind: str, when) -> str:
        xs = sorted((c.t1 - c.t0) * 1e3 for c in calls if c.kind == kind and when(c) and c.status in (200, 202))
        if not xs:
            return "-"
        return f"{len(xs)} ok, p50 {statistics.median(xs):.0f} ms, max {xs[-1]:.0f} ms"

    figures = {
        "requests": len(calls),
        "by kind": {k: sum(c.kind == k for c in calls) for k in ("render", "slow render", "batch", "grade", "poll")},
        "failed": len(failed),
        "failed statuses": sorted({(c.status, c.body_type or c.error) for c in failed}, key=str),
        "in flight at the kill": len(in_flight_at_kill),
        "failed answered within (s)": round(max(c.t1 - killed_at for c in on_victim), 3),
        "begun after the kill": len(after),
        "dead replica tried after the kill": len(tried_dead),
        "window after the kill (s)": round(window, 1),
        "async grades": len(jobs),
        "retried grades": len(retried),
        "killed worker's grade done, s after the kill": round(worker_job_done_s, 1),
        "every grade done, s after the kill": round(all_done_at - killed_at, 1),
        "render before": lat("render", lambda c: c.t1 < killed_at),
        "render after": lat("render", lambda c: c.t0 > killed_at),
        "batch before": lat("batch", lambda c: c.t1 < killed_at),
        "batch after": lat("batch", lambda c: c.t0 > killed_at),
    }
    print("\ntopology figures: " + json.dumps(figures, indent=1, default=str))
    (topology["dir"] / "figures.json").write_text(json.dumps(figures, indent=1, default=str))


def test_nginx_waits_longer_than_every_route_budget():
    """nginx's proxy_read_timeout for each location is above the service's budget for the
    routes it serves (with the default settings), so the service always answers first."""
    from tests.live import ROOT

    text = (ROOT / "docker" / "nginx.conf").read_text()
    default = float(re.search(r"^    proxy_read_timeout (\d+)s;", text, re.M).group(1))
    long_block = re.search(r"location ~ \^/v1/\(render/batch\|grade\|tradeoff\)\$ \{(.*?)\}", text, re.S).group(1)
    long = float(re.search(r"proxy_read_timeout (\d+)s;", long_block).group(1))
    s = Settings()
    for path in ("/v1/render", "/v1/shader", "/v1/compare", "/v1/bake", "/v1/assets", "/v1/jobs/x", "/healthz"):
        assert default > s.budget_s(path), path
    for path in ("/v1/render/batch", "/v1/grade", "/v1/tradeoff"):
        assert long > s.budget_s(path) > s.tradeoff_timeout_s, path
    # Body limits: exactly the service's.
    assert re.search(r"^    client_max_body_size 1m;", text, re.M) and s.max_body_bytes == 1024 * 1024
    assert re.search(r"location = /v1/assets \{\s*client_max_body_size 32m;", text) and s.max_upload_bytes == 32 * 1024 * 1024
    # Slow clients: nginx gives a request head the service's own time, and drops an idle
    # connection to a replica before the replica does (so it never reuses a closing one).
    assert float(re.search(r"^    client_header_timeout (\d+)s;", text, re.M).group(1)) == s.header_timeout_s
    upstream = re.search(r"upstream shadeplay \{(.*?)\}", text, re.S).group(1)
    assert float(re.search(r"keepalive_timeout (\d+)s;", upstream).group(1)) < s.keep_alive_s


def test_the_service_answers_within_its_budget(tmp_path):
    """A request that would wait past its route's budget gets the service's JSON 504 at the
    budget (what nginx's longer timeouts rely on), and the service goes on serving."""
    from tests.live import LiveServer

    # One render process; each render sleeps 3 s (under the render timeout, 4 s), so of two
    # sent together the first ends after ~3.1 s and the second would after ~6.2 s: a budget
    # of 4.5 s (above the render timeout, as the settings require) falls between, with more
    # than a second to spare each side for a loaded machine.
    sleep_s, budget = 3.0, 4.5
    server = LiveServer(workers=1, data_dir=tmp_path, render_timeout_s="4",
                        request_timeout_s=str(budget), test_hooks="1", png_cache_bytes="0")
    try:
        assert httpx.post(server.url + "/v1/render", json=SCENE, timeout=30).status_code == 200  # its program compiled
        results: dict[str, tuple[float, httpx.Response]] = {}

        def render(name: str) -> None:
            t0 = time.monotonic()
            r = httpx.post(server.url + "/v1/render", json=SCENE, headers={"X-Shadeplay-Test-Sleep-S": str(sleep_s)}, timeout=30)
            results[name] = (time.monotonic() - t0, r)

        threads = [threading.Thread(target=render, args=(n,)) for n in ("a", "b")]
        for t in threads:
            t.start()
        for t in threads:
            t.join(30)
        statuses = sorted(r.status_code for _, r in results.values())
        assert statuses == [200, 504], statuses
        late_s, late = next(v for v in results.values() if v[1].status_code == 504)
        body = late.json()
        assert body["type"] == "request_timeout" and "SHADEPLAY_REQUEST_TIMEOUT_S" in body["message"] and body["request_id"]
        assert budget <= late_s < budget + 1.5, late_s
        assert late.headers["x-request-id"] == body["request_id"]
        assert httpx.post(server.url + "/v1/render", json=SCENE, timeout=30).status_code == 200
    finally:
        server.stop()


# --- Slow clients against nginx (docs/security.md, "Slow clients and HTTP timeouts") ---

NOISE = ("#version 410 core\nout vec4 fragColor;\n"
         "float h(vec2 p) { return fract(sin(dot(p, vec2(12.9898, 78.233))) * 43758.5453); }\n"
         "void main() { vec2 p = gl_FragCoord.xy; fragColor = vec4(h(p), h(p + 1.0), h(p + 2.0), 1.0); }\n")
# Noise does not compress: a 2048² PNG of it is about 7 MB, more than a loopback socket's
# buffers (4 MiB at most, net.ipv4.tcp_wmem) hold, so nginx must wait for its reader.
LARGE = {"width": 2048, "height": 2048, "shader": {"fragment": NOISE}}
TCP_CLOSE_WAIT, TCP_CLOSE = 8, 7


def _nginx_setting(name: str) -> int:
    from tests.live import ROOT

    text = (ROOT / "docker" / "nginx.conf").read_text()
    return int(re.search(rf"^    {name} (\d+)s?;", text, re.M).group(1))


def _tcp_state(sock) -> int:
    import socket

    return sock.getsockopt(socket.IPPROTO_TCP, socket.TCP_INFO, 1)[0]


def _closed_by_peer(sock) -> bool:
    """The other end closed or reset the connection (read without reading the data)."""
    return _tcp_state(sock) in (TCP_CLOSE_WAIT, TCP_CLOSE)


@pytest.fixture(scope="module")
def proxied(tmp_path_factory):
    """One web replica (one render process) behind docker/nginx.conf."""
    d = tmp_path_factory.mktemp("proxied")
    env = dict(os.environ, SHADEPLAY_ASSET_DIR=str(d / "assets"), SHADEPLAY_JOBS_DB=str(d / "j.db"),
               SHADEPLAY_LOG_LEVEL="WARNING")
    proc, port = web_replica("web", d, env)
    nginx = None
    try:
        wait_ready(proc, port)
        nginx = Nginx(d, [port])
        wait_until(lambda: _answers(nginx.url + "/livez"), 30, "nginx answering")
        yield {"nginx": nginx, "port": port}
    finally:
        if nginx:
            nginx.stop()
        if proc.alive():
            os.killpg(proc.pid, signal.SIGTERM)
        proc.stop()


class _Probe:
    """GET /livez through nginx every 20 ms on a connection of its own, timing each."""

    def __init__(self, url: str) -> None:
        self.client = httpx.Client(timeout=30)
        self.url, self.latencies, self.failures = url, [], []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.stop.is_set():
            t0 = time.monotonic()
            try:
                r = self.client.get(self.url + "/livez")
                if r.status_code != 200:
                    self.failures.append(r.status_code)
            except httpx.HTTPError as exc:
                self.failures.append(repr(exc))
            self.latencies.append(time.monotonic() - t0)
            self.stop.wait(0.02)

    def finish(self) -> dict:
        self.stop.set()
        self.thread.join(30)
        self.client.close()
        return {"requests": len(self.latencies), "max_ms": round(max(self.latencies) * 1e3, 1), "failures": self.failures}


def test_nginx_cuts_a_slowloris_and_a_slow_reader_while_others_are_served(proxied):
    import socket

    nginx = proxied["nginx"]
    header_s, send_s = _nginx_setting("client_header_timeout"), _nginx_setting("send_timeout")
    # The answer is rendered once (the PNG cache then holds it): its full size, for comparison.
    full = httpx.post(nginx.url + "/v1/render", json=LARGE, timeout=120)
    assert full.status_code == 200 and len(full.content) > 6 * 2**20, len(full.content)
    probe = _Probe(nginx.url)

    # A slow reader: asks for the large answer and reads none of it, with a small window.
    reader = socket.socket()
    reader.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    reader.connect(("127.0.0.1", nginx.port))
    body = json.dumps(LARGE).encode()
    reader.sendall(b"POST /v1/render HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                   + f"Content-Length: {len(body)}\r\n\r\n".encode() + body)
    reader_t0 = time.monotonic()
    # A slowloris: a byte of its head every 0.5 s.
    loris = socket.create_connection(("127.0.0.1", nginx.port))
    loris_t0, sent = time.monotonic(), [0]

    def trickle() -> None:
        for byte in b"GET /livez HTTP/1.1\r\nHost: x\r\nX-Slow: " + b"a" * 1000:
            try:
                loris.send(bytes([byte]))
            except OSError:
                return
            sent[0] += 1
            time.sleep(0.5)

    threading.Thread(target=trickle, daemon=True).start()
    try:
        # Meanwhile others are served: the same large answer, read at once, whole.
        again = httpx.post(nginx.url + "/v1/render", json=LARGE, timeout=120)
        assert again.status_code == 200 and again.content == full.content
        loris_s = wait_until(lambda: _closed_by_peer(loris) and time.monotonic() - loris_t0, header_s + 20,
                             "nginx closing the slowloris", poll=0.05)
        reader_s = wait_until(lambda: _closed_by_peer(reader) and time.monotonic() - reader_t0, send_s + 30,
                              "nginx cutting the slow reader", poll=0.05)
    finally:
        loris.close()
        reader.close()
        figures = probe.finish()
    print(f"\nnginx: slowloris ({sent[0]} bytes) closed after {loris_s:.1f} s, slow reader cut after {reader_s:.1f} s; "
          f"/livez meanwhile: {figures}")
    assert loris_s >= header_s * 0.9 and sent[0] > header_s  # it sent all along, and was cut by the deadline
    assert reader_s >= send_s * 0.9
    log = nginx.error_log()
    assert re.search(r"client timed out .* while reading client request (line|headers)", log), log[-2000:]
    assert "while sending to client" in log or "while sending response to client" in log, log[-2000:]
    assert not figures["failures"] and figures["max_ms"] < 1000, figures


def test_nginx_refuses_requests_past_its_per_address_limit_with_a_json_429(proxied):
    import socket

    nginx = proxied["nginx"]
    limit = _nginx_setting("limit_conn shadeplay_per_address")
    # Requests in flight: heads complete, bodies never sent (nginx holds them, not the service).
    held = []
    try:
        for _ in range(limit):
            s = socket.create_connection(("127.0.0.1", nginx.port), timeout=30)
            s.sendall(b"POST /v1/render HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n")
            held.append(s)

        def refused():
            r = httpx.get(nginx.url + "/livez", timeout=30)
            return r if r.status_code == 429 else None

        # The held ones are counted once nginx has read their heads: the next request is refused.
        r = wait_until(refused, 30, "a request past the limit refused", poll=0.05)
        body = r.json()
        assert body["type"] == "too_many_requests" and str(limit) in body["message"] and r.headers["retry-after"] == "1"
        assert body["request_id"] == r.headers["x-request-id"]
    finally:
        for s in held:
            s.close()
    wait_until(lambda: _answers(nginx.url + "/livez"), 30, "served again once they are gone")
