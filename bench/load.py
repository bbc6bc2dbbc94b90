"""Service under load: latency p50/p99 and throughput at concurrency 1, 2 and 8, with 1 and
2 render processes, for the 512² default scene; next to the in-process render time.
Also: memory per render process, and how long a hung render takes to be replaced.

    .venv/bin/python bench/load.py [--requests 48]

The PNG cache is off (every request renders); loopback only; bounded in requests.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import httpx2 as httpx  # noqa: E402

from server.encode import encode_png  # noqa: E402
from server.gpu.renderer import Renderer  # noqa: E402
from server.scene.parse import parse_scene  # noqa: E402
from tests.live import LiveServer  # noqa: E402

SCENE = {"width": 512, "height": 512}


def pct(xs: list[float], p: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(p / 100 * (len(xs) - 1))))]


def load(server: LiveServer, concurrency: int, total: int) -> dict:
    latencies: list[float] = []
    errors = 0
    lock = threading.Lock()
    per_thread = total // concurrency

    def worker():
        nonlocal errors
        with httpx.Client(base_url=server.url, timeout=120) as c:
            for _ in range(per_thread):
                t0 = time.perf_counter()
                r = c.post("/v1/render", json=SCENE)
                dt = (time.perf_counter() - t0) * 1e3
                with lock:
                    latencies.append(dt)
                    errors += r.status_code != 200

    threads = [threading.Thread(target=worker) for _ in range(concurrency)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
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
    args = ap.parse_args()

    r = Renderer()
    s = parse_scene(SCENE)
    r.render(s)
    inproc = []
    for _ in range(20):
        t0 = time.perf_counter()
        encode_png(r.render(s).pixels)
        inproc.append((time.perf_counter() - t0) * 1e3)
    print(f"in-process render + encode, 512² default scene: median {statistics.median(inproc):.1f} ms")
    print()
    print("| workers | concurrency | requests | p50 ms | p99 ms | throughput /s | errors |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    rows = {}
    for workers in (1, 2):
        server = LiveServer(workers=workers, png_cache_bytes="0", log_level="WARNING")
        try:
            for _ in range(4):
                server.client.post("/v1/render", json=SCENE)  # JIT the 512² path in each process
            for conc in (1, 2, 8):
                res = load(server, conc, args.requests)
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
    scale = rows[(2, 8)]["throughput"] / rows[(1, 8)]["throughput"]
    print(f"throughput, 2 workers / 1 worker at concurrency 8: {scale:.2f}×")
    print(f"resident memory per render process after the runs: {', '.join(f'{m:.0f} MiB' for m in mem)}")

    server = LiveServer(workers=2, render_timeout_s="1", test_hooks="1", log_level="WARNING")
    try:
        t0 = time.perf_counter()
        r = server.client.post("/v1/render", json=SCENE, headers={"X-Shadeplay-Test-Sleep-S": "30"})
        answered = time.perf_counter() - t0
        assert r.status_code == 504
        while True:
            text = server.client.get("/metrics").text
            if "shadeplay_workers_ready 2.0" in text:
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
