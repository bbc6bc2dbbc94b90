"""The fast path's targets, side by side in one run (docs/benchmarks.md).

    .venv/bin/python -m bench.fastpath [--rounds 5] [--repeats 10] [--side 512] [--json out.json] [--smoke]

The default scene at side², MSAA 0, in rounds (each round runs every contender in turn,
so that a shared machine's load falls on all of them alike):

  service     POST /v1/render over HTTP (loopback, one keep-alive connection, a raw socket)
              to `python -m server --workers 1`, PNG cache off: every request renders
  service 304 the same POST with If-None-Match: answered without a render
  livez       GET /livez: the HTTP stack alone (no render process, no validation)
  inproc      the service's renderer in process: Renderer.render + encode_png
  floor       the naive floor (bench/floor.py): raw moderngl, the same mesh and GLSL, RGB
              readback, Pillow PNG at zlib level 1 with the default strategy
  floor+enc   the same floor with the service's encoder (the optimised floor)
  pyrender    pyrender's OffscreenRenderer.render() alone (bench/peer_pyrender.py)

It prints the medians, the ratios the targets are stated in, and the service's hops:
its Server-Timing phases, and what the client saw beyond the handler's total (HTTP
parsing, the middlewares, the response and the client itself).  ``--smoke``: one round
of one repeat at 64², without pyrender.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench import SMOKE_HELP
from bench.floor import run_floor
from bench.http_stack import Connection, http_request
from server.assets.library import Assets
from server.assets.store import AssetStore
from server.encode import encode_png
from server.gpu.renderer import Renderer
from server.scene.parse import parse_scene
from support.live import LiveServer

ROOT = Path(__file__).resolve().parents[1]

med = statistics.median


RECONNECTS = [0]


class Client:
    """One keep-alive connection through bench/http_stack.py's raw socket (prepared request
    bytes, the answer read by its Content-Length: no client library in the figures),
    reopened untimed when the server has closed it while idle (uvicorn: after 5 s)."""

    def __init__(self, port: int) -> None:
        self.port = port
        self.conn = Connection(port)

    def send(self, raw: bytes) -> tuple[float, int, dict]:
        try:
            return self.conn.request(raw)
        except (BrokenPipeError, ConnectionError):
            RECONNECTS[0] += 1
            self.conn.close()
            self.conn = Connection(self.port)
            return self.conn.request(raw)

    def close(self) -> None:
        self.conn.close()


def timings(header: str) -> dict[str, float]:
    return {k: float(v) for k, v in re.findall(r"(\w+);dur=([0-9.]+)", header)}


def pyrender_render(body: dict, repeats: int) -> list[float]:
    out = subprocess.run(
        [sys.executable, "-m", "bench.peer_pyrender", json.dumps(body), str(repeats)],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )
    if out.returncode != 0:
        print(out.stderr[-2000:], file=sys.stderr)
        return []
    return json.loads(out.stdout.strip().splitlines()[-1])["render"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--side", type=int, default=512)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = ap.parse_args()
    if args.smoke:
        args.rounds, args.repeats, args.side = 1, 1, 64
        print("smoke run: pyrender (a bench-only peer) is left out")
    body = {"width": args.side, "height": args.side, "msaa": 0}
    raw = json.dumps(body).encode()
    assets = Assets(AssetStore(tempfile.mkdtemp(prefix="shadeplay-bench-")))
    scene = parse_scene(body, assets=assets)
    renderer = Renderer(assets=assets)
    renderer.render(scene)

    runs: dict[str, list[float]] = {k: [] for k in ("service", "service 304", "livez", "inproc", "floor", "floor+enc", "pyrender")}
    phases: list[dict[str, float]] = []
    outside: list[float] = []
    server = LiveServer(workers=args.workers, png_cache_bytes="0", log_level="WARNING")
    try:
        client = Client(server.port)
        render, livez = http_request("POST", "/v1/render", raw), http_request("GET", "/livez")
        for _ in range(5):  # JIT the path in the render process, open the connection
            _, status, headers = client.send(render)
        revalidate = http_request("POST", "/v1/render", raw, If_None_Match=headers["etag"])
        for _ in range(args.rounds):
            for _ in range(args.repeats):
                dt, status, headers = client.send(render)
                assert status == 200
                runs["service"].append(dt)
                t = timings(headers["server-timing"])
                phases.append(t)
                outside.append(dt - t["total"])
            for _ in range(args.repeats):
                dt, status, _ = client.send(revalidate)
                assert status == 304
                runs["service 304"].append(dt)
            for _ in range(args.repeats):
                dt, status, _ = client.send(livez)
                assert status == 200
                runs["livez"].append(dt)
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                encode_png(renderer.render(scene).pixels)
                runs["inproc"].append((time.perf_counter() - t0) * 1e3)
            runs["floor"] += run_floor(scene, args.repeats, assets, encoder="pillow")[0]["total"]
            runs["floor+enc"] += run_floor(scene, args.repeats, assets, encoder="service")[0]["total"]
            if not args.smoke:
                runs["pyrender"] += pyrender_render(body, args.repeats)
        client.close()
    finally:
        server.stop()

    m = {k: med(v) for k, v in runs.items() if v}
    hop = {k: med([p.get(k, 0.0) for p in phases]) for k in
           ("validate", "etag", "queue", "compile", "draw", "readback", "encode", "ipc", "total")}
    hop["client − handler"] = med(outside)
    report = {"scene": body, "medians_ms": m, "hops_ms": hop, "n": {k: len(v) for k, v in runs.items()},
              "gl_renderer": renderer.info["renderer"]}
    if args.json:
        args.json.write_text(json.dumps(report, indent=1))
    print(markdown(report))


def markdown(report: dict) -> str:
    m, hop = report["medians_ms"], report["hops_ms"]
    side = report["scene"]["width"]
    lines = [f"GL renderer: `{report['gl_renderer']}`; {side}², MSAA 0; n = {report['n']['service']} per run", "",
             "| run | median ms | × floor | × pyrender render() |", "|---|---:|---:|---:|"]
    for k, v in m.items():
        peer = f"{v / m['pyrender']:.2f}" if "pyrender" in m else "–"
        lines.append(f"| {k} | {v:.1f} | {v / m['floor']:.2f} | {peer} |")
    lines += ["", "| target | measured | target | met |", "|---|---:|---:|---|"]

    def target(name: str, value: float, bound: float, unit: str = "×") -> None:
        lines.append(f"| {name} | {value:.2f}{unit} | ≤ {bound:g}{unit} | {'yes' if value <= bound else 'no'} |")

    if "pyrender" in m:
        target("service ÷ pyrender render()", m["service"] / m["pyrender"], 0.35)
    target("service ÷ naive floor", m["service"] / m["floor"], 1.0)
    target("service ÷ in-process render + encode", m["service"] / m["inproc"], 1.1)
    target("304", m["service 304"], 1.0, " ms")
    target("/livez", m["livez"], 0.5, " ms")
    target("client − the server's total", hop["client − handler"], 1.5, " ms")
    lines += ["", "Hops of the service (medians of its Server-Timing, ms):", "",
              "| " + " | ".join(hop) + " |", "|" + "---:|" * len(hop),
              "| " + " | ".join(f"{v:.2f}" for v in hop.values()) + " |"]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
