"""The worker pool's hand-off: a job sent to a render process that has already died never
started, so it is told apart from one that died during the job; a process that does not
answer a ping never gets the job; a job handed to a busy process (the lookahead) is in its
pipe before the one ahead is answered, gets its own reply, and is displaced, never sent
again there, when the one ahead fails.  And, without GL, the pieces of the pool's limits: the
line a compiler crash points at, the attempts a failure carries."""

from __future__ import annotations

import multiprocessing as mp
from concurrent.futures import ThreadPoolExecutor

import pytest

from server.errors import RenderFailed
from server.protocol import Bake, Done, Failed, GradePair, Ping, Render, memory_exceeded
from server.scene.schema import Scene
from server.worker.compiler_crash import busiest_line, compiler_crashed, job_sources
from server.worker.pool import _Displaced, _Gone, _Hung, _numbered, _Worker


def _worker():
    worker = object.__new__(_Worker)  # no process: only the pipe matters here
    worker.conn, peer = mp.get_context("spawn").Pipe(duplex=True)
    return worker, peer


def test_a_job_sent_to_a_dead_process_is_gone_not_failed():
    worker, peer = _worker()
    peer.close()  # what a killed process leaves behind
    with pytest.raises(_Gone):
        worker.call(Render(Scene()), timeout=1.0)


def test_a_process_that_does_not_answer_a_ping_is_hung_and_gets_no_job():
    worker, peer = _worker()  # the peer never answers: a stopped process
    with pytest.raises(_Hung):
        worker.call(Render(Scene()), timeout=1.0, ping_s=0.05)
    assert peer.recv() == Ping() and not peer.poll(0)  # the job itself was never sent


def test_a_ping_to_a_dead_process_is_gone():
    worker, peer = _worker()
    peer.close()
    with pytest.raises(_Gone):
        worker.ping(1.0)


def _two_in_the_pipe(timeout: float = 30.0):
    """Two jobs handed to one process in turn, each on a thread of its own, as the pool
    does: (worker, peer, the two calls' futures, the jobs)."""
    worker, peer = _worker()
    worker.job, worker.busy, worker.wake = 0, False, None  # what the watchdog reads
    first, second = worker.reserve(0.01), worker.reserve(0.01)
    assert second.ahead is first
    jobs = Render(Scene.model_validate({"width": 8})), Render(Scene.model_validate({"width": 9}))
    threads = ThreadPoolExecutor(2)
    calls = [threads.submit(worker.call, job, timeout, None, turn) for job, turn in zip(jobs, (first, second))]
    threads.shutdown(wait=False)
    return worker, peer, calls, jobs


def _received(peer):
    assert peer.poll(30), "nothing was sent"
    return peer.recv()


def test_a_job_behind_another_is_sent_at_once_and_gets_its_own_reply():
    _, peer, calls, jobs = _two_in_the_pipe()
    # Both in the pipe before either is answered, in the order they were handed out.
    assert _received(peer) == jobs[0] and _received(peer) == jobs[1]
    peer.send(Done("first", 1.0))
    peer.send(Done("second", 2.0))
    assert calls[0].result(30).result == "first" and calls[1].result(30).result == "second"


def test_a_job_behind_one_that_outlived_its_timeout_is_displaced():
    _, _peer, calls, _ = _two_in_the_pipe(timeout=0.2)  # the peer (kept open) never answers: a hung job
    with pytest.raises(TimeoutError):
        calls[0].result(30)
    with pytest.raises(_Displaced):  # never started there: the pool hands it to another process
        calls[1].result(30)


def test_a_job_behind_a_failure_that_asks_for_a_new_process_is_displaced():
    worker, peer, calls, jobs = _two_in_the_pipe()
    assert _received(peer) == jobs[0]
    peer.send(Failed("render_memory_exceeded", "out of memory", replace=True))
    assert calls[0].result(30).replace
    with pytest.raises(_Displaced):
        calls[1].result(30)
    # And the next job handed to it is displaced at once: the process is being replaced.
    with pytest.raises(_Displaced):
        worker.call(jobs[0], 1.0, None, worker.reserve(0.01))


def test_a_job_behind_a_sound_reply_runs_after_it():
    worker, peer, calls, jobs = _two_in_the_pipe()
    assert _received(peer) == jobs[0] and _received(peer) == jobs[1]
    peer.send(Failed("validation_error", "a project error: the process is sound"))
    assert not calls[0].result(30).replace
    peer.send(Done("second", 2.0))
    assert calls[1].result(30).result == "second"
    assert worker.reserve(0.01).ahead is None  # both answered: the process is idle again


def test_the_busiest_line_is_the_one_with_most_operators_comments_aside():
    source = "#version 410 core\n// a+b+c+d+e+f+g\nvoid main() {\n  float s = a*b + c;\n  /* x+y+z+w+q+r */ float t = a+b;\n}\n"
    assert busiest_line(source) == (4, 3)
    assert busiest_line("x = a+b+c;\n/* a\n+b+c+d+e */\ny = a+b+c+d;\n") == (4, 4)  # lines counted through comments
    assert busiest_line("a==b && c<=d\n") == (1, 3)  # a two-character operator counts once


def test_a_compiler_crash_names_the_stage_and_line_of_the_longest_expression():
    sources = {"vertex": "void main() {\n gl_Position = vec4(a+b);\n}\n",
               "fragment": "out vec4 c;\nvoid main() {\n float s = a+a+a+a+a;\n c = vec4(s);\n}\n"}
    exc = compiler_crashed(sources, attempts=2)
    assert exc.status == 422 and exc.type == "shader_compiler_crashed" and exc.attempts == 2
    assert exc.message.startswith("the GLSL compiler crashed on your shader; simplify the expression at line 3")
    assert exc.errors[0] == {"stage": "fragment", "line": 3, "column": 1, "message": exc.message}


def test_student_sources_of_renders_and_grade_pairs():
    shader = {"fragment": "void main() {}"}
    scene = Scene.model_validate({"shader": shader})
    assert job_sources(Render(scene)) == {"fragment": "void main() {}"}
    assert job_sources(Render(Scene.model_validate({"width": 8}))) == {}
    pair = GradePair({"image": "sha256:x"}, scene, "flip", 0.01, 2)
    assert job_sources(pair) == shader
    assert job_sources(Bake(scene, 64)) == {}


def test_failures_carry_attempts_and_the_memory_limit():
    assert RenderFailed("x").attempts == 1 and RenderFailed("x", attempts=3).attempts == 3
    exc = memory_exceeded(1500)
    assert exc.status == 422 and exc.type == "render_memory_exceeded"
    assert "SHADEPLAY_RENDER_MEMORY_MB=1500" in exc.message and "1500 MiB" in exc.message


def test_only_a_renders_test_hooks_learn_the_attempt():
    scene = Scene()
    assert _numbered(Render(scene, {"crash": 1}), 2) == Render(scene, {"crash": 1, "attempt": 2})
    assert _numbered(Render(scene), 2) == Render(scene)
    pair = GradePair({"scene": scene}, None, "flip", 0.01, 2, {"crash": True})
    assert _numbered(pair, 2) == pair
