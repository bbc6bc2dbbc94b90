"""The pool's lookahead, for real on llvmpipe, on one render process so that every job
after the first is handed to it while it is busy (server/worker/pool.py, "Lookahead"):

* a job waiting in a pipe counts as queued, not in flight, in the gauges and against
  SHADEPLAY_MAX_QUEUE;
* the jobs waiting in its pipe are answered in the order they were handed out, each with
  its own image, and one that follows a failed job is drawn by a process as sound as it
  was (the same bytes as before anything failed);
* a job behind one that outlives the render timeout is not part of the 504: it never
  started there, so it is rendered by the replacement, on its first attempt;
* a job behind one whose process dies is not counted as an attempt of its own: only the
  job that killed the process is retried;
* between identities (tokens) there is none: each job waits for an idle process in the
  fair share's turn, as before.

Jobs are ordered by the test hook's sleep inside the render process (what holds a job on
the process while the next is handed to it), and the pool's own counters say what
happened; nothing waits on a sleep of the test's own.
"""

from __future__ import annotations

import asyncio
import os

import pytest

from server.auth.identity import Identity, asking
from server.errors import ShadeplayError
from tests.live import wait_until
from tests.robustness.test_render_limits import SMALL, Pool, shader_scene

BROKEN = shader_scene("#version 410 core\nlayout(location = 0) out vec4 color;\nvoid main() { color = nonsense; }\n")


@pytest.fixture(scope="module")
def one():
    pool = Pool(1, config={"asset_dir": os.environ["SHADEPLAY_ASSET_DIR"]}, render_timeout_s=10.0)
    before = pool.render(SMALL).png
    yield pool, before
    pool.close()


def _in_turn(pool: Pool, *jobs: tuple, names: tuple[str, ...] = ()) -> tuple[list, list[int]]:
    """The jobs sent together, by ``names``' students if given (else the local user):
    their outcomes (a RenderOutput or the exception), and the order (by index) in which
    they were answered."""
    answered: list[int] = []

    async def all_of():
        async def one(i, scene, debug):
            if names:
                asking.set(Identity(names[i], "student"))  # this task's own context
            try:
                return await pool.pool.render(scene, debug)
            finally:
                answered.append(i)
        return await asyncio.gather(*(one(i, *job) for i, job in enumerate(jobs)), return_exceptions=True)

    return pool.run(all_of()), answered


def test_a_job_in_a_pipe_is_queued_not_in_flight(one):
    pool, before = one
    pool.settled()
    lookaheads, metrics = pool.pool.lookaheads, pool.pool.metrics
    gauges = lambda: (metrics.in_flight._value.get(), metrics.queue_depth._value.get(), pool.pool.waiting)
    jobs = [asyncio.run_coroutine_threadsafe(pool.pool.render(SMALL, debug), pool.loop)
            for debug in ({"sleep_s": 1.0}, None)]
    # One rendering and one waiting (in the pipe), while the first sleeps a second.
    wait_until(lambda: gauges() == (1, 1, 1), 30, "one job in flight and one queued")
    assert pool.pool.lookaheads == lookaheads + 1
    assert [j.result(60).png for j in jobs] == [before, before]
    wait_until(lambda: gauges() == (0, 0, 0), 60, "the gauges back to nothing")


def test_jobs_in_the_pipe_are_answered_in_turn_and_a_failure_leaves_the_process_sound(one):
    pool, before = one
    pids, restarts, lookaheads = pool.settled(), pool.pool.restarts, pool.pool.lookaheads
    # The first holds the process while the second is handed to it; the second (a shader
    # that does not compile) holds it while the third is.
    out, answered = _in_turn(pool, (SMALL, {"sleep_s": 0.5}), (BROKEN, {"sleep_s": 1.0}), (SMALL, None))
    assert pool.pool.lookaheads == lookaheads + 2  # each of the last two waited in the pipe
    assert answered == [0, 1, 2]
    assert out[0].png == before and out[2].png == before  # drawn after the failure as before it
    assert isinstance(out[1], ShadeplayError) and out[1].type == "shader_compile_error", out[1]
    assert [o.meta["attempts"] for o in (out[0], out[2])] == [1, 1]
    assert pool.pool.restarts == restarts and pool.settled() == pids


def test_a_job_behind_one_that_times_out_is_rendered_by_the_replacement(one):
    pool, before = one
    pids, restarts, lookaheads = pool.settled(), pool.pool.restarts, pool.pool.lookaheads
    timeouts = pool.pool.metrics.worker_restarts.labels("timeout")._value.get()
    out, _ = _in_turn(pool, (SMALL, {"sleep_s": 60.0}), (SMALL, None))
    assert pool.pool.lookaheads == lookaheads + 1
    assert isinstance(out[0], ShadeplayError) and out[0].type == "render_timeout", out[0]
    assert out[1].png == before and out[1].meta["attempts"] == 1  # not part of the 504
    assert pool.pool.restarts == restarts + 1  # the hung job's process, once
    assert pool.pool.metrics.worker_restarts.labels("timeout")._value.get() == timeouts + 1
    assert not pids & pool.settled()


def test_a_job_behind_a_crash_is_not_an_attempt_of_its_own(one):
    pool, before = one
    pids, restarts, lookaheads = pool.settled(), pool.pool.restarts, pool.pool.lookaheads
    crashes = pool.pool.metrics.worker_restarts.labels("crash")._value.get()
    # The first dies on its first attempt only (the pool retries it on the replacement).
    out, _ = _in_turn(pool, (SMALL, {"crash": 1}), (SMALL, None))
    assert pool.pool.lookaheads >= lookaheads + 1  # (and again on the replacement, either behind the other)
    assert out[0].png == before and out[0].meta["attempts"] == 2
    assert out[1].png == before and out[1].meta["attempts"] == 1
    assert pool.pool.restarts == restarts + 1
    assert pool.pool.metrics.worker_restarts.labels("crash")._value.get() == crashes + 1
    assert not pids & pool.settled()


def test_jobs_of_students_wait_for_an_idle_process_in_turn(one):
    pool, before = one
    pool.settled()
    lookaheads = pool.pool.lookaheads
    out, answered = _in_turn(pool, (SMALL, {"sleep_s": 0.5}), (SMALL, None), (SMALL, None),
                             names=("alice", "alice", "bob"))
    assert pool.pool.lookaheads == lookaheads  # none handed to a busy process
    assert answered == [0, 2, 1]  # bob, who had no turn, before alice's second
    assert all(o.png == before for o in out)
