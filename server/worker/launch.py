"""How the pool starts a render process without importing the render side.

The pool (server/worker/pool.py) spawns :func:`render_process`, which lives here, in a
module the web process may import: it names the render side's entry point by module
(:data:`RENDER_PROCESS`, imported only in the spawned child), so that no import
statement of the web side, at module top or inside a function, reaches server.render,
server.gpu or moderngl (tests/unit/test_boundary.py holds that statically).

Before that import the child sets its memory limit (RLIMIT_DATA, so that everything the
render side loads, GL included, loads under it), its priority and FLIP's threads.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import importlib
import os
import resource
from multiprocessing.connection import Connection

from server.protocol import MiB

RENDER_PROCESS = "server.render.process"  # its serve(conn, config) answers jobs until Stop
RENDER_NICENESS = 5  # the CPU pool's processes (server/worker/cpu.py) run at 10


def _limit_memory(limit_mb: int | None) -> None:
    """This process's memory limit, enforced by the kernel: an allocation past it fails.

    RLIMIT_DATA, not RLIMIT_AS (measured on a warm render process, llvmpipe, 2 cores: VSZ
    1.0 GB for 0.22 GB RSS and 0.34 GB VmData; with LP_NUM_THREADS=16, VSZ 1.9 GB, VmData
    0.57 GB, RSS the same): the address space counts what LLVM, the libraries (0.24 GB)
    and glibc's per-thread malloc arenas reserve without using, and grows with the cores,
    so a limit on it would refuse ordinary renders on a big machine and say nothing about
    memory.  RLIMIT_DATA (Linux 4.7+) counts private writable mappings, heap and anonymous
    mmap alike: what a render, the compiler and numpy allocate.  Shared mappings (a GPU
    driver's device memory) are not counted; the pool's watchdog on RSS covers the rest."""
    if not limit_mb:
        return
    limit = limit_mb * MiB
    resource.setrlimit(resource.RLIMIT_DATA, (limit, limit))  # hard too: nothing here may raise it


# glibc's mallopt parameters (malloc.h).
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
MMAP_THRESHOLD_BYTES = 32 * MiB
TRIM_THRESHOLD_BYTES = 64 * MiB


def _keep_freed_heap() -> bool:
    """Blocks up to 32 MiB from the heap, and up to 64 MiB of freed heap kept, in place of
    glibc's defaults (128 KiB blocks mmapped and unmapped again on free).

    Why (issue 31, docs/benchmarks.md): every render allocates its image arrays afresh
    (the readback's, the encoder's, a grade's metrics), and with the defaults each was a
    new mapping whose pages the kernel faulted in again: the 512² readback took 1.65 ms in
    a render process against 0.67 ms with this, and a class's grading 15 % longer.  The
    price: a render process keeps up to 64 MiB of freed memory.  Not glibc (musl): nothing."""
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError, TypeError):
        return False
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))


def render_process(conn: Connection, config: dict | None = None) -> None:
    """The spawned child's target: limits, then the render side's loop over ``conn``."""
    config = config or {}
    _limit_memory(config.get("memory_limit_mb"))  # first: everything loads under it
    _keep_freed_heap()
    # Below the web process: when renders take every core, the event loop still gets one
    # at once (/livez and the queue answer while a heavy render runs); alone, a render
    # runs as fast as before.
    os.nice(RENDER_NICENESS)
    # One OpenMP/BLAS thread per render process: grading runs pairs in parallel across the
    # render processes, and OpenMP's default (a thread per core, spinning while it waits)
    # made flip_evaluator 1.9× slower per FLIP on this loaded 2-core machine.  FLIP is numpy
    # now (server/quality/flip.py); the setting still holds numpy's and scipy's libraries.
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    importlib.import_module(RENDER_PROCESS).serve(conn, config)
