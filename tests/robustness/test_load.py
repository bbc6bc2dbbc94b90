"""Bounded load runs on loopback with wrk (Debian's): no errors below the queue limit,
clean 503s with Retry-After above it.  Figures: docs/reliability.md."""

from __future__ import annotations

import time

import json
import shutil
import subprocess
from pathlib import Path


from tests.live import LiveServer

LUA = Path(__file__).resolve().parent / "wrk" / "render.lua"
WRK = shutil.which("wrk") or "/usr/bin/wrk"


def run_wrk(url: str, connections: int, seconds: int) -> dict:
    out = subprocess.run([WRK, "-t2", f"-c{connections}", f"-d{seconds}s", "--timeout", "30s", "-s", str(LUA), url],
                         capture_output=True, text=True, timeout=seconds + 60)
    assert out.returncode == 0, out.stderr
    line = next(line for line in out.stdout.splitlines() if line.startswith("STATUS "))
    result = json.loads(line[len("STATUS "):])
    print(json.dumps(result))
    return result


def test_below_the_queue_limit_nothing_fails(tmp_path):
    server = LiveServer(workers=2, max_queue="64", data_dir=tmp_path,
                        png_cache_bytes="0", log_level="WARNING")
    try:
        r = run_wrk(server.url, connections=8, seconds=8)
    finally:
        server.stop()
    assert r["counts"] == {"200": r["requests"]} and r["socket_errors"] == 0
    # Every connection was answered (a run of no requests would pass the line above);
    # how many it managed is throughput, bench/load.py's business, not a pass/fail.
    assert r["requests"] >= 8


def test_above_the_queue_limit_the_excess_gets_503_with_retry_after(tmp_path):
    server = LiveServer(workers=1, max_queue="2", data_dir=tmp_path,
                        png_cache_bytes="0", log_level="WARNING")
    try:
        r = run_wrk(server.url, connections=16, seconds=5)
        # wrk's last requests may still hold the queue: a client waits as Retry-After says.
        for _ in range(5):
            after = server.client.post("/v1/render", json={"width": 8, "height": 8})
            if after.status_code != 503:
                break
            time.sleep(float(after.headers["retry-after"]))
    finally:
        server.stop()
    assert set(r["counts"]) <= {"200", "503"} and r["counts"].get("503", 0) > 0 and r["counts"].get("200", 0) > 0
    assert r["no_retry_after"] == 0 and r["socket_errors"] == 0
    assert after.status_code == 200  # and it recovers within what Retry-After said
