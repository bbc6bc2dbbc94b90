"""One identity floods a live service at its limits while another renders small scenes:
the fair share's figure (docs/reliability.md, "Fair share between identities").

The flood, all of it one student's (``flood_headers``):

* ``connections`` connections, each sending the costliest render the deployment admits
  (found from the 422 too_expensive's own estimate: the side scaled to 90 % of its limit)
  as soon as the last is answered;
* ``sweeps`` connections of the largest sweep admitted (256², the default knobs, repeats
  lowered until it is), sent again as each answer comes;
* ``grades`` async grades of 32 scenes each, sent at once (SHADEPLAY_MAX_JOBS_PER_IDENTITY
  are taken, the rest refused).

A flood connection refused with 429 waits what Retry-After says, at most 1 s, and sends
again: it asks as often as its limits let it, without turning into a flood of HTTP requests
alone (nginx's per-address limit is the answer to that, docs/deploy.md).

The probe, another student's (``probe_headers``): a 64² render every 0.2 s, each with a light
of its own so that the PNG cache never answers it, from the moment the flood holds a render
process until ``duration_s`` later.  Its latencies are the figure.
"""

from __future__ import annotations

import math
import threading
import time
from collections import Counter
from dataclasses import dataclass, field

import httpx2 as httpx

PROBE_PERIOD_S = 0.2
# The costliest render per pixel the schema allows (then scaled to what the deployment admits).
COSTLIEST = {"msaa": 4, "quality": {"supersample": 2}}
SWEEP_KNOBS = {"msaa": [0, 4], "supersample": [1, 2], "tessellation": [1, 3, 5], "shading": ["flat", "gouraud", "phong"],
               "precision": ["rgba8", "rgba32f"]}


def _scene(side: int, i: int, **extra) -> dict:
    return {"width": side, "height": side, "lights": [{"type": "point", "position": [2.0 + i * 1e-4, 2.0, 2.0]}], **extra}


def costliest_side(client: httpx.Client, headers: dict, **extra) -> int:
    """The side of the largest square scene (with ``extra``) the deployment admits, less 10 %
    of its estimate: from the refusal of a 4096² one, which says its estimate and limit."""
    r = client.post("/v1/render", json=_scene(4096, 0, **extra), headers=headers)
    if r.status_code == 200:
        return 4096  # the schema's largest is admitted
    err = r.json()["errors"][0]
    assert r.status_code == 422 and err["type"] == "too_expensive", r.text
    return max(16, int(4096 * math.sqrt(0.9 * err["limit_s"] / err["estimate_s"])))


@dataclass
class Flood:
    url: str
    flood_headers: dict
    probe_headers: dict
    connections: int = 8
    sweeps: int = 2
    grades: int = 100
    duration_s: float = 30.0
    statuses: Counter = field(default_factory=Counter)  # (kind, status) of the flood's answers
    probes: list = field(default_factory=list)  # (seconds, status) of the probe's renders
    side: int = 0
    sweep: dict | None = None  # the largest sweep admitted: its scene's side and repeats
    _stop: threading.Event = field(default_factory=threading.Event)
    _threads: list = field(default_factory=list)

    def _loop(self, body) -> None:
        """``body`` until stopped; once stopped, a connection the server dropped as it went is the end."""
        try:
            body()
        except httpx.TransportError:
            if not self._stop.is_set():
                raise

    def _count(self, kind: str, r: httpx.Response) -> None:
        self.statuses[(kind, r.status_code)] += 1
        if r.status_code == 429:
            self._stop.wait(min(1.0, float(r.headers.get("retry-after", 1))))

    def _renders(self, n: int) -> None:
        with httpx.Client(base_url=self.url, timeout=600) as client:
            i = n * 100000
            while not self._stop.is_set():
                i += 1
                self._count("render", client.post("/v1/render", json=_scene(self.side, i, **COSTLIEST), headers=self.flood_headers))

    def _sweeps(self, n: int) -> None:
        repeats, side = 9, 256
        with httpx.Client(base_url=self.url, timeout=600) as client:
            while not self._stop.is_set():
                body = {"scene": _scene(side, n), "knobs": SWEEP_KNOBS, "repeats": repeats}
                self.sweep = {"side": side, "repeats": repeats}  # None again if refused: the last sent was admitted
                r = client.post("/v1/tradeoff", json=body, headers=self.flood_headers)
                if r.status_code == 422 and r.json()["errors"][0].get("type") == "too_expensive":
                    # The largest sweep admitted: fewer repeats until it is, then a smaller scene.
                    self.sweep = None
                    repeats, side = (repeats - 1, side) if repeats > 1 else (repeats, side // 2)
                    assert side >= 16, r.text
                    continue
                self._count("sweep", r)

    def _grades(self) -> None:
        body = {"submission": {"lighting": "phong"}, "reference": {"lighting": "blinn_phong"}, "async": True,
                "scenes": [_scene(512, i) for i in range(32)]}
        with httpx.Client(base_url=self.url, timeout=600) as client:
            for _ in range(self.grades):
                self.statuses[("grade", client.post("/v1/grade", json=body, headers=self.flood_headers).status_code)] += 1

    def run(self, started) -> None:
        """Flood, wait until ``started()`` says the flood holds a render process, probe for
        ``duration_s``, then tell the flood to stop: its connections end with their answers,
        or when the server stops (:meth:`join` after that)."""
        with httpx.Client(base_url=self.url, timeout=600) as client:
            self.side = costliest_side(client, self.flood_headers, **COSTLIEST)
        self._threads = [threading.Thread(target=self._loop, args=(lambda n=n: self._renders(n),), daemon=True)
                         for n in range(self.connections)]
        self._threads += [threading.Thread(target=self._loop, args=(lambda n=n: self._sweeps(n),), daemon=True)
                          for n in range(self.sweeps)]
        self._threads.append(threading.Thread(target=self._loop, args=(self._grades,), daemon=True))
        for t in self._threads:
            t.start()
        try:
            deadline = time.monotonic() + 120
            while not started():
                assert time.monotonic() < deadline, "the flood never reached a render process"
                time.sleep(0.05)
            with httpx.Client(base_url=self.url, timeout=600) as client:
                end, i = time.monotonic() + self.duration_s, 0
                while time.monotonic() < end:
                    i += 1
                    t0 = time.perf_counter()
                    r = client.post("/v1/render", json=_scene(64, i), headers=self.probe_headers)
                    self.probes.append((time.perf_counter() - t0, r.status_code))
                    time.sleep(max(0.0, PROBE_PERIOD_S - (time.perf_counter() - t0)))
        finally:
            self._stop.set()

    def join(self, timeout_s: float = 60.0) -> None:
        for t in self._threads:
            t.join(timeout_s)

    def percentiles(self) -> dict[str, float]:
        times = sorted(s for s, _ in self.probes)
        pick = lambda q: times[min(len(times) - 1, int(q * len(times)))]
        return {"n": len(times), "p50_s": pick(0.50), "p95_s": pick(0.95), "max_s": times[-1]}
