"""Service under load: latency p50/p99 and throughput at concurrency 1, 2 and 8, with 1 and
2 render processes, for the 512² default scene; next to the in-process render time.
Also: memory per render process, and how long a hung render takes to be replaced.

    .venv/bin/python -m bench.load [--requests 48] [--smoke]

The PNG cache is off (every request renders); loopback only; bounded in requests.
``--smoke``: 32², 4 requests at concurrency 1 and 2, one render process.
"""

from __future__ import annotations

import argparse
import statistics
import threading
import time
from pathlib import Path

import httpx2 as httpx

from bench import SMOKE_HELP
from server.encode import encode_png
from server.gpu.renderer import Renderer
from server.scene.parse import parse_scene
from support.live import LiveServer
from support.timing import concurrently, median_ms

SCENE = {"width": 512, "height": 512}


def pct(xs: list[float], p: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(p / 100 * (len(xs) - 1))))]


def load(server: LiveServer, concurrency: int, total: int, scene: dict = SCENE) -> dict:
    latencies: list[float] = []
    errors = 0
    lock = threading.Lock()
    per_thread = total // concurrency

    def worker():
        nonlocal errors
        with httpx.Client(base_url=server.url, timeout=120) as c:
            for _ in range(per_thread):
                t0 = time.perf_counter()
                r = c.post("/v1/render", json=scene)
                dt = (time.perf_counter() - t0) * 1e3
                with lock:
                    latencies.append(dt)
                    errors += r.status_code != 200

    wall = concurrently(worker, [()] * concurrency)
    return {
        "p50": statistics.median(latencies),
        "p99": pct(latencies, 99),
        "throughput": len(latencies) / wall,
        "errors": errors,
        "n": len(latencies),
    }


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--requests", type=int, default=48)
    ap.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = ap.parse_args()
    scene, inproc_n, worker_counts, concurrencies = SCENE, 20, (1, 2), (1, 2, 8)
    if args.smoke:
        scene, inproc_n, worker_counts, concurrencies = {"width": 32, "height": 32}, 2, (1,), (1, 2)
        args.requests = 4
    side = scene["width"]

    r = Renderer()
    s = parse_scene(scene)
    inproc = median_ms(lambda: encode_png(r.render(s).pixels), inproc_n)
    print(f"in-process render + encode, {side}² default scene: median {inproc:.1f} ms")
    print()
    print("| workers | concurrency | requests | p50 ms | p99 ms | throughput /s | errors |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    rows = {}
    for workers in worker_counts:
        server = LiveServer(workers=workers, png_cache_bytes="0", log_level="WARNING")
        try:
            for _ in range(4):
                server.client.post("/v1/render", json=scene)  # JIT the path in each process
            for conc in concurrencies:
                res = load(server, conc, args.requests, scene)
                rows[(workers, conc)] = res
                print(
                    f"| {workers} | {conc} | {res['n']} | {res['p50']:.1f} | {res['p99']:.1f} | "
                    f"{res['throughput']:.1f} | {res['errors']} |"
                )
            pids = server.client.get("/healthz").json()["worker_pids"]
            mem = [rss_mib(p) for p in pids]
        finally:
            server.stop()
    print()
    if (2, 8) in rows and (1, 8) in rows:
        scale = rows[(2, 8)]["throughput"] / rows[(1, 8)]["throughput"]
        print(f"throughput, 2 workers / 1 worker at concurrency 8: {scale:.2f}×")
    print(f"resident memory per render process after the runs: {', '.join(f'{m:.0f} MiB' for m in mem)}")

    hung = max(worker_counts)
    server = LiveServer(workers=hung, render_timeout_s="1", test_hooks="1", log_level="WARNING")
    try:
        t0 = time.perf_counter()
        r = server.client.post("/v1/render", json=scene, headers={"X-Shadeplay-Test-Sleep-S": "30"})
        answered = time.perf_counter() - t0
        assert r.status_code == 504
        while True:
            text = server.client.get("/metrics").text
            if f"shadeplay_workers_ready {hung}.0" in text:
                break
            time.sleep(0.02)
        replaced = time.perf_counter() - t0
    finally:
        server.stop()
    print(
        f"hung render (timeout 1 s): 504 after {answered:.2f} s; a fresh process serving "
        f"{replaced - answered:.2f} s later (spawn, EGL context, warm-up render)"
    )


if __name__ == "__main__":
    main()
