"""The adversarial measurement harness of issue 25: one adversarial request against a real
`python -m server` (two render processes) while the service is watched from outside.

While the request runs:

* a probe thread polls GET /livez every 20 ms on a connection of its own (the web
  process's event loop must never be blocked: issue 25 says under 1 s always, p99 50 ms),
  at least MIN_LIVEZ times (a short request's window is extended, so a p99 means one),
  after BASELINE_LIVEZ polls before it (the machine's own figure, recorded beside);
* another renders a 64² scene every 0.2 s, each one different (no PNG cache hit), so a
  render process must stay free for others;
* a sampler reads VmRSS of the web process and of each of its children every 50 ms (the
  children from /proc, not from /healthz, so a process that died and was replaced in the
  meantime is seen too), and VmHWM at the end.

``Adversary.run`` returns a :class:`Record` of the figures; tests/robustness/test_adversary.py
asserts the issue's bounds on them.  Every figure is also printed (``pytest -s``) and, with
SHADEPLAY_FIGURES_DIR set, appended as a JSON line to adversary.jsonl there.
"""

from __future__ import annotations

import json
import os
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import httpx2 as httpx

from tests.live import LiveServer, wait_until

LIVEZ_EVERY_S = 0.02
RENDER_EVERY_S = 0.2
SAMPLE_EVERY_S = 0.05
MIN_LIVEZ = 100  # polls of /livez per record, at least: about 2.5 s
BASELINE_LIVEZ = 50  # polls before the request, for the machine's own figure
MiB = 2**20


@dataclass
class Record:
    name: str
    status: int | None
    error_type: str | None        # the answer's "type" when it is a JSON error
    loc: list | None              # ... and its "loc"
    seconds: float
    livez_count: int
    livez_max_ms: float
    livez_p99_ms: float
    livez_failures: list = field(default_factory=list)
    livez_baseline_p99_ms: float = 0.0  # /livez just before the request, over BASELINE_LIVEZ polls
    render_count: int = 0
    render_max_ms: float = 0.0
    render_failures: list = field(default_factory=list)   # (status or error, text) of non-200 64² renders
    rss_peak_mib: dict = field(default_factory=dict)      # "web", "render <pid>", "other <pid>" -> MiB
    hwm_mib: dict = field(default_factory=dict)           # VmHWM at the end, the same keys
    note: str = ""

    def line(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)


def _status_kib(pid: int, key: str) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(key + ":"):
                return int(line.split()[1])
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return None
    return None


def children(pid: int) -> list[int]:
    """The direct children of ``pid``, from /proc (every thread's children list)."""
    out: list[int] = []
    try:
        for task in os.listdir(f"/proc/{pid}/task"):
            try:
                out += [int(c) for c in Path(f"/proc/{pid}/task/{task}/children").read_text().split()]
            except FileNotFoundError:
                pass
    except FileNotFoundError:
        pass
    return sorted(set(out))


def role(pid: int) -> str:
    """A child's role: "render" once it has loaded Mesa's EGL (its GL context); "other" for
    the CPU pool's processes and a render process still starting; "tracker" for
    multiprocessing's resource tracker (not sampled)."""
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
        if b"resource_tracker" in cmdline:
            return "tracker"
        maps = Path(f"/proc/{pid}/maps").read_text()
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return "gone"
    return "render" if ("libEGL_mesa" in maps or "libgallium" in maps or "swrast_dri" in maps) else "other"


class _Sampler:
    def __init__(self, web_pid: int) -> None:
        self.web_pid = web_pid
        self.peak_kib: dict[int, int] = {}
        self.roles: dict[int, str] = {}
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self.stop.is_set():
            self.sample()
            self.stop.wait(SAMPLE_EVERY_S)

    def sample(self) -> None:
        for pid in [self.web_pid, *children(self.web_pid)]:
            if pid != self.web_pid and self.roles.get(pid) != "render":
                self.roles[pid] = role(pid)  # until a new process has its GL context
            rss = _status_kib(pid, "VmRSS")
            if rss is not None:
                self.peak_kib[pid] = max(self.peak_kib.get(pid, 0), rss)

    def name(self, pid: int) -> str:
        return "web" if pid == self.web_pid else f"{self.roles.get(pid, 'child')} {pid}"

    def finish(self) -> tuple[dict, dict]:
        self.stop.set()
        self.thread.join(10)
        self.sample()
        peaks = {self.name(p): round(k / 1024, 1) for p, k in self.peak_kib.items() if self.roles.get(p) != "tracker"}
        hwm = {}
        for p in self.peak_kib:
            h = _status_kib(p, "VmHWM")
            if h is not None and self.roles.get(p) != "tracker":
                hwm[self.name(p)] = round(h / 1024, 1)
        return peaks, hwm


class _Loop:
    """A thread sending one request every ``every`` seconds on a client of its own."""

    def __init__(self, url: str, every: float, send: Callable[[httpx.Client, int], httpx.Response]) -> None:
        self.client = httpx.Client(base_url=url, timeout=120)
        self.every, self.send = every, send
        self.latencies: list[float] = []
        self.failures: list = []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        i = 0
        while not self.stop.is_set():
            t0 = time.monotonic()
            try:
                r = self.send(self.client, i)
                if r.status_code != 200:
                    self.failures.append((r.status_code, r.text[:200]))
            except httpx.HTTPError as exc:
                self.failures.append((type(exc).__name__, str(exc)[:200]))
            self.latencies.append(time.monotonic() - t0)
            i += 1
            self.stop.wait(max(0.0, self.every - (time.monotonic() - t0)))

    def finish(self) -> tuple[list[float], list]:
        self.stop.set()
        self.thread.join(180)
        self.client.close()
        return self.latencies, self.failures


def _livez(client: httpx.Client, _i: int) -> httpx.Response:
    return client.get("/livez")


def _small_render(client: httpx.Client, i: int) -> httpx.Response:
    # A different background each time: a render, never a PNG cache hit.
    return client.post("/v1/render", json={"width": 64, "height": 64, "background": [0, 0, (i % 997) / 997]})


def _p(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * (len(xs) - 1) + 0.5))] if xs else float("nan")


class Adversary:
    """A live server with two render processes, and ``run`` to measure one request on it."""

    def __init__(self, data_dir: Path | str, workers: int = 2, **env: str) -> None:
        self.server = LiveServer(workers=workers, data_dir=data_dir, **{"log_level": "WARNING", **env})
        self.url = self.server.url
        self.pid = self.server.process.pid
        figures = os.environ.get("SHADEPLAY_FIGURES_DIR")
        self.figures = Path(figures) / "adversary.jsonl" if figures else None
        # The render processes' programs for the probe's scene compiled before any figure.
        assert self.server.client.post("/v1/render", json={"width": 64, "height": 64}).status_code == 200

    def run(self, name: str, request: Callable[[httpx.Client], httpx.Response], timeout: float = 660.0,
            note: str = "") -> Record:
        """Send ``request`` (given a client of its own) while the probes and the sampler run."""
        sampler = _Sampler(self.pid)
        sampler.thread.start()
        livez = _Loop(self.url, LIVEZ_EVERY_S, _livez)
        renders = _Loop(self.url, RENDER_EVERY_S, _small_render)
        # A baseline first: /livez on this machine now, before the request (a loaded machine
        # shows here, not as the request's fault).
        wait_until(lambda: len(livez.latencies) >= BASELINE_LIVEZ and len(renders.latencies) >= 1, 60, "the probes answering")
        first = len(livez.latencies)
        baseline = livez.latencies[:first]
        status = error_type = loc = None
        t0 = time.monotonic()
        try:
            with httpx.Client(base_url=self.url, timeout=timeout) as client:
                r = request(client)
            status = r.status_code
            if r.headers.get("content-type", "").startswith("application/json") and status >= 400:
                body = r.json()
                error_type, loc = body.get("type"), body.get("loc")
        except httpx.HTTPError as exc:
            error_type = f"{type(exc).__name__}: {exc}"[:300]
        seconds = time.monotonic() - t0
        # The probes go on until the service has settled (one more 64² render after the
        # answer) and /livez has been polled often enough for a p99 (one slow poll in 100
        # is allowed; over fewer polls the p99 would be the maximum).
        settled = len(renders.latencies) + 1
        wait_until(lambda: len(renders.latencies) >= settled and len(livez.latencies) - first >= MIN_LIVEZ, 180,
                   "a 64² render after the answer, and enough /livez polls", poll=0.05)
        live_lat, live_fail = livez.finish()
        live_lat = live_lat[first:]
        rend_lat, rend_fail = renders.finish()
        peaks, hwm = sampler.finish()
        record = Record(
            name=name, status=status, error_type=error_type, loc=loc, seconds=round(seconds, 3),
            livez_count=len(live_lat), livez_max_ms=round(max(live_lat) * 1e3, 1),
            livez_p99_ms=round(_p(live_lat, 0.99) * 1e3, 1), livez_failures=live_fail[:5],
            livez_baseline_p99_ms=round(_p(baseline, 0.99) * 1e3, 1),
            render_count=len(rend_lat), render_max_ms=round(max(rend_lat) * 1e3, 1), render_failures=rend_fail[:5],
            rss_peak_mib=peaks, hwm_mib=hwm, note=note)
        print(f"\nadversary {record.line()}")
        if self.figures:
            self.figures.parent.mkdir(parents=True, exist_ok=True)
            with open(self.figures, "a") as f:
                f.write(record.line() + "\n")
        return record

    def render_pids(self) -> list[int]:
        return [p for p in children(self.pid) if role(p) == "render"]

    def stop(self) -> None:
        self.server.stop()
