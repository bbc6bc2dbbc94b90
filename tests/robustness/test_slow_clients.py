"""Slow clients against a real `python -m server` on loopback, without a proxy in front
(server/http_timeouts.py): a slowloris is cut at SHADEPLAY_HEADER_TIMEOUT_S however often it
sends a byte, an idle keep-alive connection is closed after SHADEPLAY_KEEP_ALIVE_S, an
oversized head is a JSON 431, and hundreds of idle connections leave /livez answering.

Every wait is for the socket closing (recv returning b""), bounded; the only timing figure
asserted is the issue's: /livez under 1 s while the others hang on.
"""

from __future__ import annotations

import json
import os
import socket
import threading
import time

import pytest

from tests.live import LiveServer, wait_until

HEADER_S = 3.0   # SHADEPLAY_HEADER_TIMEOUT_S of the server here (short, for a quick test)
KEEP_ALIVE_S = 1.0
BOUND_S = 10.0   # past a timeout, how long a close may take before the test calls it a hang
LIVEZ_MAX_S = 1.0  # issue 25: /livez never over 1 s


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    s = LiveServer(workers=1, data_dir=tmp_path_factory.mktemp("slow"), header_timeout_s=str(HEADER_S),
                   keep_alive_s=str(KEEP_ALIVE_S), log_level="WARNING")
    yield s
    s.stop()


def connect(server) -> socket.socket:
    sock = socket.create_connection(("127.0.0.1", server.port), timeout=HEADER_S + BOUND_S)
    return sock


def read_until_closed(sock: socket.socket) -> tuple[float, bytes]:
    """Seconds until the server closes ``sock`` (recv returns b""), and what it sent before."""
    t0, data = time.monotonic(), b""
    while True:
        try:
            chunk = sock.recv(65536)
        except TimeoutError:
            raise AssertionError(f"the connection was still open {time.monotonic() - t0:.1f} s later") from None
        except ConnectionResetError:
            chunk = b""
        if not chunk:
            return time.monotonic() - t0, data
        data += chunk


def response(data: bytes) -> tuple[int, dict]:
    head, _, body = data.partition(b"\r\n\r\n")
    return int(head.split()[1]), json.loads(body)


class LivezProbe:
    """GET /livez every 20 ms on a connection of its own, timing each."""

    def __init__(self, server) -> None:
        import httpx2 as httpx

        self.client = httpx.Client(base_url=server.url, timeout=30)
        self.latencies: list[float] = []
        self.failures: list[str] = []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()
        wait_until(lambda: len(self.latencies) >= 3 or self.failures, 30, "/livez probe answering")

    def _run(self) -> None:
        while not self.stop.is_set():
            t0 = time.monotonic()
            try:
                r = self.client.get("/livez")
                if r.status_code != 200:
                    self.failures.append(str(r.status_code))
            except Exception as exc:  # noqa: BLE001 - a failure is a figure
                self.failures.append(repr(exc))
            self.latencies.append(time.monotonic() - t0)
            self.stop.wait(0.02)

    def finish(self) -> dict:
        self.stop.set()
        self.thread.join(30)
        self.client.close()
        xs = sorted(self.latencies)
        return {"requests": len(xs), "max_ms": round(xs[-1] * 1e3, 1), "p99_ms": round(xs[int(0.99 * (len(xs) - 1))] * 1e3, 1),
                "failures": self.failures}


def test_a_slowloris_is_cut_at_the_header_timeout_while_livez_answers(server):
    probe = LivezProbe(server)
    sock = connect(server)
    sent = [0]
    head = b"GET /livez HTTP/1.1\r\nHost: x\r\n" + b"X-Slow: " + b"a" * 1000

    def trickle() -> None:
        # A byte every 0.5 s: more often than the keep-alive timeout, so only a deadline on
        # the whole head can end it.
        for byte in head:
            try:
                sock.send(bytes([byte]))
            except OSError:
                return
            sent[0] += 1
            time.sleep(0.5)

    threading.Thread(target=trickle, daemon=True).start()
    elapsed, data = read_until_closed(sock)
    sock.close()
    figures = probe.finish()
    print(f"\nslowloris: {sent[0]} bytes sent, closed after {elapsed:.2f} s; /livez meanwhile: {figures}")
    assert elapsed >= HEADER_S * 0.9 and sent[0] > HEADER_S  # it was sending all along
    status, body = response(data)
    assert status == 408 and body["type"] == "request_timeout" and "SHADEPLAY_HEADER_TIMEOUT_S" in body["message"]
    assert not figures["failures"] and figures["max_ms"] < LIVEZ_MAX_S * 1e3, figures


def test_a_connection_that_sends_nothing_is_closed_at_the_header_timeout(server):
    sock = connect(server)
    elapsed, data = read_until_closed(sock)
    sock.close()
    print(f"\nsilent connection closed after {elapsed:.2f} s")
    assert data == b"" and elapsed >= HEADER_S * 0.9


def test_an_idle_keep_alive_connection_is_closed_after_keep_alive_s(server):
    sock = connect(server)
    sock.sendall(b"GET /livez HTTP/1.1\r\nHost: x\r\n\r\n")
    data = b""
    while b"\r\n\r\n" not in data:
        data += sock.recv(65536)
    head, _, body = data.partition(b"\r\n\r\n")
    length = int(next(line.split(b":")[1] for line in head.split(b"\r\n") if line.lower().startswith(b"content-length")))
    while len(body) < length:
        body += sock.recv(65536)
    assert head.startswith(b"HTTP/1.1 200") and b"connection: close" not in head.lower()
    elapsed, rest = read_until_closed(sock)  # from the end of the answer: the idle time
    sock.close()
    print(f"\nidle keep-alive connection closed after {elapsed:.2f} s")
    assert rest == b"" and KEEP_ALIVE_S * 0.9 <= elapsed < HEADER_S  # the keep-alive timeout, not the header one


def test_a_head_over_16_kib_is_a_json_431(server):
    from server.http_timeouts import MAX_HEAD_BYTES

    for size, expected in ((MAX_HEAD_BYTES - 200, 200), (MAX_HEAD_BYTES + 1, 431), (200 * 1024, 431)):
        sock = connect(server)
        try:
            sock.sendall(b"GET /livez HTTP/1.1\r\nHost: x\r\nConnection: close\r\nX-Big: " + b"a" * size + b"\r\n\r\n")
        except (BrokenPipeError, ConnectionResetError):
            pass  # closed before the rest arrived: the answer was sent first
        _, data = read_until_closed(sock)
        sock.close()
        status, body = response(data)
        assert status == expected, (size, data[:200])
        if expected == 431:
            assert body["type"] == "headers_too_large" and "16 KiB" in body["message"]


def open_files(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/fd"))


def test_two_hundred_idle_connections_do_not_stop_others_being_served(server):
    pid = server.process.pid
    before = open_files(pid)
    probe = LivezProbe(server)
    socks = []
    for i in range(200):
        s = connect(server)
        if i % 2:
            s.sendall(b"GET /livez HTTP/1.1\r\nHost: x\r\n")  # half a head, never finished
        socks.append(s)
    # All 200 are open in the web process (each one file more), and others are served.
    wait_until(lambda: open_files(pid) >= before + 200, 30, "200 connections accepted")
    served_meanwhile = len(probe.latencies)
    import httpx2 as httpx

    assert httpx.post(server.url + "/v1/render", json={"width": 32, "height": 32}, timeout=30).status_code == 200
    # Every one of them is closed by the header timeout.
    closed = [read_until_closed(s) for s in socks]
    for s in socks:
        s.close()
    wait_until(lambda: open_files(pid) <= before + 2, 30, "the web process's connections released")
    figures = probe.finish()
    print(f"\n200 idle connections: last closed {max(t for t, _ in closed):.2f} s after opening; /livez meanwhile: {figures}")
    assert figures["requests"] > served_meanwhile
    assert all(response(d)[0] == 408 for _, d in closed[1::2]) and all(d == b"" for _, d in closed[0::2])
    assert not figures["failures"] and figures["max_ms"] < LIVEZ_MAX_S * 1e3, figures
