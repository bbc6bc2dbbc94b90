"""The render processes' limits, for real on llvmpipe: memory (the kernel's RLIMIT_DATA and
the pool's RSS watchdog), crashes (retried, never a grade), a student shader that kills
the compiler, a hung idle process, the calibration render, and a failed job that leaves
its process as it found it.

Every case ends with the next ordinary render compared byte for byte with one made before
anything failed.  Waits are on the pool's state (its processes, its restarts), never sleeps.
"""

from __future__ import annotations

import asyncio
import os
import signal
import threading
import time

import pytest

from server.errors import RenderFailed, ShadeplayError
from server.scene.parse import parse_scene
from server.config import Settings
from server.worker.pool import CALIBRATION_SCENE, WorkerPool
from tests.live import LiveServer, process_gone, wait_until

LIMIT_MB = 1500
SMALL = {"width": 48, "height": 40, "lights": [{"type": "spot", "position": [0, 1, 3], "cutoff_deg": 25}]}
# A student's fragment shader of nested #defines, each macro doubling the previous: a few
# hundred bytes that Mesa's preprocessor and compiler expand into millions of nodes
# (depth 20 measured 3.6 GB and 281 s without a limit; depth 21 passes 1500 MiB in ~5 s).
DEPTH = 21
# The 4096² scene of the issue: valid (supersample 2 is 4 × max pixels), 4.8 GB peak RSS unlimited.
HUGE = {"width": 4096, "height": 4096, "msaa": 4, "quality": {"supersample": 2}}
# Small enough to pass the target check against the limit (server/gpu/limits.py), too big
# to render under it: the allocation itself is refused (numpy's MemoryError, measured).
LARGE = {"width": 2560, "height": 2560, "msaa": 4, "quality": {"supersample": 2}}
# Mesa's compiler recurses over a sum's tree: 19,388 terms overflow its 8 MiB stack here.
TERMS = 20_000


def nested_defines(depth: int, salt: str) -> str:
    # ``salt`` keeps Mesa's on-disk shader cache from answering for an earlier run.
    lines = ["#version 410 core", f"// {salt}", "in vec3 v_normal;", "layout(location = 0) out vec4 color;",
             "#define A0 v_normal.x"]
    lines += [f"#define A{i} (A{i - 1}+A{i - 1})" for i in range(1, depth + 1)]
    lines += ["void main(void) {", f"    color = vec4(vec3(A{depth}), 1.0);", "}"]
    return "\n".join(lines) + "\n"


def long_sum(terms: int, salt: str) -> str:
    return (f"#version 410 core\n// {salt}\nin vec3 v_normal;\nlayout(location = 0) out vec4 color;\n"
            "void main(void) {\n    float a = v_normal.x;\n"
            f"    float s = {'+'.join('a' * terms)};\n"  # line 7
            "    color = vec4(vec3(s), 1.0);\n}\n")


def shader_scene(source: str) -> dict:
    return {"width": 32, "height": 32, "shader": {"fragment": source}}


class Pool:
    """A WorkerPool on an event loop of its own thread, so that respawns run between calls."""

    def __init__(self, size: int, **kwargs) -> None:
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self.thread.start()
        self.pool = WorkerPool(size, kwargs.pop("render_timeout_s", 120.0), **kwargs)
        self.run(self.pool.start())

    def run(self, coro, timeout: float = 300):
        return asyncio.run_coroutine_threadsafe(coro, self.loop).result(timeout)

    def render(self, scene, debug=None):
        return self.run(self.pool.render(scene, debug))

    def settled(self) -> set[int]:
        """The pids once every process is back (a replacement spawned and warmed up)."""
        wait_until(lambda: len(self.pool._workers) == self.pool.size and self.pool._idle.idle == self.pool.size,
                   120, "every render process idle")
        return set(self.pool.pids)

    def close(self) -> None:
        self.run(self.pool.close())
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(10)


@pytest.fixture(scope="module")
def limited():
    pool = Pool(2, config={"memory_limit_mb": LIMIT_MB, "asset_dir": os.environ["SHADEPLAY_ASSET_DIR"]})
    before = pool.render(SMALL).png  # the bytes every case compares with
    yield pool, before
    pool.close()


def _memory_422(exc: ShadeplayError) -> None:
    assert exc.status == 422 and exc.type == "render_memory_exceeded", (exc.type, exc.message)
    assert "SHADEPLAY_RENDER_MEMORY_MB" in exc.message and str(LIMIT_MB) in exc.message, exc.message


def test_nested_defines_past_the_limit_are_a_422_and_the_process_is_replaced(limited):
    pool, before = limited
    pids, restarts = pool.settled(), pool.pool.restarts
    with pytest.raises(ShadeplayError) as caught:
        pool.render(shader_scene(nested_defines(DEPTH, f"defines {time.time()}")))
    _memory_422(caught.value)
    assert f"SHADEPLAY_RENDER_MEMORY_MB={LIMIT_MB}" in caught.value.message
    assert caught.value.attempts == 1  # memory is not retried: it would run out again
    after = pool.settled()
    assert pool.pool.restarts == restarts + 1 and len(pids - after) == 1  # its process, and only it
    assert pool.pool.metrics.worker_restarts.labels("memory")._value.get() >= 1
    assert pool.render(SMALL).png == before


def test_the_issue_4096_scene_is_a_422_naming_the_limit(limited):
    pool, before = limited
    pool.settled()
    with pytest.raises(ShadeplayError) as caught:
        pool.render(HUGE)
    _memory_422(caught.value)
    assert pool.render(SMALL).png == before


def test_an_allocation_refused_in_the_process_is_a_422_and_the_process_is_replaced(limited):
    pool, before = limited
    pids, restarts = pool.settled(), pool.pool.restarts
    workers = set(pool.pool._workers)
    with pytest.raises(ShadeplayError) as caught:
        pool.render(LARGE)
    _memory_422(caught.value)
    # The kernel's limit refused it (the process answered), not the watchdog (peak RSS 1.2 GB).
    assert [w.killed_for for w in workers if w.process.pid not in pool.pool.pids] == [None]
    after = pool.settled()
    assert pool.pool.restarts == restarts + 1 and len(pids - after) == 1
    assert pool.render(SMALL).png == before


def test_the_watchdog_kills_a_process_past_the_limit_and_that_is_a_422(limited):
    """The watchdog on its own: its limit lowered under the kernel's, so that it acts first."""
    pool, before = limited
    pids, restarts = pool.settled(), pool.pool.restarts
    workers = set(pool.pool._workers)
    watchdog = pool.pool._watchdog
    watchdog.limit = 700 * 1024 * 1024
    try:
        with pytest.raises(ShadeplayError) as caught:
            pool.render(shader_scene(nested_defines(DEPTH, f"watchdog {time.time()}")))
    finally:
        watchdog.limit = LIMIT_MB * 1024 * 1024
    _memory_422(caught.value)
    assert [w.killed_for for w in workers if w.process.pid not in pool.pool.pids] == ["memory"]
    after = pool.settled()
    assert pool.pool.restarts == restarts + 1 and len(pids - after) == 1
    assert pool.render(SMALL).png == before


def test_a_crash_is_retried_on_another_process(limited):
    pool, before = limited
    restarts = pool.pool.restarts
    pool.settled()
    out = pool.render(SMALL, debug={"crash": 1})  # the first attempt's process dies
    assert out.meta["attempts"] == 2 and out.png == before
    assert pool.pool.restarts == restarts + 1
    assert pool.render(SMALL).meta["attempts"] == 1


def test_a_crash_on_every_attempt_is_an_infrastructure_failure_with_its_attempts(limited):
    pool, before = limited
    pool.settled()
    restarts = pool.pool.restarts
    with pytest.raises(RenderFailed) as caught:
        pool.render(SMALL, debug={"crash": True})
    assert caught.value.attempts == pool.pool.crash_retries + 1 == 3
    assert "infrastructure failure" in str(caught.value) and "3 attempts" in str(caught.value)
    assert pool.pool.restarts == restarts + 3
    pool.settled()
    assert pool.render(SMALL).png == before


def test_a_process_killed_while_starting_is_replaced_all_the_same(limited):
    pool, before = limited
    pool.settled()
    restarts = pool.pool.restarts
    pool.render(SMALL, debug={"crash": 1})  # a replacement starts...
    starting = wait_until(lambda: [w for w in list(pool.pool._workers) if w.calibration is None and w.process.pid],
                          60, "a replacement starting")[0]
    os.kill(starting.process.pid, signal.SIGKILL)  # ...and is killed before it is ready
    pids = pool.settled()  # the pool is whole again: its respawn was tried again
    assert starting.process.pid not in pids and pool.pool.restarts == restarts + 1
    assert pool.pool.metrics.workers_ready._value.get() == pool.pool.size
    assert pool.render(SMALL).png == before


def _pair(settings: Settings, **debug) -> dict:
    scene = parse_scene(dict(SMALL), settings)
    return {"reference": {"scene": scene}, "submission": parse_scene(dict(SMALL, lighting="blinn_phong"), settings),
            "metric": "max_abs", "threshold": 1.0, "tolerance": 0.0, **({"debug": debug} if debug else {})}


def test_grade_pairs_carry_their_attempts(limited):
    pool, _ = limited
    pool.settled()
    settings = Settings()
    graded = pool.run(pool.pool.grade_pair(_pair(settings)))
    assert graded["attempts"] == 1 and "max_abs" in graded
    with pytest.raises(RenderFailed) as caught:
        pool.run(pool.pool.grade_pair(_pair(settings, crash=True)))
    assert caught.value.attempts == 3


def test_a_student_shader_that_kills_the_compiler_is_a_422_naming_its_line(limited):
    pool, before = limited
    pids, restarts = pool.settled(), pool.pool.restarts
    with pytest.raises(ShadeplayError) as caught:
        pool.render(shader_scene(long_sum(TERMS, f"sum {time.time()}")))
    exc = caught.value
    assert exc.status == 422 and exc.type == "shader_compiler_crashed", exc.message
    assert exc.message.startswith("the GLSL compiler crashed on your shader; simplify the expression at line 7")
    assert exc.errors[0]["line"] == 7 and exc.errors[0]["stage"] == "fragment" and exc.loc == ["shader", "fragment"]
    assert exc.attempts == 2  # retried once on another process: the second death is the shader's
    after = pool.settled()
    assert pool.pool.restarts == restarts + 2 and pids - after  # both processes it ran on replaced
    assert pool.render(SMALL).png == before


def test_calibration_is_the_slowest_process_and_no_render_counted(limited):
    pool, _ = limited
    pool.settled()
    cal = pool.pool.calibration
    assert cal["pixels"] == CALIBRATION_SCENE["width"] * CALIBRATION_SCENE["height"] == 65536
    per_process = [w.calibration["job_ms"] for w in pool.pool._workers]
    assert cal["job_ms"] == max(per_process) > 0 and cal["warmup_job_ms"] > 0
    assert {"compile", "draw", "readback", "encode"} <= set(cal["timings_ms"])


def test_calibration_renders_do_not_count_as_renders():
    pool = Pool(1)
    try:
        assert pool.pool.rendered == 1  # the warm-up only: /readyz reads this
        assert pool.pool.calibration["pixels"] == 65536
    finally:
        pool.close()


def test_failed_jobs_leave_their_process_as_they_found_it(limited):
    pool, before = limited
    pids = pool.settled()
    bad = "#version 410 core\nlayout(location = 0) out vec4 color;\nvoid main(void) { color = vec4(nope); }\n"
    for _ in range(pool.pool.size):  # each process takes one of each
        with pytest.raises(ShadeplayError) as caught:
            pool.render(shader_scene(bad))
        assert caught.value.type == "shader_compile_error"
        with pytest.raises(RenderFailed):  # an internal error: a scene dict the process cannot read
            pool.render({"width": "wide"})
    assert pool.settled() == pids  # none replaced: the probe after each failure drew its first pixels
    assert {pool.render(SMALL).png for _ in range(2 * pool.pool.size)} == {before}


# A hung idle process (SIGSTOP) on a live service: the ping finds it before any job is sent.


def _healthz(server: LiveServer) -> dict:
    return server.client.get("/healthz").json()


def test_a_stopped_idle_process_is_replaced_before_a_job_reaches_it():
    server = LiveServer(workers=2, png_cache_bytes="0", render_timeout_s="20", request_timeout_s="60")
    try:
        before = server.client.post("/v1/render", json=SMALL).content
        health = _healthz(server)
        stopped, restarts = health["worker_pids"][0], health["restarts"]
        os.kill(stopped, signal.SIGSTOP)
        codes = [server.client.post("/v1/render", json=dict(SMALL, width=48 + i)).status_code for i in range(6)]
        assert codes == [200] * 6  # no 504: the stopped process never got a job
        wait_until(lambda: _healthz(server)["restarts"] == restarts + 1, 120, "the stopped process replaced")
        wait_until(lambda: process_gone(stopped), 60, "the stopped process gone")
        wait_until(lambda: len(_healthz(server)["worker_pids"]) == 2, 120, "two render processes again")
        assert stopped not in _healthz(server)["worker_pids"]
        assert 'shadeplay_worker_restarts_total{reason="hang"} 1.0' in server.client.get("/metrics").text
        assert server.client.post("/v1/render", json=SMALL).content == before
    finally:
        server.stop()


def test_render_processes_run_below_the_web_process(limited):
    """A render never takes the core the event loop needs: each render process runs at
    RENDER_NICENESS above this process (the web process's place in the pool's tests)."""
    from server.worker.launch import RENDER_NICENESS

    pool, _ = limited
    mine = os.getpriority(os.PRIO_PROCESS, 0)
    for pid in pool.settled():
        assert os.getpriority(os.PRIO_PROCESS, pid) == min(19, mine + RENDER_NICENESS), pid


def test_a_shader_the_compiler_crashed_on_is_answered_at_once_when_sent_again(limited):
    """The same crashing source again costs no process: the pool remembers it."""
    pool, before = limited
    scene = shader_scene(long_sum(TERMS, f"again {time.time()}"))
    with pytest.raises(ShadeplayError):
        pool.render(scene)
    pids, restarts = pool.settled(), pool.pool.restarts
    with pytest.raises(ShadeplayError) as caught:
        pool.render(scene)
    assert caught.value.type == "shader_compiler_crashed" and caught.value.attempts == 0
    assert pool.pool.restarts == restarts and pool.settled() == pids
    assert pool.render(SMALL).png == before


def test_the_watchdog_samples_a_job_from_its_start(limited):
    """A job is sampled from the moment it is sent: a 0.3 s job started on an idle pool has
    its data size seen (before, the watchdog, woken before the job was marked busy, slept
    on for a second and never saw it)."""
    pool, _ = limited
    pool.settled()
    for w in pool.pool._workers:
        w.peak_data = 0
    pool.render(SMALL, debug={"sleep_s": 0.3})
    assert any(w.peak_data > 0 for w in pool.pool._workers), [w.peak_data for w in pool.pool._workers]


def test_a_cancelled_job_gives_its_process_back(limited):
    """A request cancelled mid-job (a streamed batch whose client went away) leaves the job
    to finish and its process goes back to the idle queue: none lost from the pool, none
    killed (before, the process was never handed back and the pool shrank for good)."""
    pool, before = limited
    pids, restarts = pool.settled(), pool.pool.restarts
    job = asyncio.run_coroutine_threadsafe(pool.pool.render(SMALL, {"sleep_s": 0.5}), pool.loop)
    wait_until(lambda: pool.pool._idle.idle < pool.pool.size, 30, "the job handed to a process")
    job.cancel()
    assert pool.settled() == pids and pool.pool.restarts == restarts
    assert pool.render(SMALL).png == before
