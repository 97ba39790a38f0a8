"""Real serial ports for tests: a socat pty pair, and processes on its far end."""

from __future__ import annotations

import os
import re
import select
import shutil
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

HIL = [sys.executable, "-m", "hil.cli"]


@contextmanager
def pty_pair():
    """``(rig_end, board_end)``: two linked ptys, alive until the block ends."""
    if not shutil.which("socat"):
        raise RuntimeError("socat is not installed (.ci/run installs it)")
    socat = subprocess.Popen(["socat", "-d", "-d", "pty,raw,echo=0", "pty,raw,echo=0"],
                             stderr=subprocess.PIPE, bufsize=0)
    try:
        names: list[str] = []
        deadline = time.monotonic() + 5
        while len(names) < 2 and time.monotonic() < deadline:
            found = re.search(r"PTY is (\S+)", _line(socat, deadline))
            if found:
                names.append(found.group(1))
        if len(names) < 2:
            raise RuntimeError("socat did not report two ptys")
        yield names[1], names[0], socat
    finally:
        socat.kill()
        socat.wait()


@contextmanager
def process(args: list[str], ready: str | None = None, cwd: Path | None = None):
    """A process for the far end; waits for ``ready`` on its stderr, kills it at the end."""
    proc = subprocess.Popen(args, stderr=subprocess.PIPE, bufsize=0, cwd=cwd)
    try:
        if ready:
            line = _line(proc, time.monotonic() + 30)
            if ready not in line:
                rest = proc.stderr.read().decode(errors="replace") if proc.poll() is not None else ""
                raise RuntimeError(f"{args[0]} did not start: {line}{rest}")
        yield proc
    finally:
        proc.kill()
        proc.wait()


def _line(proc: subprocess.Popen, deadline: float) -> str:
    """The next line of ``proc``'s (unbuffered, binary) stderr, or what came of it by ``deadline``
    (monotonic): never a hang on a process that does not print."""
    fd, out = proc.stderr.fileno(), bytearray()
    while not out.endswith(b"\n"):
        if not select.select([fd], [], [], max(0.0, deadline - time.monotonic()))[0]:
            break
        byte = os.read(fd, 1)
        if not byte:
            break
        out += byte
    return out.decode(errors="replace")


def emulator(port: str, *args: str):
    """``hil emulate --port PORT ARGS…`` (the reference firmware as a board)."""
    return process([*HIL, "emulate", "--port", port, *args], ready="hil emulate:")
