"""Slow-client protection of the web process without a proxy: how long a client may take
to send a request's head, and how large that head may be.

uvicorn has a keep-alive timeout (an idle connection between requests is closed) but no
header-read timeout: its keep-alive timer is cancelled by every byte received and is not
armed at all on a new connection, so a client that trickles its request head a byte at a
time (slowloris), or connects and sends nothing, holds its connection for ever (uvicorn
issue #157's ``--timeout-request-start`` was never merged).  Enough of them exhaust the
process's file descriptors.  The smallest fix is here: uvicorn's own h11 protocol with one
more timer, armed when a connection opens and whenever a new request begins, disarmed once
h11 has the whole head, and closing the connection (after a JSON 408 where part of a head
arrived) when it fires; and a head over MAX_HEAD_BYTES measured before h11 parses it.

Not uvicorn's ``limit_concurrency``: it counts open connections, so idle ones would make
the service answer 503 to everyone else.  A body sent slowly is bounded by the route's
budget (server/api/deadline.py), and behind nginx by its client_body_timeout.
"""

from __future__ import annotations

import asyncio
import json
import logging
import uuid

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

log = logging.getLogger("shadeplay.http")

# Bytes of a request head (request line and headers): h11's own default, pinned here so an
# upgrade cannot change it; nginx's large_client_header_buffers (4 × 8k) allows about as much.
# Over it: a JSON 431 and the connection closed.
MAX_HEAD_BYTES = 16 * 1024


class HeadTimeoutProtocol(H11Protocol):
    """uvicorn's h11 protocol, closing a connection whose request head is not complete within
    ``header_timeout_s`` of the connection opening or of the first byte after a response."""

    header_timeout_s: float = 10.0

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._head_timer: asyncio.TimerHandle | None = None
        self._head_bytes = 0

    def connection_made(self, transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._arm_head_timer()

    def data_received(self, data: bytes) -> None:
        if self.conn.their_state is h11.IDLE and self._head_too_large(data):
            return
        super().data_received(data)
        if self.transport.is_closing():
            return
        if self.conn.their_state is h11.IDLE:
            # Still waiting for a head: a new request started after a response (uvicorn has
            # just cancelled its keep-alive timer for these bytes) or the same one going on.
            self._head_bytes += len(data)
            self._arm_head_timer()
        else:
            self._disarm_head_timer()

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm_head_timer()
        super().connection_lost(exc)

    def _arm_head_timer(self) -> None:
        if self._head_timer is None:
            self._head_timer = self.loop.call_later(self.header_timeout_s, self._head_timed_out)

    def _disarm_head_timer(self) -> None:
        if self._head_timer is not None:
            self._head_timer.cancel()
            self._head_timer = None
        self._head_bytes = 0

    def _head_too_large(self, data: bytes) -> bool:
        # h11's limit only holds a head while it is incomplete: one that arrives whole in a
        # read (up to 256 KiB) would be parsed whatever its size, so the head is measured here.
        buffered = self.conn.trailing_data[0] + data
        end = buffered.find(b"\r\n\r\n")
        if (end + 4 if end >= 0 else len(buffered)) <= MAX_HEAD_BYTES:
            return False
        self._refuse(431, "Request Header Fields Too Large", "headers_too_large",
                     f"the request line and headers are over {MAX_HEAD_BYTES // 1024} KiB")
        return True

    def _refuse(self, status: int, reason: str, kind: str, message: str) -> None:
        """Answer in the service's JSON error shape and close: h11 cannot send a response
        before it has a request, so the bytes are written as they are."""
        rid = uuid.uuid4().hex
        body = json.dumps({"type": kind, "message": message, "request_id": rid}).encode() + b"\n"
        self.transport.write(
            f"HTTP/1.1 {status} {reason}\r\ncontent-type: application/json\r\nconnection: close\r\n"
            f"x-request-id: {rid}\r\ncontent-length: {len(body)}\r\n\r\n".encode() + body)
        log.warning("%s: connection closed", message, extra={"client": self.client and self.client[0], "status": status})
        self._disarm_head_timer()
        self.transport.close()

    def _head_timed_out(self) -> None:
        self._head_timer = None
        if self.transport.is_closing() or self.conn.their_state is not h11.IDLE:
            return
        if self._head_bytes:
            # Part of a request arrived: say why it ends.
            self._refuse(408, "Request Timeout", "request_timeout",
                         f"the request's headers did not arrive within {self.header_timeout_s:g} s "
                         "(SHADEPLAY_HEADER_TIMEOUT_S)")
        else:
            self.transport.close()


def http_protocol(header_timeout_s: float) -> type[HeadTimeoutProtocol]:
    """The protocol class for uvicorn's ``http=`` (uvicorn instantiates it per connection)."""
    return type("ShadeplayH11Protocol", (HeadTimeoutProtocol,), {"header_timeout_s": header_timeout_s})
