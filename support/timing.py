"""Timing helpers for the benches: a median of repeated calls, and threads run side by side."""

from __future__ import annotations

import statistics
import threading
import time
from collections.abc import Callable, Iterable


def median_ms(fn: Callable[[], object], repeats: int, warm: bool = True) -> float:
    """The median wall time of ``fn()`` over ``repeats`` calls, in ms; one untimed call first
    unless ``warm`` is False (the first compiles and uploads)."""
    if warm:
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)


def concurrently(target: Callable[..., object], args: Iterable[tuple]) -> float:
    """Run ``target(*a)`` for each ``a`` in ``args``, each in a thread of its own, all at once;
    returns the wall time until the last has finished, in seconds."""
    threads = [threading.Thread(target=target, args=a) for a in args]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return time.perf_counter() - t0
