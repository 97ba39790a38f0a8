"""Byte pipes a link runs on: a serial port (pyserial) or a CAN bus (python-can), and the
``Transport`` protocol every pipe meets (a QEMU or SIL child's, a labgrid port, a plugin's).

All carry the same packet stream (``framing``). ``read(timeout_s)`` returns the
bytes that arrived (``b""`` on timeout); a vanished port raises ``PortLost``.
"""

from __future__ import annotations

import errno
import os
import select
import socket
import time
from typing import Any, Protocol, runtime_checkable

from hil.errors import HilError

CAN_FD_SIZES = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)
URL_POLL_S = 0.002   # a URL port without a descriptor is read in waits this long (a byte ends each at once)
READ_SIZE = 4096
WRITE_TIMEOUT_S = 2.0
_POLL_IN = (select.POLLIN | select.POLLERR | select.POLLHUP | select.POLLNVAL) if hasattr(select, "poll") else 0
_AGAIN = (errno.EAGAIN, errno.EWOULDBLOCK, errno.EINPROGRESS, errno.EALREADY)


class PortLost(HilError):
    """The port or bus went away under the link."""


@runtime_checkable
class Transport(Protocol):
    """The typed contract of ``BoardLink``'s byte pipe (``hil.link.client``)."""

    name: str   # shown in messages and the link summary, e.g. "serial:/dev/ttyACM0"

    def write(self, data: bytes) -> None:
        """Send all of ``data``; ``PortLost`` if the pipe is gone."""

    def read(self, timeout_s: float) -> bytes:
        """The bytes that arrived within ``timeout_s`` (``b""``: none); ``PortLost`` if the pipe is gone."""

    def close(self) -> None:
        """Release the pipe (idempotent)."""


class Pacer:
    """Holds each write for its bytes' time at ``baud`` (8N1: 10 bits a byte), so a pty behaves like a UART line."""

    def __init__(self, baud: int) -> None:
        self._byte_s = 10.0 / baud
        self._free_at = 0.0

    def __call__(self, n_bytes: int) -> None:
        now = time.perf_counter()
        self._free_at = max(now, self._free_at) + n_bytes * self._byte_s
        if self._free_at - now > 1e-3:
            time.sleep(self._free_at - now - 5e-4)  # then spin the last half millisecond
        while time.perf_counter() < self._free_at:
            pass


class SerialTransport:
    """A pyserial port or URL (``/dev/ttyACM0``, ``/dev/pts/3``, ``socket://host:port``)."""

    def __init__(self, port: str, baud: int = 115200, pace: bool = False) -> None:
        from hil.extras import require

        serial = require("serial", "serial", f"serial port {port}")

        if baud <= 0:
            raise HilError(f"serial port {port}: baud rate {baud} must be > 0")
        self.name, self.port, self.baud = f"serial:{port}", port, baud
        self._errors = (serial.SerialException, OSError)
        try:
            write_timeout = None if port.startswith("rfc2217://") else 2.0   # pyserial's RFC 2217 has none
            self._ser = serial.serial_for_url(port, baudrate=baud, timeout=0, write_timeout=write_timeout)
        except (serial.SerialException, OSError, ValueError) as err:
            raise HilError(f"serial port {port}: {_reason(err)}") from None
        try:
            self._fd = self._ser.fileno()
        except (OSError, ValueError, AttributeError):  # URL handlers (loop://, rfc2217://) have no descriptor
            self._fd = None
            self._ser.timeout = URL_POLL_S
        # a port with a descriptor (pyserial opens it non-blocking) is read with one poll and one os.read,
        # written with one os.write: pyserial's read and write cost 2–3 syscalls each
        self._poll: select.poll | None = None
        if self._fd is not None and not hasattr(select, "poll"):  # no poll(2) here: pyserial's read and write
            self._fd = None
            self._ser.timeout = URL_POLL_S
        if self._fd is not None:
            self._poll = select.poll()
            self._poll.register(self._fd, _POLL_IN)
        sock = getattr(self._ser, "_socket", None)   # pyserial's socket of a network URL (private, may be absent)
        self._sock = sock if isinstance(sock, socket.socket) and hasattr(socket, "TCP_QUICKACK") else None
        self._pace = Pacer(baud) if pace else None
        self._ser.reset_input_buffer()

    def _quick_ack(self) -> None:
        """ACK at once on a network port (RFC 2217, socket://): ser2net sends a reply of two packets in
        two segments with Nagle on, so the second waits for the ACK of the first, which Linux delays by
        up to 40 ms — 45 ms per lockstep round trip instead of 4 (measured through a labgrid exporter).
        TCP_QUICKACK does not stick, so it is set again at every wait."""
        if self._sock is not None:
            try:
                self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_QUICKACK, 1)
            except OSError:
                self._sock = None

    def write(self, data: bytes) -> None:
        if self._pace:  # the bytes reach the far end when their last bit would have
            self._pace(len(data))
        fd = self._fd
        if fd is None:
            try:
                self._ser.write(data)
            except self._errors as err:
                raise PortLost(f"serial port {self.port}: write failed: {_reason(err)}") from None
            return
        try:
            try:
                n = os.write(fd, data)
            except BlockingIOError:
                n = 0
            if n < len(data):
                self._write_rest(fd, memoryview(data)[n:])
        except OSError as err:  # worded as pyserial's
            raise PortLost(f"serial port {self.port}: write failed: write failed: {err}") from None

    def _write_rest(self, fd: int, rest: memoryview) -> None:
        """The port's buffer is full: wait for room, at most ``WRITE_TIMEOUT_S`` in all (pyserial's write timeout)."""
        deadline = time.monotonic() + WRITE_TIMEOUT_S
        while rest:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select((), (fd,), (), left)[1]:
                raise PortLost(f"serial port {self.port}: write failed: Write timeout")
            try:
                rest = rest[os.write(fd, rest):]
            except BlockingIOError:
                pass

    def read(self, timeout_s: float) -> bytes:
        fd, poll = self._fd, self._poll
        if fd is not None and poll is not None:
            try:
                if poll.poll(timeout_s * 1e3 if timeout_s > 0 else 0):
                    data = os.read(fd, READ_SIZE)
                    if data:
                        return data
                    raise PortLost(f"serial port {self.port}: device reports readiness to read but returned no data "
                                   "(device disconnected or multiple access on port?)")
                return b""
            except OSError as err:
                if err.errno in _AGAIN:
                    return b""
                raise PortLost(f"serial port {self.port}: read failed: {err}") from None
        try:  # short waits: a new timeout reconfigures an RFC 2217 port (a round trip)
            deadline = time.perf_counter() + timeout_s
            self._quick_ack()
            first = self._ser.read(1)
            while not first and time.perf_counter() < deadline:
                self._quick_ack()
                first = self._ser.read(1)
            return first + self._ser.read(self._ser.in_waiting) if first else b""
        except self._errors as err:
            raise PortLost(f"serial port {self.port}: {_reason(err)}") from None

    def close(self) -> None:
        self._fd = None   # then a read or write is pyserial's, on a closed port: PortLost
        try:
            self._ser.close()
        except self._errors:
            pass


class CanTransport:
    """A python-can bus: the packet stream cut into CAN (8 B) or CAN FD (64 B) frames on two identifiers."""

    def __init__(self, interface: str, channel: str, tx_id: int, rx_id: int, fd: bool = False,
                 bitrate: int | None = None, **bus_kwargs: Any) -> None:
        from hil.extras import require

        can = require("can", "can", f"CAN bus {interface}:{channel}")

        self.name = f"can:{interface}:{channel}"
        self._can, self._tx_id, self._rx_id, self._fd = can, tx_id, rx_id, fd
        self._chunk = 64 if fd else 8
        if bitrate:
            bus_kwargs["bitrate"] = bitrate
        try:
            self._bus = can.Bus(interface=interface, channel=channel, fd=fd, **bus_kwargs)
        except (can.CanError, OSError, ValueError, ImportError, TypeError) as err:
            raise HilError(f"CAN bus {self.name}: {_reason(err)}") from None

    def write(self, data: bytes) -> None:
        send, message, chunk = self._bus.send, self._can.Message, self._chunk
        try:
            for i in range(0, len(data), chunk):
                piece = data[i:i + chunk]
                if self._fd:  # pad to a valid CAN FD length: zero bytes are empty packets
                    piece += bytes(next(s for s in CAN_FD_SIZES if s >= len(piece)) - len(piece))
                send(message(arbitration_id=self._tx_id, data=piece, is_extended_id=False, is_fd=self._fd))
        except (self._can.CanError, OSError) as err:
            raise PortLost(f"CAN bus {self.name}: send failed: {_reason(err)}") from None

    def read(self, timeout_s: float) -> bytes:
        out = bytearray()
        try:
            msg = self._bus.recv(timeout_s)
            while msg is not None:
                if msg.arbitration_id == self._rx_id and not msg.is_error_frame:
                    out += msg.data
                msg = self._bus.recv(0.0)
        except (self._can.CanError, OSError) as err:
            raise PortLost(f"CAN bus {self.name}: {_reason(err)}") from None
        return bytes(out)

    def close(self) -> None:
        self._bus.shutdown()


def _reason(err: Exception) -> str:
    text = str(err).strip() or type(err).__name__
    return text.splitlines()[0]
