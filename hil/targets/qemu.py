"""``--target qemu[:ELF][?channel=…&chardev=…&…]``: a firmware on an emulated STM32F405 (QEMU's
``netduinoplus2``), spoken to with the wire protocol (docs/qemu.md).

Without ``ELF`` the C port of the reference controller (``board/``) is built, or brought up to
date, into ``board/build`` (``hil firmware build``; an incremental ``make``). ``channel`` picks
the firmware's byte transport: ``semihost`` (the default without ``ELF``: ARM semihosting
SYS_READ/SYS_WRITE on QEMU's stdin/stdout, a whole frame per call, ~10× the USART's round trips)
or ``usart`` (the default with an ``ELF``: USART1, the path a real board takes). For ``usart``,
``chardev`` picks how QEMU's USART reaches the rig: ``pipe`` (default: a FIFO pair, the fastest
measured), ``unix`` (a UNIX socket), ``tcp`` (loopback) or ``pty``. ``cost=on`` times the
controller's step on the emulated core (``-icount shift=0``, a ``-DLF_STEP_COST`` build) and
reports instructions per step per mode when the run ends. The link options of every wire target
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
import sys
import tempfile
import time
from pathlib import Path
from urllib.parse import parse_qsl

from hil.errors import HilError
from hil.link import messages as m
from hil.link.framing import Deframer, encode_packet
from hil.link.transport import PortLost, SerialTransport, Transport
from hil.targets.child import ChildTransport, start_child, stop_child
from hil.targets.link import LINK_OPTIONS, LinkTarget, option_switch

QEMU = "qemu-system-arm"
MACHINE = "netduinoplus2"
CHARDEVS = ("pipe", "unix", "tcp", "pty")
CHANNELS = ("usart", "semihost")
ELF_FOR_CHANNEL = {"usart": "lf_board.elf", "semihost": "lf_board_semihost.elf"}   # board/Makefile
QEMU_OPTIONS = ("channel", "chardev", "cost")
COST_BUILD = "cost"            # under board/build: the -DLF_STEP_COST boards
MODES = ("idle", "calibrate", "mapping", "fast")   # lf_mode, the numbers in the firmware's lf_cost lines
MCU_CLOCKS_HZ = (("STM32F405", 168e6), ("STM32F767", 216e6))
BOOT_TIMEOUT_S = 10.0          # QEMU started → the firmware answers HELLO_REQ
PROBE_SEQ = 0xFFFF             # the boot probe's seq; the link numbers its requests from 1
QUIET_S = 0.05                 # after the probe's answer, this long without bytes: probes drained
EXIT_FAULT = 86               # board/qemu/startup.c: the fault handler's semihosting exit code
DEFAULT_TIMEOUT_MS = 500       # per reply: QEMU shares the host's cores, 100 ms stalls happen under load
SEMIHOST_EXIT_S = 1.0          # stdin closed → the firmware's main returns → QEMU exits


class QemuProcess:
    """One QEMU with ``elf`` loaded and its byte stream on ``channel``: USART1 on ``chardev``, or
    semihosting on QEMU's stdin/stdout; ``transport`` talks to it once the firmware answers HELLO
    (``wait_for_board``; off for a raw firmware, e.g. the echo). ``icount``: ``-icount shift=0``."""

    def __init__(self, elf: Path, chardev: str, qemu: str = QEMU, wait_for_board: bool = True,
                 channel: str = "usart", icount: bool = False) -> None:
        self.elf, self.chardev, self.channel, self.icount = elf, chardev, channel, icount
        self._dir = tempfile.TemporaryDirectory(prefix="lf-qemu-")
        self._log_path = Path(self._dir.name) / "qemu.log"
        self.proc: subprocess.Popen | None = None
        self.transport: Transport | None = None
        self.log = ""              # QEMU's stderr (and the USART's stdout), read when it stops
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
        if self.channel == "semihost":
            self._start_semihost(qemu)
            return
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
        with open(self._log_path, "wb") as log:
            self.proc = self._spawn(qemu, serial, stdin=subprocess.DEVNULL, stdout=log, stderr=log)
        self.transport = self._connect(d, self.proc)

    def _spawn(self, qemu: str, serial: list[str], **popen) -> subprocess.Popen:
        cmd = [qemu, "-M", MACHINE, "-nographic", "-monitor", "none", "-nodefaults", *serial,
               "-semihosting-config", "enable=on,target=native", "-kernel", str(self.elf)]
        if self.icount:
            cmd[1:1] = ["-icount", "shift=0"]
        try:
            return start_child(cmd, **popen)
        except OSError as err:
            raise HilError(f"--target qemu: cannot start {qemu}: {err.strerror or err}") from None

    def _start_semihost(self, qemu: str) -> None:
        """The firmware's SYS_OPEN(":tt") is QEMU's own stdin/stdout: two pipes, the rig's ends here.
        (QEMU's stdout carries nothing else: ``-nodefaults``, no serial, no monitor on stdio.)"""
        to_qemu, from_qemu = os.pipe(), os.pipe()
        try:
            with open(self._log_path, "wb") as log:
                self.proc = self._spawn(qemu, [], stdin=to_qemu[0], stdout=from_qemu[1], stderr=log)
        except BaseException:
            for fd in (*to_qemu, *from_qemu):
                os.close(fd)
            raise
        os.close(to_qemu[0])
        os.close(from_qemu[1])
        self.transport = ChildTransport(f"qemu:{self.elf.name}", from_qemu[0], to_qemu[1], self.proc,
                                        self.exit_reason)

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
        """Terminate QEMU (SIGTERM, then SIGKILL after a timeout) and remove its files. On the
        semihosting channel the closed stdin ends the firmware's read first (its main returns,
        QEMU exits 0): a vCPU blocked in SYS_READ holds QEMU's main loop, so SIGTERM would wait."""
        if self.transport is not None:
            self.transport.close()
            self.transport = None
            if self.channel == "semihost" and self.proc is not None:
                try:
                    self.proc.wait(SEMIHOST_EXIT_S)
                except subprocess.TimeoutExpired:
                    pass
        stop_child(self.proc)
        self.log = self._read_log()
        self._dir.cleanup()

    def _read_log(self) -> str:
        try:
            return self._log_path.read_text(errors="replace")
        except OSError:
            return ""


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
            if key not in LINK_OPTIONS + QEMU_OPTIONS:
                raise HilError(f"--target qemu:{spec}: unknown option '{key}' "
                               f"(known: {', '.join(LINK_OPTIONS + QEMU_OPTIONS)})")
            options[key] = value
        options.setdefault("timeout_ms", str(DEFAULT_TIMEOUT_MS))
        super().__init__(f"qemu:{spec}", options)
        self.chardev = options.get("chardev", "pipe")
        if self.chardev not in CHARDEVS:
            raise HilError(f"--target qemu:{spec}: chardev={self.chardev!r} must be one of {', '.join(CHARDEVS)}")
        self.channel = options.get("channel", "usart" if elf else "semihost")
        if self.channel not in CHANNELS:
            raise HilError(f"--target qemu:{spec}: channel={self.channel!r} must be one of {', '.join(CHANNELS)}")
        if self.channel == "semihost" and "chardev" in options:
            raise HilError(f"--target qemu:{spec}: chardev applies to channel=usart only "
                           f"(channel=semihost uses QEMU's stdin/stdout)")
        self.cost = option_switch(options, "cost", False, f"qemu:{spec}")
        self.step_cost: dict = {}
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

            out, defines = (DEFAULT_OUT / COST_BUILD, {"LF_STEP_COST": 1}) if self.cost else (DEFAULT_OUT, None)
            usart = next(p for p in build(out, "qemu", defines) if p.name == ELF_FOR_CHANNEL["usart"])
            elf = usart.with_name(ELF_FOR_CHANNEL[self.channel])
        self.qemu = QemuProcess(elf, self.chardev, channel=self.channel, icount=self.cost)
        return self.qemu.transport

    def close(self) -> None:
        try:
            super().close()
        finally:
            if self.qemu is not None:
                self.qemu.stop()
                if self.cost:
                    self._report_cost(self.qemu.log)
                self.qemu = None

    def _report_cost(self, log: str) -> None:
        self.step_cost = parse_step_cost(log)
        if self.step_cost:
            print(f"hil: {describe_step_cost(self.step_cost)}", file=sys.stderr)
        else:
            print(f"hil: --target {self.spec}: cost=on, but the firmware printed no lf_cost lines "
                  f"(build it with -DLF_STEP_COST, board/qemu/step_cost.h)", file=sys.stderr)

    def link_summary(self) -> dict:
        summary = super().link_summary()
        if self.step_cost:
            summary["step_cost"] = self.step_cost
        return summary


_COST_LINE = re.compile(r"^lf_cost (cal|step|set_mode) (.*)$", re.M)


def parse_step_cost(log: str) -> dict:
    """The ``lf_cost`` lines of a ``-DLF_STEP_COST`` board (board/qemu/step_cost.h) → instructions
    per step per mode (the last cumulative line of each mode) and per mode change, with the
    calibration that turns SysTick ticks into instructions under ``-icount shift=0``."""
    per_tick = None
    steps: dict[str, dict] = {}
    set_mode: dict[str, list[float]] = {}
    for kind, fields in _COST_LINE.findall(log):
        v = {key: int(value) for key, value in re.findall(r"(\w+)=(\d+)", fields)}
        if kind == "cal" and v.get("ticks"):
            per_tick = v["insns"] / v["ticks"]
        elif per_tick is None or v.get("mode", len(MODES)) >= len(MODES):
            continue
        elif kind == "step" and v["n"]:
            steps[MODES[v["mode"]]] = {"steps": v["n"], "instructions_mean": v["sum"] * per_tick / v["n"],
                                       "instructions_max": v["max"] * per_tick}
        elif kind == "set_mode":
            set_mode.setdefault(MODES[v["mode"]], []).append(v["ticks"] * per_tick)
    if not steps or per_tick is None:
        return {}
    return {"steps": steps, "set_mode_instructions_max": {k: max(x) for k, x in set_mode.items()},
            "ticks_per_instruction": 1.0 / per_tick}


def describe_step_cost(cost: dict) -> str:
    """One paragraph: instructions per step per driving mode, and the share of a 1 ms tick."""
    parts = []
    for mode in ("mapping", "fast", "calibrate"):
        s = cost["steps"].get(mode)
        if s:
            shares = ", ".join(f"{s['instructions_max'] / (hz * 1e-3):.1%} at {hz / 1e6:.0f} MHz"
                               for _, hz in MCU_CLOCKS_HZ)
            parts.append(f"{mode} {s['instructions_mean']:,.0f} mean, {s['instructions_max']:,.0f} max "
                         f"({s['steps']} steps; the max is {shares} of a 1 ms tick)")
    text = ("the controller's step on the emulated Cortex-M4 (-icount shift=0; instructions, at one "
            "cycle each): " + "; ".join(parts))
    plan = cost["set_mode_instructions_max"].get("fast")
    if plan is not None:
        text += (f"; planning the fast lap (set_mode fast) {plan:,.0f}, "
                 + ", ".join(f"{plan / hz * 1e3:.1f} ms at {hz / 1e6:.0f} MHz" for _, hz in MCU_CLOCKS_HZ))
    return text
