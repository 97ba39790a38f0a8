"""Real serial ports for tests: a socat pty pair, and processes on its far end."""

from __future__ import annotations

import re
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
                             stderr=subprocess.PIPE, text=True)
    try:
        names: list[str] = []
        deadline = time.monotonic() + 5
        while len(names) < 2 and time.monotonic() < deadline:
            found = re.search(r"PTY is (\S+)", socat.stderr.readline())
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
    proc = subprocess.Popen(args, stderr=subprocess.PIPE, text=True, cwd=cwd)
    try:
        if ready:
            line = proc.stderr.readline()
            if ready not in line:
                raise RuntimeError(f"{args[0]} did not start: {line}{proc.stderr.read() if proc.poll() is not None else ''}")
        yield proc
    finally:
        proc.kill()
        proc.wait()


def emulator(port: str, *args: str):
    """``hil emulate --port PORT ARGS…`` (the reference firmware as a board)."""
    return process([*HIL, "emulate", "--port", port, *args], ready="hil emulate:")
