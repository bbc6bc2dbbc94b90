"""Side-by-side benchmark, all in one run (results: docs/benchmarks.md).

    make bench                # or: .venv/bin/python bench/run.py [--repeats N] [--json out.json]

Runs, for the same scene and size:
  service   this service end to end: HTTP POST /v1/render to `python -m server --workers 1`
  inproc    its in-process renderer (Renderer.render + PNG encode), phases split
  floor     the raw moderngl floor (bench/floor.py)
  pyrender  pyrender's OffscreenRenderer (bench/peer_pyrender.py), if installed
and the PNG encoder at each zlib level.  Medians are reported with ratios to the floor;
the machines are shared, so absolute times are only indicative.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from server.encode import encode_png  # noqa: E402
from server.gpu.renderer import Renderer  # noqa: E402
from server.scene.parse import parse_scene  # noqa: E402

SCENES = {
    "sphere-512-msaa4": {"width": 512, "height": 512},
    "sphere-512-msaa0": {"width": 512, "height": 512, "msaa": 0},
    "sphere-1024-msaa4": {"width": 1024, "height": 1024},
    "sphere7-512-msaa4": {"width": 512, "height": 512, "mesh": {"primitive": "sphere", "subdivisions": 7}},
}


def med(xs: list[float]) -> float:
    return statistics.median(xs)


def bench_inproc(scene, repeats: int) -> dict[str, list[float]]:
    r = Renderer()
    r.render(scene)  # compile and JIT
    out: dict[str, list[float]] = {"draw": [], "readback": [], "encode": [], "total": []}
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = r.render(scene)
        t1 = time.perf_counter()
        encode_png(res.pixels)
        t2 = time.perf_counter()
        out["draw"].append(res.timings_ms["draw"])
        out["readback"].append(res.timings_ms["readback"])
        out["encode"].append((t2 - t1) * 1e3)
        out["total"].append((t2 - t0) * 1e3)
    return out


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def bench_service(scenes: dict, repeats: int) -> dict[str, dict[str, list[float]]]:
    import httpx2 as httpx

    port = _free_port()
    # The PNG cache is off so every request renders; If-None-Match is timed on its own.
    env = dict(os.environ, SHADEPLAY_WORKERS="1", SHADEPLAY_PNG_CACHE_BYTES="0", SHADEPLAY_LOG_LEVEL="WARNING")
    proc = subprocess.Popen(
        [sys.executable, "-m", "server", "--port", str(port), "--workers", "1"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    results = {}
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=60) as c:
            for _ in range(300):
                try:
                    if c.get("/healthz").status_code == 200:
                        break
                except httpx.TransportError:
                    time.sleep(0.1)
            for name, body in scenes.items():
                etag = c.post("/v1/render", json=body).headers["etag"]
                wall, revalidate = [], []
                for _ in range(repeats):
                    t0 = time.perf_counter()
                    c.post("/v1/render", json=body).raise_for_status()
                    wall.append((time.perf_counter() - t0) * 1e3)
                for _ in range(repeats):
                    t0 = time.perf_counter()
                    assert c.post("/v1/render", json=body, headers={"If-None-Match": etag}).status_code == 304
                    revalidate.append((time.perf_counter() - t0) * 1e3)
                results[name] = {"total": wall}
                results[name + ":304"] = {"total": revalidate}
    finally:
        proc.terminate()
        proc.wait(30)
    return results


def bench_pyrender(body: dict, repeats: int) -> dict | None:
    try:
        import pyrender  # noqa: F401
    except Exception:
        return None
    out = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "peer_pyrender.py"), json.dumps(body), str(repeats)],
        cwd=ROOT,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        capture_output=True,
        text=True,
        timeout=600,
    )
    if out.returncode != 0:
        print(out.stderr[-2000:], file=sys.stderr)
        return None
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench_png_levels(scene, repeats: int) -> list[dict]:
    pixels = Renderer().render(scene).pixels
    rows = []
    for level in (0, 1, 3, 6, 9):
        ts = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            data = encode_png(pixels, compress_level=level)
            ts.append((time.perf_counter() - t0) * 1e3)
        rows.append({"level": level, "ms": med(ts), "bytes": len(data)})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    from floor import run_floor  # bench/floor.py

    report: dict = {"scenes": {}, "png": None}
    service = bench_service(SCENES, args.repeats)
    for name, body in SCENES.items():
        s = parse_scene(body)
        row = {
            "inproc": bench_inproc(s, args.repeats),
            "floor": run_floor(s, args.repeats),
            "service": service[name],
            "service 304": service[name + ":304"],
            "pyrender": bench_pyrender(body, args.repeats) if "msaa0" in name or "sphere7" in name else None,
        }
        report["scenes"][name] = row
    report["png"] = bench_png_levels(parse_scene(SCENES["sphere-512-msaa4"]), args.repeats)
    report["gl_renderer"] = Renderer().info["renderer"]
    if args.json:
        args.json.write_text(json.dumps(report, indent=1))
    print(markdown(report))


def markdown(report: dict) -> str:
    lines = [f"GL renderer: `{report['gl_renderer']}`", ""]
    lines.append("| scene | run | median total ms | draw | readback | encode | × floor |")
    lines.append("|---|---|---:|---:|---:|---:|---:|")
    for name, row in report["scenes"].items():
        floor = med(row["floor"]["total"])
        for run in ("service", "service 304", "inproc", "floor", "pyrender"):
            r = row.get(run)
            if not r:
                continue
            total = med(r["total"])
            part = lambda k: f"{med(r[k]):.1f}" if k in r else "–"  # noqa: E731
            draw = part("draw") if "draw" in r else (f"{med(r['render']):.1f}¹" if "render" in r else "–")
            readback = part("readback") if "readback" in r else ("¹" if "render" in r else "–")
            lines.append(
                f"| {name} | {run} | {total:.1f} | {draw} | {readback} | {part('encode')} | {total / floor:.2f} |"
            )
    lines += [
        "",
        "¹ pyrender's render() draws and reads back in one call.  `service 304`: the same POST",
        "with `If-None-Match` set to the ETag, answered without a render.",
        "",
    ]
    lines.append("| PNG zlib level | median ms | bytes |")
    lines.append("|---:|---:|---:|")
    for p in report["png"]:
        lines.append(f"| {p['level']} | {p['ms']:.2f} | {p['bytes']} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
