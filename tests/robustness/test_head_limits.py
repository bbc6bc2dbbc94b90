"""The header-read timeout and the head size limit (server/http_timeouts.py) on both of
uvicorn's parsers: httptools, which ``python -m server`` runs (tests/robustness/test_slow_clients.py
tests it there), and h11, which bench/http_stack.py compares against.  Each runs here in
uvicorn in a thread with a small ASGI app, so that the cases where the two protocols count
differently are cheap to try: a head whose end is split across reads, a head of exactly
the limit, a second request on a kept-alive connection, a pipelined request after a body.

Every wait is for an answer or for the socket closing (recv returning b""), bounded.
"""

from __future__ import annotations

import json
import socket
import threading
import time
from contextlib import contextmanager

import pytest
import uvicorn

from server.http_timeouts import MAX_HEAD_BYTES, http_protocol
from tests.live import free_port, wait_until

HEADER_S = 1.0
KEEP_ALIVE_S = 30.0  # longer than any test: only the header timeout closes a connection here
BOUND_S = 20.0
STACKS = {"httptools": "uvloop", "h11": "asyncio"}  # parser: the loop it runs on (bench/http_stack.py)


async def app(scope, receive, send) -> None:
    """Answers with the size of the body it read."""
    if scope["type"] != "http":
        return
    size, more = 0, True
    while more:
        message = await receive()
        size += len(message.get("body", b""))
        more = message.get("more_body", False)
    body = json.dumps({"path": scope["path"], "body_bytes": size}).encode()
    await send({"type": "http.response.start", "status": 200,
                "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})


@contextmanager
def serving(parser: str):
    port = free_port()
    config = uvicorn.Config(app, host="127.0.0.1", port=port, http=http_protocol(HEADER_S, parser), loop=STACKS[parser],
                            lifespan="off", log_config=None, access_log=False, timeout_keep_alive=KEEP_ALIVE_S,
                            h11_max_incomplete_event_size=MAX_HEAD_BYTES)
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        wait_until(lambda: server.started, BOUND_S, "uvicorn started")
        yield port
    finally:
        server.should_exit = True
        thread.join(BOUND_S)


@pytest.fixture(scope="module", params=list(STACKS))
def port(request):
    with serving(request.param) as p:
        yield p


def connect(port: int) -> socket.socket:
    sock = socket.create_connection(("127.0.0.1", port), timeout=BOUND_S)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return sock


def read_answer(sock: socket.socket, buf: bytes = b"") -> tuple[int, dict, bytes]:
    """One answer from ``sock``: its status, its JSON body, and the bytes read past it."""
    while b"\r\n\r\n" not in buf:
        chunk = sock.recv(65536)
        assert chunk, f"closed before an answer: {buf[:200]!r}"
        buf += chunk
    head, _, rest = buf.partition(b"\r\n\r\n")
    length = next(int(line.split(b":")[1]) for line in head.split(b"\r\n") if line.lower().startswith(b"content-length"))
    while len(rest) < length:
        rest += sock.recv(65536)
    return int(head.split()[1]), json.loads(rest[:length]), rest[length:]


def read_until_closed(sock: socket.socket) -> bytes:
    data = b""
    while True:
        try:
            chunk = sock.recv(65536)
        except ConnectionResetError:
            chunk = b""
        if not chunk:
            return data
        data += chunk


def head_of(size: int, path: str = "/h", body: int = 0) -> bytes:
    """A GET head of exactly ``size`` bytes, the final CRLF CRLF included (a POST's, where
    a body of ``body`` bytes is to follow)."""
    method, length = ("POST", f"Content-Length: {body}\r\n") if body else ("GET", "")
    start = f"{method} {path} HTTP/1.1\r\nHost: x\r\n{length}".encode() + b"X-Pad: "
    pad = size - len(start) - 4
    assert pad >= 0
    return start + b"a" * pad + b"\r\n\r\n"


@pytest.mark.parametrize("split", [None, 1, 2, 3], ids=["whole", "end-split-1", "end-split-2", "end-split-3"])
@pytest.mark.parametrize("body", [0, 1000], ids=["get", "post"])
def test_a_head_of_exactly_the_limit_is_served_one_byte_more_is_a_json_431(port, split, body):
    """Sent whole or with its final CRLF CRLF split across two reads (``split`` bytes of it
    in the first), a body in the same read as the head's end or none: the limit counts the
    head, wherever the reads fall."""
    for size, expected in ((MAX_HEAD_BYTES, 200), (MAX_HEAD_BYTES + 1, 431)):
        sock = connect(port)
        head = head_of(size, body=body) + b"p" * body
        end = size - 4 + split if split else None
        parts = [head] if split is None else [head[:end], head[end:]]
        try:
            for i, part in enumerate(parts):
                sock.sendall(part)
                if i == 0 and len(parts) > 1:
                    time.sleep(0.05)  # not a synchronisation: two reads, not one, on the server
        except (BrokenPipeError, ConnectionResetError):
            pass  # closed after the 431 was sent
        if expected == 200:
            status, got, _ = read_answer(sock)
            assert (status, got["path"], got["body_bytes"]) == (200, "/h", body)
        else:
            data = read_until_closed(sock)
            head_out, _, answer = data.partition(b"\r\n\r\n")
            assert int(head_out.split()[1]) == 431, data[:200]
            error = json.loads(answer)
            assert error["type"] == "headers_too_large" and "16 KiB" in error["message"] and error["request_id"]
        sock.close()


def test_a_head_trickled_past_the_timeout_is_a_json_408(port):
    sock = connect(port)
    stop = threading.Event()

    def trickle() -> None:
        for byte in b"GET /h HTTP/1.1\r\nHost: x\r\nX-Slow: " + b"a" * 1000:
            if stop.wait(0.1):
                return
            try:
                sock.send(bytes([byte]))
            except OSError:
                return

    threading.Thread(target=trickle, daemon=True).start()
    data = read_until_closed(sock)
    stop.set()
    sock.close()
    head, _, body = data.partition(b"\r\n\r\n")
    assert int(head.split()[1]) == 408, data[:200]
    error = json.loads(body)
    assert error["type"] == "request_timeout" and "SHADEPLAY_HEADER_TIMEOUT_S" in error["message"]


def test_a_connection_that_sends_nothing_is_closed_without_an_answer(port):
    sock = connect(port)
    assert read_until_closed(sock) == b""
    sock.close()


def test_a_kept_alive_connection_has_the_header_timeout_again_for_its_next_request(port):
    sock = connect(port)
    sock.sendall(head_of(200))
    status, _, rest = read_answer(sock)
    assert status == 200 and rest == b""
    sock.sendall(b"GET /second HTTP/1.1\r\nHost: x\r\n")  # half a head, never finished
    data = read_until_closed(sock)
    sock.close()
    assert int(data.split()[1]) == 408, data[:200]


def test_pipelined_requests_after_a_large_body_are_not_counted_as_a_head(port):
    """A POST whose body is larger than the head limit, and two GETs, in one send: three
    answers.  A body's bytes are not a head's, whatever read they arrive in."""
    body = b"b" * (MAX_HEAD_BYTES * 2)
    post = b"POST /post HTTP/1.1\r\nHost: x\r\nContent-Length: " + str(len(body)).encode() + b"\r\n\r\n" + body
    sock = connect(port)
    sock.sendall(post + head_of(MAX_HEAD_BYTES - 100, "/one") + head_of(MAX_HEAD_BYTES - 100, "/two"))
    answers, rest = [], b""
    for _ in range(3):
        status, got, rest = read_answer(sock, rest)
        answers.append((status, got["path"], got["body_bytes"]))
    sock.close()
    assert answers == [(200, "/post", len(body)), (200, "/one", 0), (200, "/two", 0)]


def test_a_large_body_sent_in_pieces_then_a_head_split_over_reads_is_served(port):
    """A body arriving in many reads, then the next request's head over three reads: the
    head's count starts at its own first byte."""
    body = b"c" * (MAX_HEAD_BYTES * 3)
    sock = connect(port)
    sock.sendall(b"POST /post HTTP/1.1\r\nHost: x\r\nContent-Length: " + str(len(body)).encode() + b"\r\n\r\n")
    for i in range(0, len(body), 4096):
        sock.sendall(body[i:i + 4096])
    status, got, rest = read_answer(sock)
    assert (status, got["body_bytes"]) == (200, len(body))
    head = head_of(MAX_HEAD_BYTES - 10, "/after")
    for i in range(0, len(head), len(head) // 3 + 1):
        sock.sendall(head[i:i + len(head) // 3 + 1])
        time.sleep(0.02)  # separate reads (not a synchronisation)
    status, got, _ = read_answer(sock, rest)
    sock.close()
    assert (status, got["path"]) == (200, "/after")


def test_a_head_begun_in_the_read_that_ended_a_body_is_not_charged_for_the_body(port):
    """One send holding a POST with a 12 KiB body and the first half of the next head, then
    the head's second half: the second request is served (its head is under the limit;
    the body before it in the same read is not part of it)."""
    body = b"d" * (12 * 1024)
    head = head_of(MAX_HEAD_BYTES - 100, "/next")
    sock = connect(port)
    sock.sendall(b"POST /post HTTP/1.1\r\nHost: x\r\nContent-Length: " + str(len(body)).encode() + b"\r\n\r\n"
                 + body + head[:len(head) // 2])
    status, got, rest = read_answer(sock)
    assert (status, got["body_bytes"]) == (200, len(body))
    sock.sendall(head[len(head) // 2:])
    status, got, _ = read_answer(sock, rest)
    sock.close()
    assert (status, got["path"]) == (200, "/next")
