"""The event loop only does I/O (issue 25): while a live server takes the heaviest uploads
and batches a student can send, a probe asks /livez every 20 ms, and no answer takes over
1 s, the 99th percentile under 50 ms (the issue's own figures).  The web process's peak
RSS is sampled beside it and printed (docs/reliability.md records the figures).

Cases: four 32 MiB OBJs at once, a cubemap of six 4096² faces, and a batch that streams
its PNGs (the GLB chain and the refused 32 × 4096² batch are tests/robustness/
test_adversary.py's).  The probed cases are marked ``serial``: `make test` runs them after
the parallel run, alone, since their figures are the service's and another test process
sharing the two cores would be measured with them.
"""

from __future__ import annotations

import io
import json
import multiprocessing as mp
import os
import signal
import time
import zipfile
from concurrent.futures import ThreadPoolExecutor

import httpx2 as httpx
import numpy as np
import pytest
from PIL import Image

from tests.live import LiveServer, wait_until

MAX_STALL_S, P99_S = 1.0, 0.050  # the figures
MIN_PROBES = 100  # 2 s of probes at least
_MP = mp.get_context("spawn")
MiB = 1024 * 1024


def _probe(url: str, pid: int, stop, conn) -> None:
    """The probe's own process (the test's upload threads would hold its GIL): /livez every
    20 ms until told to stop and at least MIN_PROBES times (a case answered in 50 ms is
    probed on: the percentile of two probes would be their maximum), and the web
    process's VmRSS beside it."""
    def rss() -> int:
        with open(f"/proc/{pid}/status") as f:
            return next((int(line.split()[1]) * 1024 for line in f if line.startswith("VmRSS:")), 0)

    latencies, peak = [], 0
    with httpx.Client(base_url=url, timeout=30) as client:
        while not stop.is_set() or len(latencies) < MIN_PROBES:
            t0 = time.perf_counter()
            assert client.get("/livez").status_code == 200
            latencies.append(time.perf_counter() - t0)
            peak = max(peak, rss())
            if len(latencies) == 1:
                conn.send("started")
            time.sleep(max(0.0, 0.020 - (time.perf_counter() - t0)))
    conn.send((latencies, peak))


class Probe:
    """Polls /livez every 20 ms from a process of its own, and the web process's VmRSS."""

    def __init__(self, server: LiveServer) -> None:
        self._stop = _MP.Event()
        self._conn, child = _MP.Pipe()
        self._process = _MP.Process(target=_probe, args=(server.url, server.process.pid, self._stop, child), daemon=True)

    def __enter__(self) -> "Probe":
        self._process.start()
        assert self._conn.poll(60) and self._conn.recv() == "started"  # probing before the case starts
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self.latencies, self.peak_rss = self._conn.recv()
        self._process.join()

    def check(self, what: str) -> None:
        lat = np.array(self.latencies)
        worst, p99 = float(lat.max()), float(np.percentile(lat, 99))
        print(f"\n{what}: {len(lat)} probes, longest /livez {worst * 1e3:.1f} ms, p99 {p99 * 1e3:.1f} ms, "
              f"web RSS peak {self.peak_rss / MiB:.0f} MiB")
        assert worst < MAX_STALL_S and p99 < P99_S, (what, worst, p99)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    s = LiveServer(workers=1, data_dir=tmp_path_factory.mktemp("loop"), cpu_workers="2", log_level="WARNING")
    yield s
    s.stop()


def big_obj(target: int) -> bytes:
    """A grid OBJ of just under ``target`` bytes (six-decimal coordinates): ~850,000 triangles at 32 MiB."""
    n = int((target / 74) ** 0.5)
    y, x = np.mgrid[0:n, 0:n] / n
    v = np.stack([x.ravel(), y.ravel(), (np.sin(9 * x) * np.cos(7 * y)).ravel() * 0.1], axis=1)
    lines = [b"v %.6f %.6f %.6f" % tuple(p) for p in v]
    i = (np.arange(n - 1)[:, None] * n + np.arange(n - 1)[None, :]).ravel() + 1
    quads = np.stack([i, i + 1, i + n, i + 1, i + n + 1, i + n], axis=1).reshape(-1, 3)
    lines += [b"f %d %d %d" % tuple(f) for f in quads]
    data = b"\n".join(lines) + b"\n"
    assert len(data) <= target, len(data)
    return data


def face_png(side: int, seed: int) -> bytes:
    """A smooth face (a small PNG that decodes to side² × 3 bytes)."""
    ramp = (np.arange(side, dtype=np.uint32) * 255 // side).astype(np.uint8)
    img = np.stack([np.broadcast_to(ramp[None, :], (side, side)), np.broadcast_to(ramp[:, None], (side, side)),
                    np.full((side, side), seed * 40, np.uint8)], axis=-1)
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(img)).save(buf, "PNG")
    return buf.getvalue()


# A scene of noise (a student's hash in the fragment shader), 16-bit: ~6 bytes a pixel even as PNG.
NOISE = ("#version 410 core\nout vec4 c;\nvoid main() {\n    vec2 p = gl_FragCoord.xy;\n"
         "    c = vec4(fract(sin(dot(p, vec2(12.9898, 78.233))) * 43758.5453), fract(p.x * 0.618), fract(p.y * 0.377), 1.0);\n}\n")


def noisy(side: int) -> dict:
    return {"width": side, "height": side, "msaa": 0, "shader": {"fragment": NOISE},
            "quality": {"precision": "rgba16f", "png_bits": 16}}


@pytest.mark.serial
def test_four_32_mib_objs_at_once(server):
    data = big_obj(server_limit(server) - 4096)
    with Probe(server) as probe, httpx.Client(base_url=server.url, timeout=300) as client:
        with ThreadPoolExecutor(4) as ex:
            answers = list(ex.map(lambda k: client.post("/v1/assets", files={"file": (f"big{k}.obj", data)}), range(4)))
    # Four at once with two CPU workers: all stored (two run, two wait; the queue holds 8).
    assert all(r.status_code in (200, 201) for r in answers), \
        [r.text[:200] for r in answers]
    assert answers[0].json()["faces"] > 800_000
    probe.check(f"four {len(data) / MiB:.1f} MiB OBJs at once")


def server_limit(server) -> int:
    return 32 * MiB  # SHADEPLAY_MAX_UPLOAD_BYTES's default, which the server runs with


@pytest.mark.serial
def test_a_cubemap_of_six_4096_faces(server):
    files = {f: (f"{f}.png", face_png(4096, i)) for i, f in enumerate(("px", "nx", "py", "ny", "pz", "nz"))}
    with Probe(server) as probe:
        r = server.client.post("/v1/assets", files=files, timeout=300)
    assert r.status_code in (200, 201) and r.json()["face_size"] == 4096, r.text
    uploaded = sum(len(v[1]) for v in files.values())
    # Stored compressed: a few times the upload at most, not the 288 MiB of raw faces.
    assert r.json()["bytes"] < 8 * uploaded, (r.json()["bytes"], uploaded)
    probe.check(f"a cubemap of six 4096² faces ({uploaded / 1024:.0f} KiB)")


@pytest.mark.serial
def test_a_batch_streams_its_pngs(server):
    scenes = [dict(noisy(1024), width=1024 + i) for i in range(6)]
    with Probe(server) as probe:
        with server.client.stream("POST", "/v1/render/batch", json={"scenes": scenes}, timeout=300) as r:
            assert r.status_code == 200 and "x-shadeplay-failed" not in r.headers
            body = b"".join(r.iter_bytes())
    zf = zipfile.ZipFile(io.BytesIO(body))
    manifest = json.loads(zf.read("manifest.json"))
    assert manifest["ok"] == 6 and zf.namelist()[-1] == "manifest.json", manifest
    assert all(e["attempts"] >= 1 for e in manifest["results"])
    probe.check(f"a streamed batch of six noisy 16-bit 1024² scenes ({len(body) / MiB:.0f} MiB)")


# --- the CPU pool: bounded, replaced when a process dies, never GL -------------------------


@pytest.fixture(scope="module")
def one_worker(tmp_path_factory):
    """One CPU worker and no queue: a second upload while one is parsed is refused."""
    s = LiveServer(workers=1, data_dir=tmp_path_factory.mktemp("cpu"), cpu_workers="1", cpu_queue="0", log_level="WARNING")
    yield s
    s.stop()


def _children(pid: int) -> list[int]:
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    if int(f.read().rsplit(")", 1)[1].split()[1]) == pid:
                        out.append(int(entry))
            except (OSError, ValueError):
                pass
    return out


def cpu_worker_pids(server: LiveServer) -> list[int]:
    """The web process's spawned children that are not render processes."""
    render = set(server.client.get("/healthz").json()["worker_pids"])
    pids = []
    for pid in _children(server.process.pid):
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            if b"spawn_main" in f.read() and pid not in render:
                pids.append(pid)
    return pids


def cpu_ticks(pid: int) -> int:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])


def busy_worker(server: LiveServer) -> int:
    """Waits until a CPU worker is working (its CPU time climbing by half a second), and
    returns its pid: the state the process reports, not a guess at how long that takes."""
    pids = wait_until(lambda: cpu_worker_pids(server), what="a CPU worker")
    start = {p: cpu_ticks(p) for p in pids}
    hz = os.sysconf("SC_CLK_TCK")
    return wait_until(lambda: next((p for p in pids if cpu_ticks(p) - start[p] > hz // 2), None), timeout=120,
                      what="a CPU worker at work")


def test_cpu_workers_never_load_gl(one_worker):
    r = one_worker.client.post("/v1/assets", files={"file": ("t.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")})
    assert r.status_code in (200, 201), r.text
    pids = cpu_worker_pids(one_worker)
    assert pids
    for pid in pids:
        with open(f"/proc/{pid}/maps") as f:
            maps = f.read()
        assert not any(lib in maps for lib in ("libEGL", "libGL", "moderngl", "libgallium")), pid
    # The check can fail: a render process maps them.
    render = one_worker.client.get("/healthz").json()["worker_pids"][0]
    with open(f"/proc/{render}/maps") as f:
        assert "libEGL" in f.read()


def test_past_the_pool_and_its_queue_is_503_busy(one_worker):
    data = big_obj(12 * MiB)
    with ThreadPoolExecutor(1) as ex:
        first = ex.submit(lambda: httpx.post(one_worker.url + "/v1/assets", files={"file": ("a.obj", data)}, timeout=300))
        busy_worker(one_worker)
        r = one_worker.client.post("/v1/assets", files={"file": ("b.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")})
        assert r.status_code == 503 and r.json()["type"] == "busy" and int(r.headers["retry-after"]) >= 1, r.text
        assert "SHADEPLAY_CPU_WORKERS" in r.json()["message"] and "SHADEPLAY_CPU_QUEUE" in r.json()["message"]
        assert first.result().status_code in (200, 201), first.result().text


def test_a_killed_cpu_worker_is_a_503_to_retry_and_is_replaced(one_worker):
    data = big_obj(11 * MiB)  # not the mesh above: stored anew
    with ThreadPoolExecutor(1) as ex:
        upload = ex.submit(lambda: httpx.post(one_worker.url + "/v1/assets", files={"file": ("k.obj", data)}, timeout=300))
        victim = busy_worker(one_worker)
        os.kill(victim, signal.SIGKILL)
        r = upload.result()
    assert r.status_code == 503 and r.json()["type"] == "worker_lost" and r.headers["retry-after"], r.text
    # Replaced: the same upload, sent again, is stored by a new process.
    again = httpx.post(one_worker.url + "/v1/assets", files={"file": ("k.obj", data)}, timeout=300)
    assert again.status_code == 201, again.text
    assert victim not in cpu_worker_pids(one_worker)
    assert one_worker.client.get("/livez").status_code == 200
