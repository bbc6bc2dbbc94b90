"""Render processes started with ``spawn``, one EGL context each, fed one job at a time.

A job that runs past the timeout is killed with its process, and a fresh process takes
its place; so does a process that dies.  Either way the other workers keep serving.
"""

from __future__ import annotations

import asyncio
import logging
import multiprocessing as mp
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

from server.errors import RenderFailed, ShadeplayError
from server.worker.process import worker_main

log = logging.getLogger("shadeplay.pool")

# Spawn, not fork: a forked child would inherit the parent's threads and locks, and a GL
# context must never be shared across a fork.
_MP = mp.get_context("spawn")
STARTUP_TIMEOUT_S = 120.0


class _Worker:
    def __init__(self, index: int) -> None:
        self.index = index
        self.conn, child = _MP.Pipe(duplex=True)
        self.process = _MP.Process(target=worker_main, args=(child,), name=f"shadeplay-render-{index}", daemon=True)
        self.process.start()
        child.close()
        self.info: dict | None = None

    def wait_ready(self) -> dict:
        if not self.conn.poll(STARTUP_TIMEOUT_S):
            raise RenderFailed("a render process did not start in time")
        message = self.conn.recv()
        if message[0] != "ready":
            raise RenderFailed(f"a render process could not create its GL context: {message[1]}")
        self.info = message[1]
        return self.info

    def call(self, message: tuple, timeout: float) -> tuple:
        self.conn.send(message)
        if not self.conn.poll(timeout):
            raise TimeoutError
        return self.conn.recv()

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(timeout=5)
        self.conn.close()


@dataclass
class RenderOutput:
    png: bytes
    meta: dict[str, Any]
    queue_ms: float


class WorkerPool:
    def __init__(self, size: int, render_timeout_s: float) -> None:
        self.size = size
        self.render_timeout_s = render_timeout_s
        self._executor = ThreadPoolExecutor(max_workers=size + 1, thread_name_prefix="shadeplay-pool")
        self._idle: asyncio.Queue[_Worker] | None = None
        self._workers: set[_Worker] = set()
        self._next_index = 0
        self.gl_info: dict | None = None
        self.restarts = 0
        self.rendered = 0

    async def start(self) -> None:
        self._idle = asyncio.Queue()
        await asyncio.gather(*(self._add_worker() for _ in range(self.size)))

    async def _add_worker(self) -> None:
        loop = asyncio.get_running_loop()
        worker = _Worker(self._next_index)
        self._next_index += 1
        self._workers.add(worker)
        try:
            info = await loop.run_in_executor(self._executor, worker.wait_ready)
        except Exception:
            self._workers.discard(worker)
            worker.kill()
            raise
        self.gl_info = info
        self._idle.put_nowait(worker)

    def _replace(self, worker: _Worker) -> None:
        self._workers.discard(worker)
        worker.kill()
        self.restarts += 1
        task = asyncio.get_running_loop().create_task(self._add_worker())
        task.add_done_callback(lambda t: t.exception() and log.error("respawn failed: %s", t.exception()))

    async def _call(self, message: tuple) -> tuple[tuple, float]:
        loop = asyncio.get_running_loop()
        t0 = time.perf_counter()
        worker = await self._idle.get()
        queue_ms = (time.perf_counter() - t0) * 1e3
        try:
            reply = await loop.run_in_executor(self._executor, worker.call, message, self.render_timeout_s)
        except TimeoutError:
            log.warning("render %d ran past %.1f s: killing it", worker.index, self.render_timeout_s)
            self._replace(worker)
            raise ShadeplayError(
                "render_timeout",
                f"the render took longer than the limit of {self.render_timeout_s:g} s and was stopped",
                status=504,
            ) from None
        except (EOFError, OSError, BrokenPipeError):
            log.error("render process %d died during a job", worker.index)
            self._replace(worker)
            raise RenderFailed("the render process died while rendering; it has been replaced") from None
        self._idle.put_nowait(worker)
        return reply, queue_ms

    async def render(self, scene_dict: dict) -> RenderOutput:
        reply, queue_ms = await self._call(("render", scene_dict))
        if reply[0] == "ok":
            self.rendered += 1
            return RenderOutput(reply[1], reply[2], queue_ms)
        _, etype, message = reply
        if etype == "internal_error":
            raise RenderFailed(message)
        raise ShadeplayError(etype, message)

    async def info(self) -> dict:
        reply, _ = await self._call(("info",))
        return reply[1]

    async def close(self) -> None:
        """Let running jobs finish (each holds its worker), then stop every process."""
        if self._idle is None:
            return
        loop = asyncio.get_running_loop()
        deadline = time.monotonic() + self.render_timeout_s
        stopped = 0
        while stopped < len(self._workers) and time.monotonic() < deadline:
            try:
                worker = await asyncio.wait_for(self._idle.get(), timeout=max(0.0, deadline - time.monotonic()))
            except asyncio.TimeoutError:
                break
            try:
                worker.conn.send(("stop",))
            except OSError:
                pass
            stopped += 1
        for worker in list(self._workers):
            await loop.run_in_executor(self._executor, worker.process.join, 5)
            worker.kill()
        self._workers.clear()
        self._executor.shutdown(wait=False)
