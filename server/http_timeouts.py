"""Slow-client protection of the web process without a proxy: how long a client may take
to send a request's head, and how large that head may be.

uvicorn has a keep-alive timeout (an idle connection between requests is closed) but no
header-read timeout: its keep-alive timer is cancelled by every byte received and is not
armed at all on a new connection, so a client that trickles its request head a byte at a
time (slowloris), or connects and sends nothing, holds its connection for ever (uvicorn
issue #157's ``--timeout-request-start`` was never merged).  Enough of them exhaust the
process's file descriptors.  The smallest fix is here: uvicorn's own protocol with one more
timer, armed when a connection opens and whenever a new request begins, disarmed once the
whole head is in, and closing the connection (after a JSON 408 where part of a head
arrived) when it fires; and a head over MAX_HEAD_BYTES measured before the parser sees it
(a JSON 431).  Two parsers, the same rules: httptools (llhttp, C), which the service runs
(docs/benchmarks.md, "The HTTP stack"), and h11 (pure Python), which the bench compares.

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
from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

log = logging.getLogger("shadeplay.http")

# Bytes of a request head (request line and headers): h11's own default, pinned here so an
# upgrade cannot change it; nginx's large_client_header_buffers (4 × 8k) allows about as much.
# Over it: a JSON 431 and the connection closed.
MAX_HEAD_BYTES = 16 * 1024
END_OF_HEAD = b"\r\n\r\n"


class _HeadLimits:
    """The timer and the answers, whatever the parser.  The protocol says whether it is
    waiting for a head (``_awaiting_head``) and whether part of one arrived (``_head_begun``)."""

    header_timeout_s: float = 10.0
    _head_timer: asyncio.TimerHandle | None = None
    _head_bytes = 0  # bytes of the current head before the last read

    def _awaiting_head(self) -> bool:
        raise NotImplementedError

    def _head_begun(self) -> bool:
        raise NotImplementedError

    def _arm_head_timer(self) -> None:
        if self._head_timer is None:
            self._head_timer = self.loop.call_later(self.header_timeout_s, self._head_timed_out)

    def _disarm_head_timer(self) -> None:
        if self._head_timer is not None:
            self._head_timer.cancel()
            self._head_timer = None
        self._head_bytes = 0

    def _head_too_large(self, size: int) -> bool:
        """Whether a head of ``size`` bytes so far is over MAX_HEAD_BYTES: then a 431, and
        the connection closed."""
        if size <= MAX_HEAD_BYTES:
            return False
        self._refuse(431, "Request Header Fields Too Large", "headers_too_large",
                     f"the request line and headers are over {MAX_HEAD_BYTES // 1024} KiB")
        return True

    def _refuse(self, status: int, reason: str, kind: str, message: str) -> None:
        """Answer in the service's JSON error shape and close: the parser has no request to
        answer yet, so the bytes are written as they are."""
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
        if self.transport.is_closing() or not self._awaiting_head():
            return
        if self._head_begun():
            # Part of a request arrived: say why it ends.
            self._refuse(408, "Request Timeout", "request_timeout",
                         f"the request's headers did not arrive within {self.header_timeout_s:g} s "
                         "(SHADEPLAY_HEADER_TIMEOUT_S)")
        else:
            self.transport.close()


class HeadTimeoutProtocol(_HeadLimits, H11Protocol):
    """uvicorn's h11 protocol, closing a connection whose request head is not complete within
    ``header_timeout_s`` of the connection opening or of the first byte after a response."""

    def connection_made(self, transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._arm_head_timer()

    def _awaiting_head(self) -> bool:
        return self.conn.their_state is h11.IDLE

    def _head_begun(self) -> bool:
        return bool(self._head_bytes)

    def data_received(self, data: bytes) -> None:
        # h11's limit only holds a head while it is incomplete: one that arrives whole in a
        # read (up to 256 KiB) would be parsed whatever its size, so the head is measured here.
        if self._awaiting_head():
            buffered = self.conn.trailing_data[0] + data
            end = buffered.find(END_OF_HEAD)
            if self._head_too_large(end + 4 if end >= 0 else len(buffered)):
                return
        super().data_received(data)
        if self.transport.is_closing():
            return
        if self._awaiting_head():
            # Still waiting for a head: a new request started after a response (uvicorn has
            # just cancelled its keep-alive timer for these bytes) or the same one going on.
            self._head_bytes += len(data)
            self._arm_head_timer()
        else:
            self._disarm_head_timer()

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm_head_timer()
        super().connection_lost(exc)


class HttpToolsHeadTimeoutProtocol(_HeadLimits, HttpToolsProtocol):
    """The same for uvicorn's httptools protocol.  llhttp keeps no head for us to measure and
    has no size limit of its own, so its callbacks say where a head begins and ends, and the
    bytes between are counted here (the last three kept, for an end split across reads)."""

    _in_head = True   # from a message's end (or the connection's start) to its next head's end
    _begun = False    # the parser has seen the first byte of that head
    _ended = False    # a message ended in the read being parsed
    _tail = b""

    def connection_made(self, transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._arm_head_timer()

    def _awaiting_head(self) -> bool:
        # Not while an answer is still owed: a pipelined head may wait for it.
        return self._in_head and (self.cycle is None or self.cycle.response_complete)

    def _head_begun(self) -> bool:
        return self._begun

    def data_received(self, data: bytes) -> None:
        if self._in_head:
            end = (self._tail + data).find(END_OF_HEAD)
            if self._head_too_large(self._head_bytes + (end + 4 - len(self._tail) if end >= 0 else len(data))):
                return
        self._ended = False
        super().data_received(data)
        if self.transport.is_closing() or not (self._in_head and self._begun):
            return
        if self._ended:
            # A head began after a message in this read: where is not known, so its bytes
            # are counted from the next read on (at most one read more than the limit).
            self._tail = data[-3:]
        else:
            self._head_bytes += len(data)
            self._tail = (self._tail + data)[-3:]
        self._arm_head_timer()

    def on_message_begin(self) -> None:
        self._begun = True
        super().on_message_begin()

    def on_headers_complete(self) -> None:
        self._in_head, self._begun, self._tail = False, False, b""
        self._disarm_head_timer()
        super().on_headers_complete()

    def on_message_complete(self) -> None:
        self._in_head, self._ended, self._head_bytes = True, True, 0
        super().on_message_complete()

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm_head_timer()
        super().connection_lost(exc)


PROTOCOLS = {"httptools": HttpToolsHeadTimeoutProtocol, "h11": HeadTimeoutProtocol}


def http_protocol(header_timeout_s: float, parser: str = "httptools") -> type[_HeadLimits]:
    """The protocol class for uvicorn's ``http=`` (uvicorn instantiates it per connection)."""
    base = PROTOCOLS[parser]
    return type(f"Shadeplay{base.__name__}", (base,), {"header_timeout_s": header_timeout_s})
