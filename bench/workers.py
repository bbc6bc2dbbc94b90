"""Render processes × llvmpipe threads: throughput with 8 concurrent connections and the
latency of a single render, for 1 and 2 processes and LP_NUM_THREADS 1, 2 and unset
(Mesa's default: one rasteriser thread per core, 2 here).

    .venv/bin/python -m bench.workers [--side 256] [--requests 64] [--rounds 2] [--smoke]

PNG cache off; loopback; http.client keep-alive connections, one
per client thread.  Each configuration is measured in every round, in turn.  ``--smoke``:
one round of 8 requests at 32², 1 process with LP_NUM_THREADS unset.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import statistics
import sys
import time
from pathlib import Path

from bench import SMOKE_HELP
from support.live import LiveServer
from support.timing import concurrently

CONFIGS = [(1, "1"), (1, "2"), (1, None), (2, "1"), (2, "2"), (2, None)]


def client(port: int, body: bytes, n: int, out: list[float]) -> None:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
    for _ in range(n):
        t0 = time.perf_counter()
        conn.request("POST", "/v1/render", body, {"Content-Type": "application/json"})
        r = conn.getresponse()
        r.read()
        assert r.status == 200, r.status
        out.append((time.perf_counter() - t0) * 1e3)
    conn.close()


def measure(workers: int, lp: str | None, body: bytes, requests: int) -> dict:
    saved = os.environ.pop("LP_NUM_THREADS", None)
    if lp is not None:
        os.environ["LP_NUM_THREADS"] = lp
    try:
        server = LiveServer(workers=workers, png_cache_bytes="0", log_level="WARNING")
    finally:
        os.environ.pop("LP_NUM_THREADS", None)
        if saved is not None:
            os.environ["LP_NUM_THREADS"] = saved
    try:
        warm: list[float] = []
        concurrently(client, [(server.port, body, 4, warm)] * (workers * 2))
        single: list[float] = []
        client(server.port, body, 16, single)
        lat: list[float] = []
        wall = concurrently(client, [(server.port, body, requests // 8, lat)] * 8)
    finally:
        server.stop()
    return {"single_ms": statistics.median(single), "throughput": len(lat) / wall, "p50_8": statistics.median(lat)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--side", type=int, default=256)
    ap.add_argument("--requests", type=int, default=64)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = ap.parse_args()
    configs = CONFIGS
    if args.smoke:
        args.side, args.requests, args.rounds, configs = 32, 8, 1, [(1, None)]
    body = json.dumps({"width": args.side, "height": args.side}).encode()
    results: dict[tuple, list[dict]] = {c: [] for c in configs}
    for _ in range(args.rounds):
        for workers, lp in configs:
            results[(workers, lp)].append(measure(workers, lp, body, args.requests))
            print(workers, lp, results[(workers, lp)][-1], file=sys.stderr)
    rows = []
    for (workers, lp), rs in results.items():
        rows.append({"workers": workers, "lp": lp or f"unset (Mesa: {os.cpu_count()})",
                     "single_ms": statistics.median(r["single_ms"] for r in rs),
                     "throughput": statistics.median(r["throughput"] for r in rs),
                     "p50_8": statistics.median(r["p50_8"] for r in rs)})
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    base = next(r for r in rows if r["workers"] == 1 and r["lp"].startswith("unset"))["throughput"]
    print(f"{args.side}², default scene (MSAA 4), {args.requests} requests at 8 connections, {args.rounds} rounds (medians)\n")
    print("| processes | LP_NUM_THREADS | single render ms | throughput /s | p50 at 8 connections ms | × 1 process (service default) |")
    print("|---:|---|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['workers']} | {r['lp']} | {r['single_ms']:.1f} | {r['throughput']:.1f} | {r['p50_8']:.1f} | {r['throughput'] / base:.2f} |")


if __name__ == "__main__":
    main()
