"""Render processes started with ``spawn``, one EGL context each, fed one job at a time.

A job that runs past the timeout is killed with its process, and a fresh process takes
its place; so does a process that dies.  Either way the other workers keep serving.
Jobs wait for a free process in bounded queues, one per identity, and processes go to
identities in turn (server/worker/fair_share.py): past ``max_queue`` waiting jobs in all
the next is refused at once (503 with Retry-After) instead of piling up in memory, and past
``max_waiting`` of one identity's, that identity's (429 rate_limited).  Whose job it is
comes from :data:`server.auth.identity.asking`, set where the request was identified (and
by the job runner for an async grade's owner); none is the local user.

The limits of a render process (docs/reliability.md, "Render processes: memory, crashes
and hangs"):

* memory: each process runs under ``config["memory_limit_mb"]`` (its RLIMIT_DATA,
  server/worker/launch.py), and a watchdog thread here samples the RSS of busy processes
  and kills one past the limit.  A job that runs out is a 422 render_memory_exceeded and
  its process is replaced;
* crashes: a job whose process dies is retried on another process up to ``crash_retries``
  more times, then a RenderFailed carrying ``attempts``; a job with a student shader is
  retried once, and dying twice is the shader's (422 shader_compiler_crashed);
* hangs: each idle process is pinged as a job takes it; one that does not answer within
  ``ping_timeout_s`` is replaced before the job is sent.

Lookahead: while every process is busy and jobs wait, a process running a short job
(estimated at most fair_share.SHORT_JOB_S) is offered once more, so that the next job in
turn waits in its pipe and starts the moment the one ahead is answered, not after a round
trip through the event loop; only while every job is the fair share's exempt local
user's (SHADEPLAY_AUTH=off), since between identities a job in a pipe would be committed
before its turn.  Measured (bench/throughput.py, 2 cores, 256²): 2 processes served 1.14x
the renders a second (1.26x with LP_NUM_THREADS=1), 82-85% of the CPU bound instead of
72%; at 512², 1.08x.  The process still runs one job at a time, in the order the pool
handed them out (:class:`_Turn`), so nothing of a job leaves it otherwise; a job waiting
behind one that failed or outlived its timeout never started: it is displaced to the next
process in turn, not counted as an attempt.

Jobs and replies are server/protocol.py's dataclasses.  The pool never imports the render
side: each process is spawned on server/worker/launch.py's ``render_process``, which
imports the render side's entry point by its module name in the child only.
"""

from __future__ import annotations

import asyncio
import hashlib
import json
import logging
import math
import multiprocessing as mp
import os
import signal
import threading
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Any, NoReturn

from server.admission import Speed, job_estimate_s
from server.auth.identity import asking
from server.errors import RenderFailed, ShadeplayError
from server.lru import LRU
from server.metrics import Metrics
from server.quality.tradeoff import answer
from server.protocol import (
    Bake, BakeResult, Done, Failed, GradePair, Info, Job, MiB, Ping, Ready, Render, RenderResult, Stop, TradeoffReference,
    TradeoffSetting,
    memory_exceeded,
)
from server.scene.schema import Scene
from server.worker.compiler_crash import compiler_crashed, job_sources
from server.worker.fair_share import SHORT_JOB_S, FairShare
from server.worker.launch import render_process

log = logging.getLogger("shadeplay.pool")

# Spawn, not fork: a forked child would inherit the parent's threads and locks, and a GL
# context must never be shared across a fork.
_MP = mp.get_context("spawn")
STARTUP_TIMEOUT_S = 120.0
# Rendered by each new process before it serves: compiles and JIT-links the default
# program, and proves the context draws (what /readyz waits for).
WARMUP_SCENE = {"width": 16, "height": 16, "msaa": 0}
# Then each new process renders this once, and the pool keeps its time: what one pixel
# costs on this machine (WorkerPool.calibration, read by admission by cost).
CALIBRATION_SCENE = {"width": 256, "height": 256, "msaa": 0}
# The watchdog's sampling period for busy processes' memory (a read of /proc/PID/statm
# is ~15 µs): llvmpipe and Mesa's compiler were measured growing at up to ~250 MB/s, so a
# process gets at most ~5 MB past its limit before it is killed.
WATCHDOG_PERIOD_S = 0.02
# A process that dies during a job after its data size reached this share of the limit
# died of memory: with RLIMIT_DATA an allocation refused inside C code (Mesa's compiler)
# ends in SIGSEGV, not in an error; measured (nested #defines under 1500 MiB), the last
# sample before the death was at the limit itself.  A doubling buffer refused at half the
# limit would pass 0.5; 0.75 keeps the deaths of smaller processes what they are, crashes.
NEAR_LIMIT = 0.75


class _Gone(Exception):
    """A render process that had died before it was handed a job."""


class _Hung(Exception):
    """A render process that did not answer a ping: the job was not sent to it."""


class _Died(Exception):
    """A render process that died during a job (EOF on its pipe)."""


class _Displaced(Exception):
    """A job waiting in a process's pipe behind one that ended without a sound reply (the
    process is being replaced): it never started there."""


class _Turn:
    """One job's place in its process's pipe.  Made on the event loop as the job is handed
    out, so that jobs are sent, and their replies read, in that order; set by the job's own
    thread."""

    def __init__(self, ahead: _Turn | None, cost_s: float) -> None:
        self.ahead, self.cost_s = ahead, cost_s  # ahead: the job before it, still in the process
        self.sent = threading.Event()  # the job is in the pipe, or it never will be
        self.done = threading.Event()  # its reply has been read, or none will be
        self.sound = False  # (set before done) its reply came, and the process takes the next
        self.started: float | None = None  # when the process could start it (the one ahead answered)
        self.counted: bool | None = None  # the event loop's: in a pipe (False), in flight (True), over


class _Worker:
    # The event loop's own accounting (class defaults: test_pool.py makes bare workers):
    # the last job handed to it, the jobs handed to it and not yet over (1, or 2 with one
    # waiting in its pipe), and its places in the fair share's idle queue.
    turn: _Turn | None = None
    handed = 0
    offered = 0

    def __init__(self, index: int, config: dict) -> None:
        self.index = index
        self.conn, child = _MP.Pipe(duplex=True)
        self.process = _MP.Process(
            target=render_process, args=(child, config), name=f"shadeplay-render-{index}", daemon=True
        )
        self.started = time.perf_counter()
        self.process.start()
        child.close()
        self.info: dict | None = None
        self.warmup: dict | None = None  # the warm-up render's meta (job_ms, timings_ms)
        self.calibration: dict | None = None  # CALIBRATION_SCENE's
        # Set by the watchdog (another thread): the job's largest data size seen, and
        # "memory" once it killed the process for its RSS.
        self.busy = False
        self.peak_data = 0
        self.killed_for: str | None = None
        self.job = 0  # jobs handed to it: the watchdog's kill names the one it sampled
        self.wake: threading.Event | None = None  # the watchdog's, set as each job starts

    def wait_ready(self) -> dict:
        if not self.conn.poll(STARTUP_TIMEOUT_S):
            raise RenderFailed("a render process did not start in time")
        try:
            message = self.conn.recv()
        except (EOFError, OSError):
            self.process.join(5)
            raise RenderFailed(f"a render process ended while starting (exit code {self.process.exitcode})") from None
        if not isinstance(message, Ready):
            raise RenderFailed(f"a render process could not create its GL context: {message.reason}")
        self.info = message.info
        self.warmup = self._first("warm-up", WARMUP_SCENE)
        self.calibration = self._first("calibration", CALIBRATION_SCENE)
        return self.info

    def _first(self, what: str, scene: dict) -> dict:
        try:
            reply = self.call(Render(scene), STARTUP_TIMEOUT_S)
        except (_Gone, _Died, TimeoutError):
            reply = "died"
        if not isinstance(reply, Done):
            raise RenderFailed(f"a new render process failed its {what} render: {reply}")
        return {"job_ms": reply.job_ms, "timings_ms": dict(reply.result.meta["timings_ms"])}

    def _send(self, job: Job) -> None:
        try:
            self.conn.send(job)
        except (BrokenPipeError, ConnectionResetError):
            raise _Gone from None  # it died before the job: the job never started

    def ping(self, timeout: float) -> None:
        """A reply within ``timeout``, else _Hung (or _Gone: it had died)."""
        self._send(Ping())
        try:
            if not self.conn.poll(timeout):
                raise _Hung
            self.conn.recv()
        except (EOFError, OSError):
            raise _Gone from None

    def reserve(self, cost_s: float) -> _Turn:
        """The next job's place (on the event loop, as the job is handed out): behind the
        last one handed out unless that one was answered soundly (one that failed leaves
        the process to be replaced: the next job is displaced)."""
        last = self.turn
        idle = last is None or (last.done.is_set() and last.sound)
        self.turn = _Turn(None if idle else last, cost_s)
        return self.turn

    def call(self, job: Job, timeout: float, ping_s: float | None = None, turn: _Turn | None = None) -> Done | Failed:
        """The job's reply; ``ping_s``: first a ping when the process is idle, so that a hung
        process never gets it (one with a job ahead has that job's timeout); ``turn``: its
        place (:meth:`reserve`), else the process's next."""
        turn = turn or self.reserve(0.0)
        try:
            return self._take(job, timeout, ping_s, turn)
        finally:
            turn.sent.set()
            turn.done.set()

    def _take(self, job: Job, timeout: float, ping_s: float | None, turn: _Turn) -> Done | Failed:
        ahead = turn.ahead
        if ahead is not None:
            ahead.sent.wait()  # sent in turn: the replies come back in that order
            if ahead.done.is_set():
                if not ahead.sound:
                    raise _Displaced
                ahead = None  # answered already: the process is idle
        if ahead is None:
            if ping_s is not None:
                self.ping(ping_s)
            self._send(job)
        else:
            try:
                self._send(job)
            except (_Gone, OSError):
                ahead.done.wait()  # the one ahead found the process dead, or is being killed with it
                raise _Displaced from None
        turn.sent.set()
        if ahead is not None:
            ahead.done.wait()
            if not ahead.sound:
                raise _Displaced
        turn.started = time.perf_counter()
        reply = self._reply(timeout)
        turn.sound = not (isinstance(reply, Failed) and reply.replace)
        return reply

    def _reply(self, timeout: float) -> Done | Failed:
        self.peak_data, self.killed_for = 0, None
        self.job += 1
        self.busy = True
        if self.wake is not None:
            self.wake.set()  # after busy: the watchdog samples this job from its start
        try:
            if not self.conn.poll(timeout):
                raise TimeoutError
            return self.conn.recv()
        except TimeoutError:
            raise  # an OSError too: not a death, the caller's render_timeout
        except (EOFError, OSError):
            raise _Died from None
        finally:
            self.busy = False

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(timeout=5)
        self.conn.close()


class _Watchdog(threading.Thread):
    """Samples the memory of busy render processes; kills one whose RSS passes the limit
    (the RLIMIT_DATA in the process does not count shared mappings)."""

    def __init__(self, workers: set[_Worker], limit_bytes: int) -> None:
        super().__init__(name="shadeplay-memory-watchdog", daemon=True)
        self.workers, self.limit = workers, limit_bytes
        self.page = os.sysconf("SC_PAGE_SIZE")
        self.wake = threading.Event()  # set when a job starts
        self.stopping = False

    def run(self) -> None:
        while not self.stopping:
            self.wake.clear()  # before looking: a job that starts after this wakes the wait
            busy = [w for w in list(self.workers) if w.busy]
            if not busy:
                self.wake.wait(1.0)
                continue
            for worker in busy:
                self._sample(worker)
            time.sleep(WATCHDOG_PERIOD_S)

    def _sample(self, worker: _Worker) -> None:
        job = worker.job  # the kill below is for this job only, not one that began since
        try:
            with open(f"/proc/{worker.process.pid}/statm") as f:
                fields = f.read().split()
        except OSError:
            return  # gone: the pool sees it
        rss, data = int(fields[1]) * self.page, int(fields[5]) * self.page
        worker.peak_data = max(worker.peak_data, data)
        if rss > self.limit and worker.busy and worker.job == job:
            log.warning("render process %d: RSS %d MiB past the limit of %d MiB: killing it",
                        worker.index, rss // MiB, self.limit // MiB)
            worker.killed_for = "memory"
            try:
                os.kill(worker.process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


@dataclass
class RenderOutput:
    png: bytes  # the image in the format asked for (PNG unless told otherwise)
    meta: dict[str, Any]
    queue_ms: float
    ipc_ms: float = 0.0  # the round trip to the render process less the job's own time


def _sources_key(sources: dict[str, str]) -> str:
    return hashlib.sha256(json.dumps(sources, sort_keys=True).encode()).hexdigest()


def _numbered(job: Job, attempt: int) -> Job:
    """A render's test hooks (debug) told which attempt this is, for the "crash": N hook."""
    if isinstance(job, Render) and job.debug:
        return replace(job, debug=dict(job.debug, attempt=attempt))
    return job


def _raise(reply: Failed, attempts: int) -> NoReturn:
    """A render process's ``Failed`` as the project error."""
    if reply.type == "internal_error":
        raise RenderFailed(reply.message, attempts=attempts)
    exc = ShadeplayError(reply.type, reply.message, errors=reply.errors, loc=reply.loc)
    exc.attempts = attempts  # read by grading, as a RenderFailed's
    raise exc


class WorkerPool:
    def __init__(
        self, size: int, render_timeout_s: float, max_queue: int = 64, metrics: Metrics | None = None,
        config: dict | None = None, crash_retries: int = 2, ping_timeout_s: float = 2.0,
        max_waiting: int = 16, budget_s: float = 0.0,
    ) -> None:
        """``config``: handed to each render process: ``asset_dir``, ``memory_limit_mb``.
        ``max_waiting`` and ``budget_s`` (render seconds a minute; 0: none): each identity's
        limits (server/worker/fair_share.py)."""
        self.size = size
        self.config = config or {}
        self.render_timeout_s = render_timeout_s
        self.max_queue = max_queue
        self.crash_retries = crash_retries
        self.ping_timeout_s = ping_timeout_s
        self.memory_limit_mb: int | None = self.config.get("memory_limit_mb")
        self.metrics = metrics or Metrics()
        # A thread per job a process holds (two with lookahead), and two for starts.
        self._executor = ThreadPoolExecutor(max_workers=2 * size + 2, thread_name_prefix="shadeplay-pool")
        # The idle processes and the identities' queues; None until start().
        self._idle: FairShare[_Worker] | None = None
        self._fair_limits = {"max_waiting": max_waiting, "budget_s": budget_s}
        self.assets = None  # the web side's Assets, for uploads' triangle counts in the estimates (app.py)
        self._workers: set[_Worker] = set()
        self._respawns: set[asyncio.Task] = set()
        # Student sources the compiler crashed on twice: answered at once when sent again,
        # so that a student resending one does not kill two processes a time.
        self._crashers: LRU[bool] = LRU(256)
        self._watchdog = _Watchdog(self._workers, self.memory_limit_mb * MiB) if self.memory_limit_mb else None
        self._next_index = 0
        self._closing = False
        self.gl_info: dict | None = None
        self.restarts = 0
        self.rendered = 0  # renders completed, warm-ups included (calibrations not)
        self.lookaheads = 0  # jobs handed to a process while it ran the one ahead
        self._asking: Counter[str] = Counter()  # the identities with a job here now (_lookahead)
        self._in_pipes = 0  # jobs handed to a busy process that have not started
        self.last_start_s: float | None = None
        self._job_s = 0.05  # moving average of one job, for Retry-After

    async def start(self) -> None:
        self._idle = FairShare(self.size, **self._fair_limits)
        if self._watchdog is not None:
            self._watchdog.start()
        await asyncio.gather(*(self._add_worker() for _ in range(self.size)))

    @property
    def waiting(self) -> int:
        """Jobs waiting for a render process, every identity's: in the fair share's queues
        and in busy processes' pipes (the lookahead), so that SHADEPLAY_MAX_QUEUE bounds both."""
        return self._idle.waiting() + self._in_pipes if self._idle is not None else 0

    @property
    def fair_share(self) -> FairShare | None:
        return self._idle

    @property
    def pids(self) -> list[int]:
        return [w.process.pid for w in self._workers if w.process.pid is not None]

    @property
    def alive(self) -> int:
        """Render processes alive now, from the process table (no job sent to them)."""
        return sum(w.process.is_alive() for w in list(self._workers))

    @property
    def calibration(self) -> dict | None:
        """What CALIBRATION_SCENE cost on the slowest live render process: ``{"pixels",
        "job_ms", "timings_ms", "warmup_job_ms"}`` (the last the 16² warm-up's), None
        before a process has started."""
        live = [w for w in list(self._workers) if w.calibration is not None and w.process.is_alive()]
        if not live:
            return None
        slowest = max(live, key=lambda w: w.calibration["job_ms"])
        return {
            "pixels": CALIBRATION_SCENE["width"] * CALIBRATION_SCENE["height"],
            "job_ms": slowest.calibration["job_ms"],
            "timings_ms": dict(slowest.calibration["timings_ms"]),
            "warmup_job_ms": slowest.warmup["job_ms"],
        }

    async def _add_worker(self) -> None:
        if self._closing:  # a respawn scheduled just before close()
            return
        loop = asyncio.get_running_loop()
        worker = _Worker(self._next_index, self.config)
        self._next_index += 1
        self._workers.add(worker)
        try:
            info = await loop.run_in_executor(self._executor, worker.wait_ready)
        except Exception:
            self._workers.discard(worker)
            worker.kill()
            raise
        self.last_start_s = time.perf_counter() - worker.started
        self.metrics.worker_start.observe(self.last_start_s)
        self.gl_info = info
        self.rendered += 1
        self._offer(worker)
        self._set_ready()

    def _set_ready(self) -> None:
        """The gauge counts processes that have started, not those still starting."""
        self.metrics.workers_ready.set(sum(w.calibration is not None for w in self._workers))

    async def _respawn(self) -> None:
        """A replacement, tried until one starts (a start can fail: a process killed while
        starting, a machine short of memory), so that the pool never stays short."""
        delay = 0.5
        while not self._closing:
            try:
                return await self._add_worker()
            except Exception as exc:
                log.error("respawn failed (%s: %s); trying again in %.1f s", type(exc).__name__, exc, delay)
                await asyncio.sleep(delay)
                delay = min(2 * delay, 30.0)

    def _offer(self, worker: _Worker) -> None:
        worker.offered += 1
        self._idle.put(worker)

    def _lookahead(self, worker: _Worker, arriving: bool = False) -> bool:
        """Whether the next job may wait in ``worker``'s pipe: it runs one short job, no
        process is idle, and a job waits or one is ``arriving`` (so a long job never holds
        one back, and an idle process always goes first).  Only while every identity with a
        job here is exempt from the fair share (SHADEPLAY_AUTH=off's local user): a job in
        a pipe is committed to its turn, so between identities it would take the place a
        later identity's job gets now (the share's turns and waiting limits, unchanged)."""
        fair = self._idle
        if not (worker.offered == 0 and worker.handed == 1 and worker.turn is not None
                and worker.turn.cost_s <= SHORT_JOB_S and fair.idle == 0 and (arriving or fair.waiting() > 0)):
            return False
        return all(name in fair.exempt for name in self._asking)

    def _release(self, worker: _Worker) -> None:
        """A job of ``worker``'s is over and the process stays: offered again when idle, or
        for the lookahead behind the job that now runs."""
        worker.handed -= 1
        if worker.handed == 1 and worker.turn is not None and worker.turn.counted is False:
            self._counted(worker.turn, True)  # the job in its pipe runs now
        if (worker.offered == 0 and worker.handed == 0) or self._lookahead(worker):
            self._offer(worker)

    def _counted(self, turn: _Turn, state: bool | None) -> None:
        """A job's place in the gauges: False waiting in a pipe (queue depth), True on its
        process (in flight), None over."""
        if turn.counted is False:
            self._in_pipes -= 1
        elif turn.counted:
            self.metrics.in_flight.dec()
        turn.counted = state
        if state is False:
            self._in_pipes += 1
        elif state:
            self.metrics.in_flight.inc()
        self.metrics.queue_depth.set(self.waiting)

    def _replace(self, worker: _Worker, reason: str) -> None:
        if worker not in self._workers:
            return  # replaced already (a job behind the one that failed found it too)
        self._workers.discard(worker)
        worker.kill()
        self.restarts += 1
        self.metrics.worker_restarts.labels(reason).inc()
        self._set_ready()
        if self._closing:
            return
        task = asyncio.get_running_loop().create_task(self._respawn())
        self._respawns.add(task)  # a reference, so that the task is not collected midway
        task.add_done_callback(self._respawns.discard)

    def check_budget(self, who: str) -> None:
        """429 rate_limited while ``who``'s jobs took more than its budget of render seconds
        in the last minute (the routes ask this of a student's request before admitting it)."""
        fair = self._idle
        if fair is None or not fair.over_budget(who):
            return
        retry = fair.retry_after_s(who)
        self.metrics.rejected.labels("render_budget").inc()
        raise ShadeplayError(
            "rate_limited",
            f"your jobs took {fair.used_s(who):.1f} s of render processes' time in the last "
            f"{fair.window_s:g} s, the limit (SHADEPLAY_RENDER_SECONDS_PER_MINUTE) is {fair.budget_s:g} s; "
            f"retry in {retry} s",
            status=429, headers={"Retry-After": str(retry)},
        )

    def _retry_after_s(self) -> int:
        return max(1, math.ceil((self.waiting + 1) / self.size * self._job_s))

    async def _next_idle(self, who: str, cost_s: float) -> _Worker:
        """The next idle render process that is alive, in ``who``'s turn (a dead one is
        replaced on the way)."""
        self.metrics.queue_depth.set(self.waiting + 1)
        if self._idle.idle == 0:  # every process busy: this job may wait in one's pipe
            ahead = next((w for w in list(self._workers) if self._lookahead(w, arriving=True)), None)
            if ahead is not None:
                self._offer(ahead)
        try:
            while True:
                worker = await self._idle.get(who, cost_s)
                worker.offered -= 1
                if worker in self._workers and (worker.handed > 0 or worker.process.is_alive()):
                    worker.handed += 1
                    return worker
                # Replaced since it was offered (a lookahead place), or died while idle:
                # replaced here; either way the next one in turn.
                self._idle.ended(who, cost_s, 0.0)
                if worker in self._workers:
                    log.error("render process %d died while idle", worker.index)
                    self._replace(worker, "crash")
        finally:
            self.metrics.queue_depth.set(self.waiting)

    def _refuse_if_full(self, who: str) -> None:
        if self._idle is None or self._closing:
            raise ShadeplayError("not_ready", "the service is starting or stopping", status=503, headers={"Retry-After": "1"})
        if self._idle.full(who):
            self.metrics.rejected.labels("identity_queue_full").inc()
            raise ShadeplayError(
                "rate_limited",
                f"{self._idle.waiting(who)} jobs of yours are waiting for a render process, the limit "
                f"(SHADEPLAY_MAX_QUEUE_PER_IDENTITY); send the next when one has finished",
                status=429, headers={"Retry-After": str(self._retry_after_s())},
            )
        if self._idle.idle == 0 and self.waiting >= self.max_queue:
            self.metrics.rejected.labels("queue_full").inc()
            raise ShadeplayError(
                "queue_full",
                f"all {self.size} render processes are busy and {self.waiting} jobs are waiting "
                f"(the limit, SHADEPLAY_MAX_QUEUE, is {self.max_queue}); retry shortly",
                status=503,
                headers={"Retry-After": str(self._retry_after_s())},
            )

    async def _attempt(self, job: Job, timeout_s: float, who: str, cost_s: float) -> tuple[Done | Failed, _Worker, float]:
        """The job on the next sound idle process in ``who``'s turn: (reply, worker, hand-off
        time).  A process found dead or hung on the way is replaced and the next one taken
        (the job never reached it); raises _Died with the worker when the process died during
        the job.  The fair share is told when the job is over, with the seconds it held the
        process (:meth:`_settle` tells it for a job whose request was cancelled)."""
        loop = asyncio.get_running_loop()
        while True:
            worker = await self._next_idle(who, cost_s)
            turn = worker.reserve(cost_s)
            self.lookaheads += turn.ahead is not None
            if self._lookahead(worker):
                self._offer(worker)
            # The seconds it held the process: from when the process could start it.
            held = lambda turn=turn: time.perf_counter() - (turn.started or time.perf_counter())
            self._counted(turn, turn.ahead is None)
            worker.wake = self._watchdog.wake if self._watchdog is not None else None
            call = loop.run_in_executor(self._executor, worker.call, job, timeout_s, self.ping_timeout_s, turn)
            try:
                # Shielded: a request cancelled at its deadline leaves the job to finish
                # (its process then goes back to the idle queue, see _settle).
                reply = await asyncio.shield(call)
                self._idle.ended(who, cost_s, held())
                return reply, worker, turn.started
            except _Displaced:
                # Behind a job that failed on this process: the job never started, and the
                # process is replaced for the one ahead, by that job's own handling.
                self._idle.ended(who, cost_s, 0.0)
                worker.handed -= 1
            except _Gone:
                # Dead before the job reached it (is_alive() can miss a just-killed one):
                # the job never started, so the next process takes it.
                log.error("render process %d had died while idle", worker.index)
                self._idle.ended(who, cost_s, 0.0)
                self._replace(worker, "crash")
            except _Hung:
                log.error("render process %d did not answer a ping within %g s: replacing it",
                          worker.index, self.ping_timeout_s)
                self._idle.ended(who, cost_s, 0.0)
                self._replace(worker, "hang")
            except TimeoutError:
                self._idle.ended(who, cost_s, held())
                log.warning("render process %d ran past %.1f s: killing it", worker.index, timeout_s)
                self._replace(worker, "timeout")
                setting = "SHADEPLAY_RENDER_TIMEOUT_S" if timeout_s == self.render_timeout_s else "SHADEPLAY_TRADEOFF_TIMEOUT_S"
                raise ShadeplayError(
                    "render_timeout",
                    f"the render took longer than the limit of {timeout_s:g} s ({setting}) and was stopped",
                    status=504,
                ) from None
            except _Died:
                self._idle.ended(who, cost_s, held())
                raise _Died(worker) from None
            except asyncio.CancelledError:
                call.add_done_callback(lambda done, w=worker, t=turn: self._settle(w, done, who, cost_s, t))
                raise
            except BaseException:
                # Anything else (a reply that would not unpickle, say): the process's state
                # is unknown, so it is replaced rather than lost from the pool.
                self._idle.ended(who, cost_s, held())
                self._replace(worker, "lost")
                raise
            finally:
                self._counted(turn, None)

    def _settle(self, worker: _Worker, done: asyncio.Future, who: str, cost_s: float, turn: _Turn) -> None:
        """A job whose request was cancelled has ended: its time is ``who``'s, and its process
        is idle again if the job ended as jobs do, else replaced."""
        self._idle.ended(who, cost_s, time.perf_counter() - turn.started if turn.started else 0.0)
        if not done.cancelled() and isinstance(done.exception(), _Displaced):
            worker.handed -= 1  # never started: the process is replaced for the job ahead
        elif done.cancelled() or done.exception() is not None:
            self._replace(worker, "lost")
        elif self._closing:
            worker.kill()
        else:
            reply = done.result()
            if isinstance(reply, Failed) and reply.replace:
                self._replace(worker, "unsound")
            else:
                self._release(worker)

    def _died_of_memory(self, worker: _Worker) -> bool:
        """Whether a process that died during a job ran out of memory: killed by the
        watchdog, or dead with its data near the limit (a refused allocation in C code)."""
        if worker.killed_for == "memory":
            return True
        return bool(self.memory_limit_mb) and worker.peak_data >= NEAR_LIMIT * self.memory_limit_mb * MiB

    async def _call(self, job: Job, timeout_s: float | None = None) -> tuple[Done, float, float, int]:
        """A job on the next idle render process: its reply, the ms it queued, the ms from
        the hand-off to the reply, and the attempts it took.  A ``Failed`` reply is
        raised here, as the project error or RenderFailed; so is a job whose processes died
        (see the module's docstring)."""
        identity = asking.get()
        who = identity.name if identity is not None else "local"
        self._asking[who] += 1
        try:
            return await self._call_as(who, job, timeout_s or self.render_timeout_s)
        finally:
            self._asking[who] -= 1
            if not self._asking[who]:
                del self._asking[who]

    async def _call_as(self, who: str, job: Job, timeout_s: float) -> tuple[Done, float, float, int]:
        self._refuse_if_full(who)
        sources = job_sources(job)
        crasher = _sources_key(sources) if sources else None
        if crasher is not None and self._crashers.get(crasher):
            raise compiler_crashed(sources, 0)
        # A student shader gets one retry: a second death is the shader's, not the machine's.
        retries = min(1, self.crash_retries) if sources else self.crash_retries
        cost_s = job_estimate_s(job, Speed.of(self), self.assets)
        t0 = time.perf_counter()
        attempts = 0
        while True:
            attempts += 1
            try:
                reply, worker, t1 = await self._attempt(_numbered(job, attempts), timeout_s, who, cost_s)
                break
            except _Died as died:
                worker = died.args[0]
                memory = self._died_of_memory(worker)
                log.error("render process %d died during a job (attempt %d%s)", worker.index, attempts,
                          ", out of memory" if memory else "")
                self._replace(worker, "memory" if memory else "crash")
                if memory:
                    exc = memory_exceeded(self.memory_limit_mb)
                    exc.attempts = attempts
                    raise exc from None
                if attempts <= retries:
                    continue
                if sources and attempts > 1:
                    self._crashers.put(crasher, True)
                    raise compiler_crashed(sources, attempts) from None
                raise RenderFailed(
                    f"infrastructure failure: the render process died on {attempts} "
                    f"attempt{'s' * (attempts != 1)} and has been replaced; this is the service's "
                    "failure, not the scene's: retry", attempts=attempts) from None
        t2 = time.perf_counter()
        self._job_s = 0.8 * self._job_s + 0.2 * (t2 - t1)
        if isinstance(reply, Failed) and reply.replace:
            log.warning("render process %d asked to be replaced after a failed job (%s)", worker.index, reply.type)
            self._replace(worker, "memory" if reply.type == "render_memory_exceeded" else "unsound")
        else:
            self._release(worker)
        if isinstance(reply, Failed):
            _raise(reply, attempts)
        return reply, (t1 - t0) * 1e3, (t2 - t1) * 1e3, attempts

    async def render(self, scene, debug: dict | None = None, fmt: dict | None = None) -> RenderOutput:
        """``scene``: a validated Scene (sent as it is: not validated again there) or its dict;
        ``fmt``: the image format (server/encode.py), PNG when None.  ``meta["attempts"]``:
        the render processes it took (more than 1 after a crash)."""
        reply, queue_ms, call_ms, attempts = await self._call(Render(scene, debug, fmt))
        self.rendered += 1
        result: RenderResult = reply.result
        meta = result.meta
        meta["attempts"] = attempts
        return RenderOutput(result.body, meta, queue_ms, max(0.0, call_ms - reply.job_ms))

    async def grade_pair(self, pair: dict) -> dict:
        """One graded pair (a GradePair's fields, server/protocol.py) rendered and compared on
        a render process: the metrics never run in the web process.  ``"attempts"``: the
        render processes it took."""
        reply, _, _, attempts = await self._call(GradePair(**pair))
        return dict(reply.result, attempts=attempts)

    async def tradeoff(self, plan: dict, timeout_s: float) -> dict:
        """A sweep as jobs of its own: the reference, then each setting in turn (its repeats
        back to back on one process), so that it takes turns with other identities' work
        instead of holding a process for minutes.  One setting at a time: the sweep never
        times itself against its own other settings.  ``timeout_s``: each job's."""
        reply, _, _, _ = await self._call(TradeoffReference(plan), timeout_s)
        truth, reference_s = reply.result
        points = []
        for point in plan["points"]:
            reply, _, _, _ = await self._call(TradeoffSetting(point, truth, plan["repeats"]), timeout_s)
            points.append(reply.result)
        return answer(points, reference_s, plan["repeats"], (self.gl_info or {}).get("renderer"))

    async def bake(self, scene: Scene | dict, size: int) -> tuple:
        """The scene's lighting as a size² map of its UVs: (pixels, meta)."""
        if not isinstance(scene, Scene):
            scene = Scene.model_validate(scene)
        reply, _, _, _ = await self._call(Bake(scene, size))
        result: BakeResult = reply.result
        return result.pixels, {"coverage": result.coverage, "uv_area": result.uv_area, "timings_ms": result.timings_ms}

    async def info(self) -> dict:
        reply, _, _, _ = await self._call(Info())
        return reply.result

    async def close(self) -> None:
        """Let running jobs finish (each holds its worker until done), then stop every process."""
        if self._idle is None:
            return
        self._closing = True
        loop = asyncio.get_running_loop()
        deadline = time.monotonic() + self.render_timeout_s
        stopped: set[_Worker] = set()
        while len(stopped) < len(self._workers) and time.monotonic() < deadline:
            try:
                worker = await asyncio.wait_for(self._idle.get("", 0.0, exempt=True),
                                                timeout=max(0.01, deadline - time.monotonic()))
            except asyncio.TimeoutError:
                break
            worker.offered -= 1
            if worker.handed > 0 or worker in stopped or worker not in self._workers:
                continue  # a lookahead place: offered again once its job is over
            try:
                worker.conn.send(Stop())
            except OSError:
                pass
            stopped.add(worker)
        for worker in list(self._workers):
            await loop.run_in_executor(self._executor, worker.process.join, 5)
            worker.kill()
        self._workers.clear()
        if self._watchdog is not None:
            self._watchdog.stopping = True
            self._watchdog.wake.set()
        self.metrics.workers_ready.set(0)
        self._executor.shutdown(wait=False)
