"""Throughput at the CPU bound: the service saturated, as a fraction of what the cores allow.

    .venv/bin/python -m bench.throughput [--sides 256,512] [--configs 1x1,1x-,2x1,2x-,3x1]
        [--connections 12] [--seconds 2] [--rounds 3] [--json out.json] [--smoke]

The default scene at side², MSAA 0, PNG cache off (every request renders).  For each
configuration ``PxT`` (P render processes, LP_NUM_THREADS=T; ``Px-``: T unset, Mesa's one
rasteriser thread per core) a `python -m server` is started, all of them before the
first round (an idle one costs nothing), and each is driven in turn by this process over
``--connections`` keep-alive connections at once: one thread, raw non-blocking sockets
and a request built once, so that the client costs the shared cores as little as it can.
Before each window it waits (at most a minute) until the rest of the machine is nearly
idle; after a warm-up it counts the answers in a window of ``--seconds`` and reads, at
its two ends, the CPU time (user + system, every thread: /proc/PID/stat) of

  render  the render processes (the web process's children that loaded EGL): per render,
          the CPU one render takes in its process, draw, readback, encode and the pipe
  web     the web process (HTTP, validation, the ETag, the pool's dispatch, the event loop)
  client  this process
  other   the rest of the machine (/proc/stat: other work on the shared cores; a window
          with more than a few ms of it per render was measured on a busy machine)

The limit is cores ÷ the render processes' CPU-seconds per render (the issue's bound);
``of limit`` is each window's throughput as a fraction of its own limit.  ``of budget``
divides by what one request costs the service's processes together (render + web): the
bound once the web process's share of the same cores is counted.  ``cores busy``: the
whole machine's.  The table has the medians over rounds.  ``--smoke``: one round, 1x-,
64², one second.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import selectors
import socket
import statistics
import sys
import time
from pathlib import Path

from bench import SMOKE_HELP
from support.live import LiveServer

TICK_S = 1.0 / os.sysconf("SC_CLK_TCK")
_LENGTH = re.compile(rb"\r\ncontent-length:\s*(\d+)", re.IGNORECASE)


def cpu_s(pid: int) -> float:
    """A process's CPU time so far, all its threads, user + system, in seconds."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) * TICK_S


def machine_busy_s() -> float:
    """CPU time every core of the machine has spent busy so far, in seconds."""
    with open("/proc/stat") as f:
        fields = [int(x) for x in f.readline().split()[1:]]
    idle = fields[3] + fields[4]  # idle + iowait
    return (sum(fields[:8]) - idle) * TICK_S


def wait_quiet(cores: float = 0.3, timeout_s: float = 60.0) -> float:
    """Wait until the rest of the machine (every process: ours are idle between windows)
    keeps below ``cores`` busy for half a second, at most ``timeout_s``; returns what it
    was.  A shared machine's other work takes the cores the service would use."""
    deadline = time.monotonic() + timeout_s
    while True:
        b0 = machine_busy_s()
        time.sleep(0.5)
        busy = (machine_busy_s() - b0) / 0.5
        if busy < cores or time.monotonic() > deadline:
            return busy


def render_processes(web_pid: int) -> list[int]:
    """The web process's children that loaded EGL: its render processes (the CPU pool's
    processes and multiprocessing's resource tracker do not)."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            if ppid == web_pid and "libEGL" in Path(f"/proc/{entry}/maps").read_text():
                pids.append(int(entry))
        except (OSError, ValueError):
            continue
    return pids


def request_bytes(side: int) -> bytes:
    body = json.dumps({"width": side, "height": side, "msaa": 0}).encode()
    head = (f"POST /v1/render HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(body)}\r\n\r\n").encode()
    return head + body


class Client:
    """``n`` keep-alive connections, each sending the request again as its answer arrives."""

    def __init__(self, port: int, request: bytes, n: int) -> None:
        self.request = request
        self.selector = selectors.DefaultSelector()
        self.done = 0
        self.latencies: list[float] = []
        self.timing = False
        self.sending = True
        self.open = 0
        for _ in range(n):
            sock = socket.create_connection(("127.0.0.1", port))
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.setblocking(False)
            state = {"buf": bytearray(), "need": None, "t0": 0.0}
            self.selector.register(sock, selectors.EVENT_READ, state)
            self.open += 1
            self._send(sock, state)

    def _send(self, sock: socket.socket, state: dict) -> None:
        state["t0"] = time.perf_counter()
        sock.send(self.request)  # a few hundred bytes: the socket's buffer takes them at once

    def _read(self, sock: socket.socket, state: dict) -> None:
        data = sock.recv(1 << 20)
        if not data:
            raise ConnectionError("the server closed a connection")
        buf = state["buf"]
        buf += data
        if state["need"] is None:
            end = buf.find(b"\r\n\r\n")
            if end < 0:
                return
            head = bytes(buf[:end])
            if not head.startswith(b"HTTP/1.1 200"):
                raise AssertionError(head.decode(errors="replace"))
            state["need"] = end + 4 + int(_LENGTH.search(head).group(1))
        if len(buf) < state["need"]:
            return
        del buf[:state["need"]]  # nothing follows: one request in flight per connection
        state["need"] = None
        if self.timing:
            self.done += 1
            self.latencies.append((time.perf_counter() - state["t0"]) * 1e3)
        if self.sending:
            self._send(sock, state)
        else:
            self.selector.unregister(sock)
            sock.close()
            self.open -= 1

    def run_for(self, seconds: float) -> None:
        end = time.perf_counter() + seconds
        while (left := end - time.perf_counter()) > 0:
            for key, _ in self.selector.select(left):
                self._read(key.fileobj, key.data)

    def drain(self) -> None:
        self.sending = False
        while self.open:
            for key, _ in self.selector.select(60):
                self._read(key.fileobj, key.data)


def measure(server: LiveServer, side: int, connections: int, seconds: float, wait: bool = True) -> dict:
    web = server.process.pid
    renders = render_processes(web)
    quiet = wait_quiet() if wait else None
    client = Client(server.port, request_bytes(side), connections)
    client.run_for(max(0.5, seconds / 4))  # warm: every connection open, every process busy
    pids = {"web": [web], "render": renders}
    before = {k: sum(cpu_s(p) for p in v) for k, v in pids.items()}
    me0, busy0, t0 = time.process_time(), machine_busy_s(), time.perf_counter()
    client.timing = True
    client.run_for(seconds)
    client.timing = False
    wall, me = time.perf_counter() - t0, time.process_time() - me0
    busy = machine_busy_s() - busy0
    after = {k: sum(cpu_s(p) for p in v) for k, v in pids.items()}
    client.drain()
    n = client.done
    ms = {k: (after[k] - before[k]) / n * 1e3 for k in pids}
    ms["client"] = me / n * 1e3
    ms["other"] = max(0.0, busy - sum(after[k] - before[k] for k in pids) - me) / n * 1e3
    return {"throughput": n / wall, "renders": n, "cpu_ms": ms, "busy": busy / wall,
            "p50_ms": statistics.median(client.latencies), "before": quiet}


def start(processes: int, lp: str | None) -> LiveServer:
    saved = os.environ.pop("LP_NUM_THREADS", None)
    if lp is not None:
        os.environ["LP_NUM_THREADS"] = lp
    try:
        return LiveServer(workers=processes, png_cache_bytes="0", log_level="WARNING")
    finally:
        os.environ.pop("LP_NUM_THREADS", None)
        if saved is not None:
            os.environ["LP_NUM_THREADS"] = saved


def parse_config(text: str) -> tuple[int, str | None]:
    processes, _, lp = text.partition("x")
    return int(processes), None if lp in ("", "-") else lp


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sides", default="256,512")
    ap.add_argument("--configs", default="1x1,1x-,2x1,2x-,3x1")
    ap.add_argument("--connections", type=int, default=12)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = ap.parse_args()
    if args.smoke:
        args.sides, args.configs, args.rounds, args.seconds, args.connections = "64", "1x-", 1, 1.0, 4
    sides = [int(s) for s in args.sides.split(",")]
    configs = [parse_config(c) for c in args.configs.split(",")]
    cores = os.cpu_count() or 1
    runs: dict[tuple, list[dict]] = {(c, s): [] for c in configs for s in sides}
    # Every configuration's server at once (an idle one costs nothing), so that each round
    # measures all of them within seconds of each other: the shared machine's load then
    # falls on all alike, and the per-round figures are compared.
    servers = {}
    try:
        for config in configs:
            servers[config] = start(*config)
        for _ in range(args.rounds):
            for side in sides:
                for config in configs:
                    r = measure(servers[config], side, args.connections, args.seconds)
                    runs[(config, side)].append(r)
                    print(config, side, json.dumps(r), f"load {os.getloadavg()[0]:.2f}", file=sys.stderr)
    finally:
        for server in servers.values():
            server.stop()
    rows = []
    for ((processes, lp), side), rs in runs.items():
        med = lambda f, rs=rs: statistics.median(f(r) for r in rs)
        cpu = {k: med(lambda r, k=k: r["cpu_ms"][k]) for k in rs[0]["cpu_ms"]}
        rows.append({
            "side": side, "processes": processes, "lp": lp or f"unset ({cores})",
            "throughput": med(lambda r: r["throughput"]), "p50_ms": med(lambda r: r["p50_ms"]),
            "cpu_ms": cpu, "limit": cores / (cpu["render"] / 1e3),
            # Each window's throughput against its own bound, then the median.
            "of_limit": med(lambda r: r["throughput"] * r["cpu_ms"]["render"] / 1e3 / cores),
            "of_budget": med(lambda r: r["throughput"] * (r["cpu_ms"]["render"] + r["cpu_ms"]["web"]) / 1e3 / cores),
            "busy": med(lambda r: r["busy"]),
        })
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    print(f"default scene, MSAA 0, PNG cache off, {args.connections} connections, {args.seconds:g} s windows, "
          f"{args.rounds} round(s) (medians), {cores} cores, load {os.getloadavg()[0]:.2f}\n")
    print("| side | processes | LP_NUM_THREADS | renders/s | p50 ms | render CPU-ms | web CPU-ms | client CPU-ms "
          "| other CPU-ms | limit /s | of limit | of budget | cores busy |")
    print("|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        c = r["cpu_ms"]
        print(f"| {r['side']} | {r['processes']} | {r['lp']} | {r['throughput']:.1f} | {r['p50_ms']:.1f} "
              f"| {c['render']:.1f} | {c['web']:.1f} | {c['client']:.2f} | {c['other']:.1f} | {r['limit']:.0f} "
              f"| {r['of_limit']:.0%} | {r['of_budget']:.0%} | {r['busy']:.2f} |")


if __name__ == "__main__":
    main()
