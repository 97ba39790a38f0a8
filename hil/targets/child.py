"""A firmware in a child process (QEMU, the SIL board): its byte stream, its exit, its end.

``ChildTransport`` carries the bytes over two descriptors (a FIFO pair, pipes or a socket) and
raises ``PortLost`` as soon as the child exits (its pidfd is watched beside the data), with the
reason its owner gives. ``start_child`` runs the child in its own session (Ctrl-C reaches the rig
only, which then stops it) and makes it die with the rig (``PR_SET_PDEATHSIG``); ``stop_child``
terminates it, then kills it after a timeout.
"""

from __future__ import annotations

import ctypes
import os
import select
import signal
import subprocess
from collections.abc import Callable

from hil.link.transport import PortLost

STOP_TIMEOUT_S = 2.0           # SIGTERM → this long → SIGKILL


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def start_child(cmd: list[str], **popen) -> subprocess.Popen:
    """``cmd`` in its own session, killed when the rig dies; ``popen``: Popen's other arguments."""
    return subprocess.Popen(cmd, start_new_session=True, preexec_fn=_die_with_parent, **popen)


def stop_child(proc: subprocess.Popen | None) -> None:
    """SIGTERM, then SIGKILL after ``STOP_TIMEOUT_S``; nothing if it has exited."""
    if proc is None or proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(STOP_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(STOP_TIMEOUT_S)


class ChildTransport:
    """The ``Transport`` of a child's byte stream on ``rfd``/``wfd`` (``sock``: a socket that owns
    both); ``exit_reason()`` says why the child exited once it has."""

    def __init__(self, name: str, rfd: int, wfd: int, proc: subprocess.Popen, exit_reason: Callable[[], str],
                 sock=None) -> None:
        self.name, self._rfd, self._wfd, self._proc, self._sock = name, rfd, wfd, proc, sock
        self._exit_reason = exit_reason
        self._closed = False
        self._pidfd = os.pidfd_open(proc.pid) if hasattr(os, "pidfd_open") else None
        self._watch = (rfd,) + ((self._pidfd,) if self._pidfd is not None else ())

    def write(self, data: bytes) -> None:
        view = memoryview(data)
        try:
            while view:
                view = view[os.write(self._wfd, view):]
        except OSError as err:
            raise PortLost(f"{self.name}: write failed: {err.strerror or err}{self._exit_text()}") from None

    def read(self, timeout_s: float) -> bytes:
        ready = select.select(self._watch, (), (), timeout_s)[0]
        if self._rfd in ready:
            try:
                data = os.read(self._rfd, 65536)
            except OSError as err:
                raise PortLost(f"{self.name}: {err.strerror or err}{self._exit_text()}") from None
            if data:
                return data
            raise PortLost(f"{self.name}: closed{self._exit_text()}")
        if ready or (self._pidfd is None and self._proc.poll() is not None):
            self._proc.wait(STOP_TIMEOUT_S)
            raise PortLost(f"{self.name}: {self._exit_reason()}")
        return b""

    def _exit_text(self) -> str:
        try:
            self._proc.wait(0.2)
        except subprocess.TimeoutExpired:
            return ""
        return f" ({self._exit_reason()})"

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        own = {self._pidfd} | ({self._rfd, self._wfd} if self._sock is None else set())
        for fd in own:
            if fd is not None:
                os.close(fd)
        if self._sock is not None:
            self._sock.close()
