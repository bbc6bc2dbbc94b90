"""A real `python -m server` on a loopback port, for tests that need concurrency,
signals or restarts (the in-process TestClient serialises requests), and for the benches
that measure the service over HTTP."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx2 as httpx

ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until(condition, timeout: float = 60.0, what: str = "the condition", poll: float = 0.02):
    """Poll ``condition`` until it returns something true, and return it: a wait on a state
    the service reports (a gauge, a log line, a process gone), not a guess at how long that
    takes.  ``timeout`` only bounds a hang; it is no assertion about speed."""
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} did not happen within {timeout:g} s")
        time.sleep(poll)


def process_gone(pid: int) -> bool:
    """True once ``pid`` has exited: reaped, or a zombie whose threads have all ended (the
    leader of a threaded process, llvmpipe's, shows Z while its other threads still hold
    its files, the pipe to the web process among them)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            zombie = f.read().rsplit(")", 1)[1].split()[0] == "Z"
        return zombie and len(os.listdir(f"/proc/{pid}/task")) <= 1 and not os.listdir(f"/proc/{pid}/fd")
    except FileNotFoundError:
        return True


class LiveServer:
    def __init__(self, workers: int = 2, data_dir: Path | str | None = None, **env: str) -> None:
        """``env``: SHADEPLAY_* settings by their lower-case names; ``data_dir``: a folder for
        the service's asset store ("a") and jobs database ("j.db"), to keep a test's own."""
        if data_dir is not None:
            env = {"asset_dir": str(Path(data_dir) / "a"), "jobs_db": str(Path(data_dir) / "j.db"), **env}
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log_path = Path(os.environ.get("TMPDIR", "/tmp")) / f"shadeplay-test-{self.port}.log"
        environment = dict(os.environ, SHADEPLAY_WORKERS=str(workers), **{f"SHADEPLAY_{k.upper()}": v for k, v in env.items()})
        self._log = open(self.log_path, "w")
        self.process = subprocess.Popen(
            [sys.executable, "-m", "server", "--port", str(self.port), "--workers", str(workers)],
            cwd=ROOT,
            env=environment,
            stdout=self._log,
            stderr=subprocess.STDOUT,
        )
        self.client = httpx.Client(base_url=self.url, timeout=60)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"server exited: {self.log()}")
            try:
                if self.client.get("/readyz").status_code == 200:
                    return
            except httpx.TransportError:
                pass
            time.sleep(0.1)
        raise RuntimeError(f"server not ready: {self.log()}")

    def log(self) -> str:
        self._log.flush()
        return self.log_path.read_text()

    def stop(self) -> int:
        self.client.close()
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(30)
            except subprocess.TimeoutExpired:
                self.process.kill()
        self._log.close()
        return self.process.returncode
