"""The playground while you drag (docs/playground.md, docs/benchmarks.md).

    .venv/bin/python -m bench.playground [--seconds 3] [--runs 3] [--preview 0.5] [--json out.json] [--smoke]

Starts `python -m server` (2 render processes) and Debian's chromium through Playwright,
then scripts, per run, a slider drag (shininess, back and forth) and an orbit (a drag on
the image), each for --seconds, a pointer move every 16 ms.  The page records when each
input changed the scene (its version) and when each image was shown (decoded, on screen),
so that the figures are the page's own:

* time to first image: from navigation start to the first full-quality image shown, on a
  fresh tab (a new browser context: nothing cached); "cold" is the service's first page
  (its programs compiled then), "warm" the median of --runs fresh tabs after it;
* images/s: new images shown during the drag, over its duration;
* input to image: for every input, the time until an image of that state or a newer one is
  shown (p50, p95);
* release to full: from the pointer's release to the full-quality image shown;
* transport: the round trip the page saw minus the server's own time (Server-Timing), the
  cost of fetch per render.

Targets: ≥ 15 images/s, p50 ≤ 100 ms, p95 ≤ 200 ms, release to full ≤ 300 ms.
``--smoke``: one run of 0.5 s gestures after a 0.3 s warm-up.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from bench import SMOKE_HELP
from support.live import LiveServer

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"]

# In the page: mark the release, and gather what one gesture did.
MARK = "() => { const p = window.__playground; p.mark = performance.now(); p.mark0 = p.live.stats.inputs.length; }"
RELEASED = """() => new Promise((resolve) => {
  const p = window.__playground, t = performance.now();
  const v = p.live.version;
  const check = () => {
    const f = p.live.stats.frames.find(([ver, at, full]) => full && ver >= v && at >= t);
    if (f) resolve(f[1] - t); else setTimeout(check, 2);
  };
  check();
})"""
# When the first full-quality image was shown (ms since the tab's navigation began).
FIRST = "() => { const f = window.__playground.live.stats.frames.find((x) => x[2]); return f ? f[1] : null; }"
READY = "() => window.__playground && window.__playground.appliedFull > 0"
SUMMARY = """([t0, t1]) => {
  const s = window.__playground.live.stats;
  const inputs = s.inputs.filter(([v, t]) => t >= t0 && t <= t1);
  const frames = s.frames.filter(([v, t]) => t >= t0 && t <= t1);
  const lat = inputs.map(([v, t]) => { const f = s.frames.find(([fv, ft]) => fv >= v && ft >= t); return f ? f[1] - t : null; }).filter((x) => x != null);
  const rtt = s.rtt.slice(-frames.length).map(([r, server]) => r - server);
  return { inputs: inputs.length, frames: frames.length, previews: frames.filter((f) => !f[2]).length, latencies: lat, overhead: rtt, maxInflight: window.__playground.live.maxInflight };
}"""


def pct(values, q):
    if not values:
        return float("nan")
    values = sorted(values)
    return values[min(len(values) - 1, int(round(q / 100 * (len(values) - 1))))]


def first_image(browser, url: str) -> float:
    """A fresh tab's time to its first full image."""
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        page = context.new_page()
        page.goto(url)
        page.wait_for_function(READY)
        return page.evaluate(FIRST)
    finally:
        context.close()


def gesture(page, kind: str, seconds: float) -> dict:
    if kind == "slider":
        box = page.locator('#controls .field[data-loc="material.shininess"] input[type=range]').bounding_box()
        x0, x1, y = box["x"] + 8, box["x"] + box["width"] - 8, box["y"] + box["height"] / 2
        path = lambda u: (x0 + (x1 - x0) * (0.05 + 0.4 * (1 - abs(1 - 2 * (u % 1)))), y)  # 5 %..45 % and back
    else:
        box = page.locator("#image").bounding_box()
        cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        path = lambda u: (cx + 0.35 * box["width"] * (1 - abs(1 - 2 * (u % 1))) - 0.17 * box["width"], cy + 20 * ((u * 2) % 1))
    page.mouse.move(*path(0))
    page.mouse.down()
    t0 = page.evaluate("() => performance.now()")
    start = time.perf_counter()
    next_at = start
    while (elapsed := time.perf_counter() - start) < seconds:
        page.mouse.move(*path(elapsed / 1.5))  # one sweep each way every 1.5 s
        next_at += 1 / 60  # a move every 16.7 ms, or as fast as the browser takes them
        time.sleep(max(0.0, next_at - time.perf_counter()))
    t1 = page.evaluate("() => performance.now()")
    page.mouse.up()
    release_ms = page.evaluate(RELEASED)
    out = page.evaluate(SUMMARY, [t0, t1])
    out.update(duration_s=(t1 - t0) / 1e3, release_ms=release_ms)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--preview", default="0.5", help="the page's preview setting: 0.5, 0.25 or 1 (none)")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = ap.parse_args()
    warm_up = 1.0
    if args.smoke:
        args.seconds, args.runs, warm_up = 0.5, 1, 0.3
    from playwright.sync_api import sync_playwright

    tmp = Path(tempfile.mkdtemp(prefix="shadeplay-bench-"))
    server = LiveServer(workers=2, data_dir=tmp)
    results = {"slider": [], "orbit": []}
    first: dict = {}
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
            first["cold"] = first_image(browser, server.url + "/")
            first["warm"] = [first_image(browser, server.url + "/") for _ in range(args.runs)]
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(server.url + "/")
            page.wait_for_function(READY)
            page.select_option("#preview-quality", args.preview)
            for kind in ("slider", "orbit"):
                gesture(page, kind, warm_up)  # warm-up: the preview program and sizes
            for _ in range(args.runs):
                for kind in ("slider", "orbit"):
                    results[kind].append(gesture(page, kind, args.seconds))
            browser.close()
    finally:
        server.stop()

    table = []
    for kind, runs in results.items():
        lat = [x for r in runs for x in r["latencies"]]
        overhead = [x for r in runs for x in r["overhead"]]
        row = {
            "gesture": kind,
            "images_per_s": statistics.median(r["frames"] / r["duration_s"] for r in runs),
            "inputs_per_s": statistics.median(r["inputs"] / r["duration_s"] for r in runs),
            "p50_ms": pct(lat, 50),
            "p95_ms": pct(lat, 95),
            "release_to_full_ms": statistics.median(r["release_ms"] for r in runs),
            "release_to_full_max_ms": max(r["release_ms"] for r in runs),
            "transport_ms_p50": pct(overhead, 50),
            "max_inflight": max(r["maxInflight"] for r in runs),
        }
        table.append(row)
    print(f"preview {args.preview}, {args.runs} runs of {args.seconds:g} s per gesture, 2 render processes")
    print(f"time to first image: cold {first['cold']:.0f} ms (the service's first page), "
          f"warm {statistics.median(first['warm']):.0f} ms (median of {len(first['warm'])} fresh tabs)")
    print("| gesture | images/s | inputs/s | input→image p50 | p95 | release→full (median, max) | fetch overhead p50 | renders in flight |")
    print("|---|---|---|---|---|---|---|---|")
    for r in table:
        print(f"| {r['gesture']} | {r['images_per_s']:.1f} | {r['inputs_per_s']:.0f} | {r['p50_ms']:.0f} ms | {r['p95_ms']:.0f} ms | "
              f"{r['release_to_full_ms']:.0f} ms, {r['release_to_full_max_ms']:.0f} ms | {r['transport_ms_p50']:.1f} ms | ≤ {r['max_inflight']} |")
    if args.json:
        args.json.write_text(json.dumps({"first_image_ms": first, "table": table, "runs": results}, indent=1))


if __name__ == "__main__":
    main()
