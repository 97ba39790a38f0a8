"""``--target qemu[:ELF][?chardev=…&…]``: a firmware on an emulated STM32F405 (QEMU's
``netduinoplus2``), spoken to over its USART1 with the wire protocol (docs/qemu.md).

Without ``ELF`` the C port of the reference controller (``board/``) is built, or brought up to
date, into ``board/build`` (``hil firmware build``; an incremental ``make``). ``chardev``
picks how QEMU's USART reaches the rig: ``pipe`` (default: a FIFO pair, the fastest measured),
``unix`` (a UNIX socket), ``tcp`` (loopback) or ``pty``. The link options of every wire target
apply (``timeout_ms``, here 500 by default, ``retries``, ``telemetry``, ``mode``; hil/targets/link.py).

QEMU runs in its own session (Ctrl-C reaches the rig only, which then stops QEMU) and dies
with the rig (``PR_SET_PDEATHSIG``); ``close`` terminates it, then kills it after a timeout,
on every exit path. A QEMU that exits mid-run (a crash, or the firmware's fault handler, which
exits through semihosting with code 86) is reported at once, with the reason.
"""

from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path
from urllib.parse import parse_qsl

from hil.errors import HilError
from hil.link import messages as m
from hil.link.framing import Deframer, encode_packet
from hil.link.transport import PortLost, SerialTransport, Transport
from hil.targets.child import ChildTransport, start_child, stop_child
from hil.targets.link import LINK_OPTIONS, LinkTarget

QEMU = "qemu-system-arm"
MACHINE = "netduinoplus2"
CHARDEVS = ("pipe", "unix", "tcp", "pty")
BOOT_TIMEOUT_S = 10.0          # QEMU started → the firmware answers HELLO_REQ
PROBE_SEQ = 0xFFFF             # the boot probe's seq; the link numbers its requests from 1
QUIET_S = 0.05                 # after the probe's answer, this long without bytes: probes drained
EXIT_FAULT = 86               # board/qemu/startup.c: the fault handler's semihosting exit code
DEFAULT_TIMEOUT_MS = 500       # per reply: QEMU shares the host's cores, 100 ms stalls happen under load


class QemuProcess:
    """One QEMU with ``elf`` loaded and USART1 on ``chardev``; ``transport`` talks to it once
    the firmware answers HELLO (``wait_for_board``; off for a raw firmware, e.g. the echo)."""

    def __init__(self, elf: Path, chardev: str, qemu: str = QEMU, wait_for_board: bool = True) -> None:
        self.elf, self.chardev = elf, chardev
        self._dir = tempfile.TemporaryDirectory(prefix="lf-qemu-")
        self._log_path = Path(self._dir.name) / "qemu.log"
        self.proc: subprocess.Popen | None = None
        self.transport: Transport | None = None
        try:
            self._start(qemu)
            if wait_for_board:
                self._wait_for_board()
        except BaseException:
            self.stop()
            raise

    def _start(self, qemu: str) -> None:
        d = Path(self._dir.name)
        serial = ["-serial", "chardev:s0"]
        if self.chardev == "pipe":
            for end in ("in", "out"):
                os.mkfifo(d / f"uart.{end}")
            serial += ["-chardev", f"pipe,id=s0,path={d / 'uart'}"]
        elif self.chardev == "unix":
            serial += ["-chardev", f"socket,id=s0,path={d / 'uart.sock'},server=on,wait=on"]
        elif self.chardev == "tcp":
            with socket.socket() as probe:      # a free loopback port
                probe.bind(("127.0.0.1", 0))
                self._port = probe.getsockname()[1]
            serial += ["-chardev", f"socket,id=s0,host=127.0.0.1,port={self._port},server=on,wait=on,nodelay=on"]
        else:
            serial = ["-serial", "pty"]
        cmd = [qemu, "-M", MACHINE, "-nographic", "-monitor", "none", "-nodefaults", *serial,
               "-semihosting-config", "enable=on,target=native", "-kernel", str(self.elf)]
        with open(self._log_path, "wb") as log:
            try:
                self.proc = proc = start_child(cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=log)
            except OSError as err:
                raise HilError(f"--target qemu: cannot start {qemu}: {err.strerror or err}") from None
        self.transport = self._connect(d, proc)

    def _connect(self, d: Path, proc: subprocess.Popen) -> Transport:
        deadline = time.monotonic() + BOOT_TIMEOUT_S
        name = f"qemu:{self.elf.name}"
        if self.chardev == "pipe":     # O_RDWR: opening never blocks, and QEMU's exit does not read as EOF
            rfd = os.open(d / "uart.out", os.O_RDWR)
            return ChildTransport(name, rfd, os.open(d / "uart.in", os.O_RDWR), proc, self.exit_reason)
        if self.chardev in ("unix", "tcp"):
            while True:
                sock = socket.socket(socket.AF_UNIX if self.chardev == "unix" else socket.AF_INET)
                try:
                    sock.connect(str(d / "uart.sock") if self.chardev == "unix" else ("127.0.0.1", self._port))
                    break
                except OSError:
                    sock.close()
                    self._check_alive(deadline, "its socket")
                    time.sleep(0.01)
            if self.chardev == "tcp":
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            return ChildTransport(name, sock.fileno(), sock.fileno(), proc, self.exit_reason, sock)
        while True:                    # pty: QEMU names it in its log
            found = re.search(rb"/dev/pts/\d+", self._log_path.read_bytes())
            if found:
                return SerialTransport(found.group(0).decode(), 115200)
            self._check_alive(deadline, "its pty")
            time.sleep(0.01)

    def _check_alive(self, deadline: float, what: str) -> None:
        if self.proc is None or self.proc.poll() is not None:
            raise HilError(f"--target qemu: {self.exit_reason()}, before {what} was up")
        if time.monotonic() > deadline:
            raise HilError(f"--target qemu: {what} not up within {BOOT_TIMEOUT_S:g} s")

    def _wait_for_board(self) -> None:
        """Probe with HELLO_REQ until the firmware answers (bytes that reach the USART before the
        firmware enables it are dropped), then let the answers to earlier probes drain."""
        deframer, probe = Deframer(), encode_packet(m.HELLO_REQ, PROBE_SEQ)
        deadline = time.monotonic() + BOOT_TIMEOUT_S
        answered, transport = False, self.transport
        assert transport is not None, "_start() connects first"
        while not answered:
            if time.monotonic() > deadline:
                raise HilError(f"--target qemu: {self.elf} did not answer HELLO within {BOOT_TIMEOUT_S:g} s "
                               f"(is it a board that speaks the rig's protocol on USART1?)")
            transport.write(probe)
            until = time.monotonic() + 0.2
            while not answered and time.monotonic() < until:
                try:
                    data = transport.read(0.05)
                except PortLost as err:
                    raise HilError(f"--target qemu: {err}") from None
                answered = any(t == m.HELLO for t, _, _ in deframer.feed(data))
        while transport.read(QUIET_S):
            pass

    def exit_reason(self) -> str:
        """Why QEMU exited: the firmware's fault handler (semihosting exit code), or QEMU's own error."""
        code = self.proc.returncode if self.proc is not None else None
        if code == EXIT_FAULT:
            return f"QEMU exited with code {code}: the firmware faulted (its fault handler ran)"
        if code == 0:
            return "QEMU exited with code 0: the firmware's main returned"
        return f"QEMU exited with code {code}: {self.log_tail()}"

    def log_tail(self) -> str:
        """QEMU's own message from its log (``qemu…: …``), else the log's last line."""
        try:
            lines = [line.strip() for line in self._log_path.read_text(errors="replace").splitlines() if line.strip()]
        except OSError:
            lines = []
        return next((line for line in lines if line.startswith("qemu")), lines[-1] if lines else "(no output)")

    def stop(self) -> None:
        """Terminate QEMU (SIGTERM, then SIGKILL after a timeout) and remove its files."""
        if self.transport is not None:
            self.transport.close()
            self.transport = None
        stop_child(self.proc)
        self._dir.cleanup()


# e_ident: magic, ELFCLASS32, ELFDATA2LSB; e_machine at offset 18: EM_ARM (40), little-endian
ELF_ARM32_LE = (b"\x7fELF\x01\x01", b"\x28\x00")


def _elf_header(path: Path) -> tuple[bytes, bytes] | None:
    try:
        with open(path, "rb") as fh:
            head = fh.read(20)
    except OSError:
        return None
    return (head[:6], head[18:20]) if len(head) == 20 else None


class QemuTarget(LinkTarget):
    name = "qemu"

    def __init__(self, spec: str = "") -> None:
        elf, _, query = spec.partition("?")
        options = {}
        for key, value in parse_qsl(query, keep_blank_values=True):
            if key not in LINK_OPTIONS + ("chardev",):
                raise HilError(f"--target qemu:{spec}: unknown option '{key}' "
                               f"(known: {', '.join(LINK_OPTIONS + ('chardev',))})")
            options[key] = value
        options.setdefault("timeout_ms", str(DEFAULT_TIMEOUT_MS))
        super().__init__(f"qemu:{spec}", options)
        self.chardev = options.get("chardev", "pipe")
        if self.chardev not in CHARDEVS:
            raise HilError(f"--target qemu:{spec}: chardev={self.chardev!r} must be one of {', '.join(CHARDEVS)}")
        self.elf = Path(elf) if elf else None
        if self.elf is not None and not self.elf.is_file():
            raise HilError(f"--target qemu:{spec}: no such ELF file '{elf}'")
        if self.elf is not None and _elf_header(self.elf) != ELF_ARM32_LE:
            raise HilError(f"--target qemu:{spec}: '{elf}' is not a 32-bit little-endian ARM ELF "
                           f"(build one with `hil firmware build`)")
        if shutil.which(QEMU) is None:
            raise HilError(f"--target qemu: {QEMU} not found (apt-get install qemu-system-arm)")
        self.qemu: QemuProcess | None = None

    def open_transport(self):
        elf = self.elf
        if elf is None:
            from hil.commands.firmware import DEFAULT_OUT, build

            elf = next(p for p in build(DEFAULT_OUT, "qemu") if p.name == "lf_board.elf")
        self.qemu = QemuProcess(elf, self.chardev)
        return self.qemu.transport

    def close(self) -> None:
        try:
            super().close()
        finally:
            if self.qemu is not None:
                self.qemu.stop()
                self.qemu = None
