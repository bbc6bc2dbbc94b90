"""A bounded soak: 5,000 renders across variants through a real server; the render
processes' resident memory and live GL objects stay flat.  Figures: docs/reliability.md."""

from __future__ import annotations

import itertools
import json
import os
import threading
from pathlib import Path

from tests.live import LiveServer

RENDERS = int(os.environ.get("SHADEPLAY_SOAK_RENDERS", "5000"))
SHADINGS = ["flat", "gouraud", "phong"]
LIGHTINGS = ["lambert", "phong", "blinn_phong", "cel", "normalized_phong", "ggx"]
MESHES = [{"primitive": "sphere", "subdivisions": 3}, {"primitive": "torus"}, {"primitive": "cube"}, {"primitive": "plane"}]
LIGHTS = [[{"type": "point", "position": [2, 3, 4]}], [{"type": "spot", "position": [0, 1, 3]}, {"type": "directional"}]]


def variants():
    for i, (shading, lighting, mesh, lights) in enumerate(itertools.cycle(itertools.product(SHADINGS, LIGHTINGS, MESHES, LIGHTS))):
        # The background changes every time, so every request renders (no PNG cache hit).
        yield {"shading": shading, "lighting": lighting, "mesh": mesh, "lights": lights, "width": 48, "height": 48,
               "background": [0, 0, (i % 1000) / 1000]}


def rss(pid: int) -> int:
    return int(Path(f"/proc/{pid}/statm").read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def test_soak_memory_and_gl_objects_stay_flat(tmp_path):
    server = LiveServer(workers=2, data_dir=tmp_path, png_cache_bytes="0",
                        log_level="WARNING")
    samples, errors = [], []
    try:
        pids = server.client.get("/healthz").json()["worker_pids"]
        gen = variants()
        lock = threading.Lock()
        done = [0]

        def client_loop(n):
            import httpx2 as httpx

            with httpx.Client(base_url=server.url, timeout=60) as c:
                for _ in range(n):
                    with lock:
                        body = next(gen)
                    r = c.post("/v1/render", json=body)
                    if r.status_code != 200:
                        errors.append((r.status_code, r.text[:200]))
                    with lock:
                        done[0] += 1

        checkpoints = 10
        per = RENDERS // checkpoints
        for k in range(checkpoints):
            threads = [threading.Thread(target=client_loop, args=(per // 2,)) for _ in range(2)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            resources = server.client.get("/healthz").json()["gl"]["resources"]
            samples.append({"renders": done[0], "rss_mib": [round(rss(p) / 2**20, 1) for p in pids], "gl": resources})
    finally:
        server.stop()
    (tmp_path / "soak.json").write_text(json.dumps(samples, indent=1))
    print(json.dumps(samples))
    assert not errors, errors[:3]
    assert samples[-1]["renders"] >= RENDERS - checkpoints
    # After the first tenth every variant has been seen: from there on, flat.
    settled = samples[1:]
    for w in range(2):
        series = [s["rss_mib"][w] for s in settled]
        assert max(series) - min(series) < 32, series  # MiB
    kinds = settled[0]["gl"].keys()
    for kind in kinds:
        counts = [s["gl"][kind] for s in settled]
        assert max(counts) - min(counts) <= 2 and max(counts) <= 64, (kind, counts)
