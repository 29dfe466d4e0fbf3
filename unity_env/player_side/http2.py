"""A Unity player's one RPC, ``Exchange``, as gRPC carries it over HTTP/2: the stand-in build's
own client, one call at a time on one connection.

Why not grpcio's client: the stand-in stands for a Unity player, whose gRPC client runs in C#
and costs the trainer nothing; whatever the stand-in's own client costs is noise in every
measurement of the trainer beside it. grpcio's blocking unary call cost 0.23-0.29 ms of CPU a
call on a 2-core AMD EPYC (Zen 3), its messages aside; this one a few tens of microseconds. It
does what a unary gRPC call needs of HTTP/2 (RFC 9113) and no more: the connection preface and
settings, a HEADERS frame of literal headers (RFC 7541 section 6.2.3, so no header table is
kept) and the message's DATA frames per call on a new stream, the answer's DATA read back
(the answer's headers are skipped, never decoded), PING and SETTINGS acknowledged, flow control
windows kept both ways. It is tested against the trainer's port, grpcio's own server, by every
test that runs the stand-in build.
"""

from __future__ import annotations

import socket
import struct
import time

DATA, HEADERS, RST_STREAM, SETTINGS, PING, GOAWAY, WINDOW_UPDATE, CONTINUATION = (
    0, 1, 3, 4, 6, 7, 8, 9)  # fmt: skip
END_STREAM, ACK, END_HEADERS, PADDED, PRIORITY = 0x1, 0x1, 0x4, 0x8, 0x20
INITIAL_WINDOW_SIZE, MAX_FRAME_SIZE = 0x4, 0x5  # settings
PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n"
BIG_WINDOW = 2**31 - 1


class TrainerGone(ConnectionError):
    """The trainer closed the connection, ended the call, or never listened."""


def frame(kind: int, flags: int, stream: int, payload: bytes = b"") -> bytes:
    """An HTTP/2 frame: its 9-byte header (length, type, flags, stream), then its payload."""
    head = struct.pack(">I", len(payload))[1:] + bytes((kind, flags)) + struct.pack(">I", stream)
    return head + payload


def _literal(name: bytes, value: bytes) -> bytes:
    """A header as an HPACK literal never indexed, with a new name: no table on either side."""
    assert len(name) < 127 and len(value) < 127
    return b"\x10" + bytes((len(name),)) + name + bytes((len(value),)) + value


class Exchange:
    """``Exchange`` of ``method`` (``/service/Exchange``) on the trainer at ``localhost:port``.

    Args:
        port: the trainer's port.
        method: the RPC's path.
        wait: seconds to keep trying to connect while the trainer does not listen yet (a
            current player waits for it); ``None``: try once (an ML-Agents 0.4 player).

    Calling it with a message's bytes returns the answer's bytes (``None`` if the call ended
    without one: an error status); :class:`TrainerGone` if the trainer went away.
    """

    def __init__(self, port: int, method: str, wait: float | None = None) -> None:
        deadline = time.monotonic() + (wait or 0.0)
        while True:
            try:
                self.socket = socket.create_connection(("localhost", port), timeout=5.0)
                break
            except OSError as error:
                if wait is None or time.monotonic() > deadline:
                    raise TrainerGone(f"no trainer listening on localhost:{port}") from error
                time.sleep(0.05)
        self.socket.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.socket.settimeout(None)
        self.buffer = bytearray()
        self.stream = 1  # a client's streams are odd
        self.send_window = 65535  # the connection's, from the trainer (RFC 9113 6.9.2)
        self.stream_window = 65535  # each new stream's, as the trainer's settings say
        self.max_frame = 16384
        self.received = 0  # DATA bytes since this side's window was last topped up
        self.headers = b"".join(_literal(n.encode(), v.encode()) for n, v in (
            (":method", "POST"), (":scheme", "http"), (":path", method),
            (":authority", f"localhost:{port}"), ("content-type", "application/grpc"),
            ("te", "trailers")))  # fmt: skip
        settings = frame(SETTINGS, 0, 0, struct.pack(">HI", INITIAL_WINDOW_SIZE, BIG_WINDOW))
        opened = frame(WINDOW_UPDATE, 0, 0, struct.pack(">I", BIG_WINDOW - 65535))
        self.socket.sendall(PREFACE + settings + opened)

    def __call__(self, message: bytes) -> bytes | None:
        stream, self.stream = self.stream, self.stream + 2
        body = b"\x00" + struct.pack(">I", len(message)) + message  # not compressed
        window = self.stream_window
        out = bytearray(frame(HEADERS, END_HEADERS, stream, self.headers))
        offset = 0
        while True:
            while min(self.send_window, window) <= 0 and offset < len(body):
                self.socket.sendall(out)
                out.clear()
                window += self._read_frame(stream)[1]  # wait for the trainer's window
            size = min(len(body) - offset, self.max_frame, self.send_window, window)
            last = offset + size >= len(body)
            out += frame(DATA, END_STREAM if last else 0, stream, body[offset : offset + size])
            self.send_window, window, offset = self.send_window - size, window - size, offset + size
            if last:
                break
        self.socket.sendall(out)
        answer = bytearray()
        while True:
            payload, _, ended = self._read_frame(stream)
            answer += payload
            if ended:
                break
        return bytes(answer[5:]) if len(answer) >= 5 else None

    def close(self) -> None:
        self.socket.close()

    # -- frames ---------------------------------------------------------------------------

    def _read(self, n: int) -> bytes:
        while len(self.buffer) < n:
            chunk = self.socket.recv(65536)
            if not chunk:
                raise TrainerGone("the trainer closed the connection")
            self.buffer += chunk
        data = bytes(self.buffer[:n])
        del self.buffer[:n]
        return data

    def _read_frame(self, stream: int) -> tuple[bytes, int, bool]:
        """The next frame, handled: ``stream``'s DATA payload (else ``b""``), the window that
        frame added to ``stream``, and whether ``stream`` ended."""
        head = self._read(9)
        length = int.from_bytes(head[:3], "big")
        kind, flags = head[3], head[4]
        of = int.from_bytes(head[5:9], "big") & 0x7FFFFFFF
        payload = self._read(length)
        if kind == DATA:
            self._count(length)
            if flags & PADDED:
                payload = payload[1 : len(payload) - payload[0]]
            return (payload if of == stream else b""), 0, bool(flags & END_STREAM) and of == stream
        if kind in (HEADERS, CONTINUATION):  # the answer's headers and trailers: not needed
            return b"", 0, bool(flags & END_STREAM) and of == stream
        if kind == SETTINGS and not flags & ACK:
            for i in range(0, len(payload), 6):
                key, value = struct.unpack(">HI", payload[i : i + 6])
                if key == INITIAL_WINDOW_SIZE:
                    self.stream_window = value
                elif key == MAX_FRAME_SIZE:
                    self.max_frame = value
            self.socket.sendall(frame(SETTINGS, ACK, 0))
        elif kind == PING and not flags & ACK:
            self.socket.sendall(frame(PING, ACK, 0, payload))
        elif kind == WINDOW_UPDATE:
            increment = int.from_bytes(payload, "big") & 0x7FFFFFFF
            if of == 0:
                self.send_window += increment
            elif of == stream:
                return b"", increment, False
        elif kind == GOAWAY:
            last = int.from_bytes(payload[:4], "big") & 0x7FFFFFFF
            if stream > last:
                raise TrainerGone("the trainer closed the connection (GOAWAY)")
        elif kind == RST_STREAM and of == stream:
            raise TrainerGone("the trainer ended the call")
        return b"", 0, False

    def _count(self, length: int) -> None:
        """Keep this side's connection window open: top it up once half of it was used."""
        self.received += length
        if self.received > BIG_WINDOW // 2:
            self.socket.sendall(frame(WINDOW_UPDATE, 0, 0, struct.pack(">I", self.received)))
            self.received = 0
