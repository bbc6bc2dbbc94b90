"""The HTTP stack, measured at the client (docs/benchmarks.md, "The HTTP stack").

    .venv/bin/python -m bench.http_stack [--rounds 5] [--repeats 200] [--renders 20] [--side 256] [--json out.json] [--smoke]

Each contender is the service's app (create_app, one render process, PNG cache off, the
default INFO access log to a file) in a web process of its own on loopback:

  a  h11 + BaseHTTPMiddleware   the stack before issue 31: uvicorn, h11, asyncio, request_context
                                as ``@app.middleware("http")`` and Deadline with a task per request
                                (both kept here, as they were, to measure against)
  b  h11 + ASGI                 the same server; RequestContext and Deadline as they are now
                                (plain ASGI; Deadline a timer, no task)
  c  httptools + asyncio        b's app on uvicorn's httptools parser
  d  httptools + uvloop         ... and uvloop: what ``python -m server`` runs (server.__main__.serve)
  e  granian + uvloop           b's app on granian (Rust, hyper), its embedded server; a
                                bench-only peer, skipped where granian is not installed

One keep-alive connection per contender, a raw socket (a prepared request, the answer read
by its Content-Length: no client library's cost in the figures), in rounds: each round runs
every contender in turn, ``--repeats`` of each of

  livez   GET /livez
  304     POST /v1/render with If-None-Match: answered from the ETag, no render
  render  POST /v1/render at side² (``--renders`` of them): the client's time less the
          handler's own (Server-Timing ``total``), i.e. what the HTTP stack adds to a render

It prints the medians over all rounds, each contender's median over rounds of its per-round
ratio to contender a, and the web process's CPU per request (all its threads, from
/proc/PID/task/*/schedstat), which tells the process's work from waiting.  ``--smoke``: one
round of 5 requests, 2 renders at 64².
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import re
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

from bench import SMOKE_HELP
from support.live import free_port, wait_until

ROOT = Path(__file__).resolve().parents[1]
med = statistics.median

CONTENDERS = {
    "a": {"name": "h11 + BaseHTTPMiddleware", "parser": "h11", "loop": "asyncio", "legacy": True},
    "b": {"name": "h11 + ASGI", "parser": "h11", "loop": "asyncio"},
    "c": {"name": "httptools + asyncio", "parser": "httptools", "loop": "asyncio"},
    "d": {"name": "httptools + uvloop", "parser": "httptools", "loop": "uvloop"},
    "e": {"name": "granian + uvloop", "server": "granian"},
}
KINDS = ("livez", "304", "render")


# --- The web process of one contender -----------------------------------------------------

def legacy_request_context(metrics):
    """request_context as it was (server/app.py before issue 31), for BaseHTTPMiddleware."""
    import logging

    from server.logs import request_id_var

    access_log = logging.getLogger("shadeplay.access")

    async def request_context(request, call_next):
        rid = (request.headers.get("x-request-id") or uuid.uuid4().hex)[:128]
        request.state.request_id = rid
        token = request_id_var.set(rid)
        t0 = time.perf_counter()
        try:
            response = await call_next(request)
        finally:
            request_id_var.reset(token)
        response.headers["X-Request-Id"] = rid
        route = request.scope.get("route")
        label = getattr(route, "path", None) or "unmatched"
        metrics.requests.labels(request.method, label, str(response.status_code)).inc()
        identity = getattr(request.state, "identity", None)
        access_log.info("request", extra={
            "method": request.method, "path": request.url.path, "status": response.status_code,
            "duration_ms": round((time.perf_counter() - t0) * 1e3, 3), "request_id": rid,
            "identity": identity.name if identity is not None else None})
        return response

    return request_context


class LegacyDeadline:
    """server/api/deadline.py as it was: the handler in a task of its own, awaited with
    asyncio.wait(timeout=budget).  (The 504 path is left out: it never runs here.)"""

    def __init__(self, app, settings) -> None:
        self.app, self.settings = app, settings

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        budget = self.settings.budget_s(scope["path"])
        state = {"started": False, "abandoned": False}

        async def guarded_send(message) -> None:
            if state["abandoned"]:
                return
            if message["type"] == "http.response.start":
                state["started"] = True
            await send(message)

        task = asyncio.ensure_future(self.app(scope, receive, guarded_send))
        done, _ = await asyncio.wait({task}, timeout=budget)
        if done or state["started"]:
            return await task
        raise RuntimeError("a bench request ran past its budget")


def install_legacy(app, settings) -> None:
    from starlette.middleware import Middleware
    from starlette.middleware.base import BaseHTTPMiddleware

    from server.api.context import RequestContext
    from server.api.deadline import Deadline

    swap = {RequestContext: Middleware(BaseHTTPMiddleware, dispatch=legacy_request_context(app.state.metrics)),
            Deadline: Middleware(LegacyDeadline, settings=settings)}
    app.user_middleware[:] = [swap.get(m.cls, m) for m in app.user_middleware]


def serve_granian(app, settings) -> None:
    import uvloop
    from granian.constants import HTTPModes, Interfaces
    from granian.http import HTTP1Settings
    from granian.server.embed import Server

    server = Server(app, address=settings.host, port=settings.port, interface=Interfaces.ASGI, http=HTTPModes.http1,
                    log_access=False, http1_settings=HTTP1Settings(header_read_timeout=int(settings.header_timeout_s * 1e3)))

    async def run() -> None:
        asyncio.get_running_loop().add_signal_handler(signal.SIGTERM, server.stop)
        await server.serve()

    uvloop.run(run())


def serve(key: str, port: int) -> None:
    from server.__main__ import serve as serve_uvicorn
    from server.app import create_app
    from server.config import Settings

    spec = CONTENDERS[key]
    settings = Settings(port=port)  # the rest from SHADEPLAY_* in the environment
    app = create_app(settings)
    if spec.get("legacy"):
        install_legacy(app, settings)
    if spec.get("server") == "granian":
        serve_granian(app, settings)
    else:
        serve_uvicorn(app, settings, spec["parser"], spec["loop"])


# --- The client ---------------------------------------------------------------------------

class Connection:
    """One keep-alive connection; ``request`` sends prepared bytes and reads the answer."""

    def __init__(self, port: int) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=60)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.buf = b""

    def request(self, raw: bytes) -> tuple[float, int, dict[str, str]]:
        t0 = time.perf_counter()
        self.sock.sendall(raw)
        while (end := self.buf.find(b"\r\n\r\n")) < 0:
            self._read()
        head, self.buf = self.buf[:end].decode("latin-1"), self.buf[end + 4:]
        status_line, *lines = head.split("\r\n")
        status = int(status_line.split()[1])
        headers = {k.strip().lower(): v.strip() for k, _, v in (line.partition(":") for line in lines)}
        length = 0 if status in (204, 304) else int(headers["content-length"])
        while len(self.buf) < length:
            self._read()
        self.buf = self.buf[length:]
        return (time.perf_counter() - t0) * 1e3, status, headers

    def _read(self) -> None:
        chunk = self.sock.recv(1 << 20)
        if not chunk:
            raise ConnectionError("the server closed the connection")
        self.buf += chunk

    def close(self) -> None:
        self.sock.close()


def http_request(method: str, path: str, body: bytes = b"", **headers: str) -> bytes:
    lines = [f"{method} {path} HTTP/1.1", "Host: 127.0.0.1"]
    if body:
        lines += ["Content-Type: application/json", f"Content-Length: {len(body)}"]
    lines += [f"{k.replace('_', '-')}: {v}" for k, v in headers.items()]
    return ("\r\n".join(lines) + "\r\n\r\n").encode() + body


def total_ms(headers: dict[str, str]) -> float:
    return float(re.search(r"total;dur=([0-9.]+)", headers["server-timing"]).group(1))


def cpu_ns(pid: int) -> int:
    """CPU time of all of ``pid``'s threads so far (ns)."""
    total = 0
    for task in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{task}/schedstat") as f:
                total += int(f.read().split()[0])
        except (FileNotFoundError, ProcessLookupError):
            pass  # a thread that ended
    return total


class Contender:
    def __init__(self, key: str, data: Path) -> None:
        self.key, self.port = key, free_port()
        self.log = open(data / f"{key}.log", "w")  # noqa: SIM115 - closed by stop()
        env = dict(os.environ, SHADEPLAY_WORKERS="1", SHADEPLAY_PNG_CACHE_BYTES="0", SHADEPLAY_LOG_LEVEL="INFO",
                   SHADEPLAY_ASSET_DIR=str(data / f"{key}-assets"), SHADEPLAY_JOBS_DB=str(data / f"{key}.db"))
        # A session of its own, so that stop() ends its render processes with it.
        self.process = subprocess.Popen([sys.executable, "-m", "bench.http_stack", "--serve", key, "--port", str(self.port)],
                                        cwd=ROOT, env=env, stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)

    def ready(self) -> bool:
        if self.process.poll() is not None:
            raise RuntimeError(f"contender {self.key} exited: {Path(self.log.name).read_text()[-3000:]}")
        try:
            conn = Connection(self.port)
        except OSError:
            return False
        try:
            return conn.request(http_request("GET", "/readyz"))[1] == 200
        except OSError:
            return False
        finally:
            conn.close()

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(30)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()
        self.log.close()


def measure(c: Contender, requests: dict[str, bytes], repeats: int, renders: int) -> dict:
    conn = Connection(c.port)
    try:
        conn.request(requests["livez"])  # the connection open and used before timing
        out: dict[str, list[float]] = {}
        cpu: dict[str, float] = {}
        for kind, n in (("livez", repeats), ("304", repeats), ("render", renders)):
            raw = requests[kind]
            xs = []
            c0 = cpu_ns(c.process.pid)
            for _ in range(n):
                dt, status, headers = conn.request(raw)
                assert status == {"livez": 200, "304": 304, "render": 200}[kind], (c.key, kind, status)
                assert headers.get("x-request-id"), (c.key, kind, headers)
                xs.append(dt - total_ms(headers) if kind == "render" else dt)
            cpu[kind] = (cpu_ns(c.process.pid) - c0) / n / 1e3
            out[kind] = xs
        return {"ms": out, "cpu_us": cpu}
    finally:
        conn.close()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--renders", type=int, default=20)
    ap.add_argument("--side", type=int, default=256)
    ap.add_argument("--only", default="".join(CONTENDERS), help="contenders to run, by letter (default: all)")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    ap.add_argument("--serve", choices=CONTENDERS, help=argparse.SUPPRESS)
    ap.add_argument("--port", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.serve:
        return serve(args.serve, args.port)
    if args.smoke:
        args.rounds, args.repeats, args.renders, args.side = 1, 5, 2, 64
    keys = [k for k in args.only if k in CONTENDERS]
    try:
        import granian  # noqa: F401
    except ImportError:
        print("granian (a bench-only peer) is not installed: contender e left out")
        keys = [k for k in keys if k != "e"]

    load_before = os.getloadavg()
    scene = json.dumps({"width": args.side, "height": args.side, "msaa": 0}).encode()
    requests = {"livez": http_request("GET", "/livez"), "render": http_request("POST", "/v1/render", scene)}
    runs = {k: {kind: [] for kind in KINDS} for k in keys}
    per_round = {k: {kind: [] for kind in KINDS} for k in keys}
    cpu = {k: {kind: [] for kind in KINDS} for k in keys}
    with tempfile.TemporaryDirectory(prefix="shadeplay-http-") as tmp:
        contenders = {k: Contender(k, Path(tmp)) for k in keys}  # started together, waited for together
        try:
            for c in contenders.values():
                wait_until(c.ready, 180, f"contender {c.key} ready", poll=0.1)
            # Each contender's ETag of the scene (the same everywhere), and its program compiled.
            for c in contenders.values():
                conn = Connection(c.port)
                for _ in range(3):
                    headers = conn.request(requests["render"])[2]
                conn.close()
            requests["304"] = http_request("POST", "/v1/render", scene, If_None_Match=headers["etag"])
            for _ in range(args.rounds):
                for k, c in contenders.items():
                    got = measure(c, requests, args.repeats, args.renders)
                    for kind in KINDS:
                        runs[k][kind] += got["ms"][kind]
                        per_round[k][kind].append(med(got["ms"][kind]))
                        cpu[k][kind].append(got["cpu_us"][kind])
        finally:
            for c in contenders.values():
                c.stop()
    report = {
        "side": args.side, "rounds": args.rounds, "repeats": args.repeats, "renders": args.renders,
        "load_before": load_before, "load": os.getloadavg(),
        "contenders": {k: CONTENDERS[k]["name"] for k in keys},
        "median_ms": {k: {kind: med(runs[k][kind]) for kind in KINDS} for k in keys},
        "ratio_to_first": {k: {kind: med([x / y for x, y in zip(per_round[k][kind], per_round[keys[0]][kind])])
                               for kind in KINDS} for k in keys},
        "web_cpu_us": {k: {kind: med(cpu[k][kind]) for kind in KINDS} for k in keys},
    }
    if args.json:
        args.json.write_text(json.dumps(report, indent=1))
    print(markdown(report))


TARGETS = {"livez": 0.5, "304": 1.0, "render": 1.5}


def markdown(r: dict) -> str:
    keys = list(r["contenders"])
    lines = [(f"loopback, one keep-alive connection, raw socket; {r['rounds']} rounds × {r['repeats']} requests "
              f"({r['renders']} renders at {r['side']}²); load {r['load_before'][0]:.2f} before, "
              f"{r['load'][0]:.2f} after (this bench's own processes included)"), "",
             "| contender | /livez ms | 304 ms | render: client − total ms | ÷ " + keys[0] + " (livez, 304, render) "
             "| web CPU µs (livez, 304) |", "|---|---:|---:|---:|---|---|"]
    for k in keys:
        m, q, u = r["median_ms"][k], r["ratio_to_first"][k], r["web_cpu_us"][k]
        lines.append(f"| {k}: {r['contenders'][k]} | {m['livez']:.3f} | {m['304']:.3f} | {m['render']:.3f} "
                     f"| {q['livez']:.2f}, {q['304']:.2f}, {q['render']:.2f} | {u['livez']:.0f}, {u['304']:.0f} |")
    lines += ["", "| target | " + " | ".join(keys) + " |", "|---|" + "---:|" * len(keys)]
    for kind, bound in TARGETS.items():
        cells = [f"{r['median_ms'][k][kind]:.2f}{' ✓' if r['median_ms'][k][kind] <= bound else ''}" for k in keys]
        lines.append(f"| {kind} ≤ {bound:g} ms | " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
