"""Real servers on loopback for the queue and topology tests: Debian's redis-server started
by the repository's own docker/redis-start.sh (password, ACL, noeviction), Debian's nginx
with docker/nginx.conf (only its addresses changed), and shadeplay's own processes.

Every wait here is for an event (a port answers, a log line, a job state), bounded by a
limit derived from the configured timeouts, never a fixed sleep.
"""

from __future__ import annotations

import os
import re
import secrets
import shutil
import signal
import subprocess
import sys
from pathlib import Path

from tests.live import ROOT, free_port, wait_until

REDIS = shutil.which("redis-server") or "/usr/bin/redis-server"
NGINX = shutil.which("nginx") or "/usr/sbin/nginx"
# A process of ours starting: the web process spawns its render processes and renders a
# warm-up scene on each (STARTUP_TIMEOUT_S in server/worker/pool.py is 120 s per process).
START_S = 120.0


class Proc:
    """A subprocess with its output in a log file."""

    def __init__(self, name: str, args: list[str], log_dir: Path, env: dict | None = None, cwd=ROOT) -> None:
        self.name = name
        self.log_path = log_dir / f"{name}.log"
        self._log = open(self.log_path, "w")
        self.process = subprocess.Popen(args, cwd=cwd, env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                        start_new_session=True)

    @property
    def pid(self) -> int:
        return self.process.pid

    def log(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def alive(self) -> bool:
        return self.process.poll() is None

    def kill(self, sig=signal.SIGKILL) -> None:
        if self.alive():
            self.process.send_signal(sig)
        self.process.wait(30)

    def stop(self, timeout: float = 30) -> None:
        if self.alive():
            self.process.terminate()
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(10)
        self._log.close()


class RedisServer:
    """redis-server with the repository's config and ACL (user shadeplay, default user off)."""

    def __init__(self, tmp: Path) -> None:
        tmp.mkdir(parents=True, exist_ok=True)
        self.port = free_port()
        self.password_file = tmp / "redis_password"
        self.password_file.write_text(secrets.token_hex(16) + "\n")
        self.password_file.chmod(0o600)
        env = dict(os.environ, REDIS_ACL_DIR=str(tmp))
        self.proc = Proc(f"redis-{self.port}", [
            "sh", str(ROOT / "docker" / "redis-start.sh"), str(self.password_file),
            "--port", str(self.port), "--bind", "127.0.0.1", "--dir", str(tmp), "--save", "",
        ], tmp, env=env)
        self.url = f"redis://shadeplay@127.0.0.1:{self.port}/0"
        self.anonymous_url = f"redis://127.0.0.1:{self.port}/0"
        wait_until(lambda: "Ready to accept connections" in self.proc.log() or not self.proc.alive(), 30,
                   "redis-server ready")
        assert self.proc.alive(), self.proc.log()

    def client(self):
        from redis import Redis

        return Redis.from_url(self.url, password=self.password_file.read_text().strip())

    def env(self) -> dict:
        """What a shadeplay process needs to use this Redis."""
        return {"SHADEPLAY_REDIS_URL": self.url, "SHADEPLAY_REDIS_PASSWORD_FILE": str(self.password_file)}

    def stop(self) -> None:
        self.proc.stop()


def queue_worker(name: str, log_dir: Path, env: dict) -> Proc:
    return Proc(name, [sys.executable, "-m", "server", "worker"], log_dir, env=env)


def wait_for_workers(redis, count: int, timeout: float = START_S) -> None:
    """Until ``count`` RQ workers are registered (each registers once its GL context exists)."""
    from rq import Worker

    wait_until(lambda: len(Worker.all(connection=redis)) >= count, timeout, f"{count} queue workers registered", poll=0.1)


def add_token(name: str, role: str, env: dict) -> str:
    """A token made as an operator makes one, ``python -m server token add`` under ``env``'s
    store (SHADEPLAY_TOKENS_FILE, else SHADEPLAY_JOBS_DB); it prints the token alone."""
    done = subprocess.run([sys.executable, "-m", "server", "token", "add", name, "--role", role], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def web_replica(name: str, log_dir: Path, env: dict, workers: int = 1) -> tuple[Proc, int]:
    port = free_port()
    proc = Proc(name, [sys.executable, "-m", "server", "--port", str(port), "--workers", str(workers)], log_dir, env=env)
    return proc, port


def wait_ready(proc: Proc, port: int, timeout: float = START_S) -> None:
    import httpx2 as httpx

    def ready() -> bool:
        assert proc.alive(), f"{proc.name} exited:\n{proc.log()[-3000:]}"
        try:
            return httpx.get(f"http://127.0.0.1:{port}/readyz", timeout=5).status_code == 200
        except httpx.TransportError:
            return False

    wait_until(ready, timeout, f"{proc.name} ready", poll=0.1)


def nginx_conf(listen_port: int, upstreams: list[int], log_dir: Path) -> str:
    """docker/nginx.conf with its addresses made loopback ones, nothing else changed: the
    listen address, the upstream servers (Debian 12's nginx 1.22 has no "resolve": loopback
    addresses need none), and the DNS resolver (unused with addresses)."""
    text = (ROOT / "docker" / "nginx.conf").read_text()
    servers = "".join(f"    server 127.0.0.1:{p} max_fails=1 fail_timeout=10s;\n" for p in upstreams)
    text, n = re.subn(r"^    server web:8000 [^\n]*\n", servers, text, flags=re.M)
    assert n == 1, "docker/nginx.conf: the upstream's server line moved"
    text, n = re.subn(r"listen 80;", f"listen 127.0.0.1:{listen_port};", text)
    assert n == 1, "docker/nginx.conf: the listen line moved"
    text, n = re.subn(r"resolver 127\.0\.0\.11 ", "resolver 127.0.0.1 ", text)
    assert n == 1, "docker/nginx.conf: the resolver line moved"
    # The http{} context around the repo's server config, as the nginx image's nginx.conf gives it.
    user = "user root;" if os.geteuid() == 0 else ""  # workers that can write the test's directory
    return f"""
{user}
pid {log_dir}/nginx.pid;
error_log {log_dir}/nginx-error.log info;
worker_processes 1;
events {{ worker_connections 1024; }}
http {{
    log_format upstream '$msec $status $request_method $uri upstream=$upstream_addr upstream_status=$upstream_status rid=$http_x_request_id';
    access_log {log_dir}/nginx-access.log upstream;
    client_body_temp_path {log_dir}/body;
    proxy_temp_path {log_dir}/proxy;
    fastcgi_temp_path {log_dir}/fastcgi;
    uwsgi_temp_path {log_dir}/uwsgi;
    scgi_temp_path {log_dir}/scgi;
{text}
}}
"""


class Nginx:
    def __init__(self, log_dir: Path, upstreams: list[int]) -> None:
        self.port = free_port()
        self.log_dir = log_dir
        self.conf = log_dir / "nginx.conf"
        self.conf.write_text(nginx_conf(self.port, upstreams, log_dir))
        test = subprocess.run([NGINX, "-t", "-c", str(self.conf), "-e", str(log_dir / "nginx-error.log")],
                              capture_output=True, text=True, timeout=30)
        assert test.returncode == 0, test.stderr
        self.proc = Proc("nginx", [NGINX, "-c", str(self.conf), "-e", str(log_dir / "nginx-error.log"),
                                   "-g", "daemon off;"], log_dir)
        self.url = f"http://127.0.0.1:{self.port}"

    def access_log(self) -> list[str]:
        path = self.log_dir / "nginx-access.log"
        return path.read_text().splitlines() if path.exists() else []

    def error_log(self) -> str:
        path = self.log_dir / "nginx-error.log"
        return path.read_text() if path.exists() else ""

    def stop(self) -> None:
        self.proc.stop()
