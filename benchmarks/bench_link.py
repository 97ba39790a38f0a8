"""Round trips per second over a real pty pair, beside the raw pty rate, and the protocol's bytes per cycle.

    python benchmarks/bench_link.py [ROUNDS] [--passes N] [--parts]

All in one run, on the same machine state:
- ``raw pty``: 55 bytes out, 12 bytes back through a socat pty pair to an echo process
  (the floor any protocol over this pty pays);
- ``lockstep, emulator``: SENSOR → ACTUATOR round trips with ``hil emulate`` (the reference
  firmware in idle mode), telemetry off and on;
- ``lockstep, C board``: the same with board/host/simple_board (lfproto in C);
- ``CAN virtual`` (board in a thread) and ``CAN udp_multicast`` (board in a process);
- ``default scenario``: control steps per second over the pty vs in-process ``ref``.

The four pty measurements run back to back ``--passes`` times (default 3), each pass printed with
its shares of that pass's raw rate, since other jobs on the machine move the rates by 2× within
a minute; the table gives the median pass. Each pty row also gives its rate as a share of the raw
pty's, and the CPU time per round trip of
the rig (this thread), the board process and socat (Linux: ``/proc/PID/schedstat``), so the
cost of each end shows on a loaded machine too. ``--parts`` first prints the CPU time of each
part of a lockstep round trip in one process (no pty: encode, deframe, unpack, firmware step, …).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import threading
import time
import timeit
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from support.ptys import HIL, emulator, process, pty_pair  # noqa: E402

from device_models.frames import SensorFrame  # noqa: E402
from firmware_ref.config import FirmwareConfig  # noqa: E402
from hil.api import run_plan  # noqa: E402
from hil.link import budget  # noqa: E402
from hil.link import messages as m  # noqa: E402
from hil.link.board import BoardServer  # noqa: E402
from hil.link.client import BoardLink  # noqa: E402
from hil.link.transport import CanTransport, SerialTransport  # noqa: E402
from hil.runner import RunPlan  # noqa: E402
from hil.scenario_loader import load_scenario  # noqa: E402

ECHO = """
import os, sys, select
fd = os.open(sys.argv[1], os.O_RDWR | os.O_NOCTTY)
import tty; tty.setraw(fd)
got = 0
while True:
    data = os.read(fd, 4096)
    if not data: break
    got += len(data)
    while got >= 55:
        got -= 55
        os.write(fd, b"x" * 12)
"""


def cpu_ns(pid: int) -> int:
    """The CPU time a process has had (ns), 0 where /proc does not tell."""
    try:
        with open(f"/proc/{pid}/schedstat") as f:
            return int(f.read().split()[0])
    except (OSError, ValueError, IndexError):
        return 0


class CpuMeter:
    """CPU µs per round trip of the rig (this thread), the board process and socat."""

    def __init__(self, board_pid: int, socat_pid: int) -> None:
        self.pids = (board_pid, socat_pid)
        self.start = (time.thread_time_ns(), *map(cpu_ns, self.pids))

    def per_round(self, rounds: int) -> tuple[float, float, float]:
        now = (time.thread_time_ns(), *map(cpu_ns, self.pids))
        return tuple((b - a) / rounds / 1e3 for a, b in zip(self.start, now))


def raw_pty(rounds: int) -> tuple[float, tuple]:
    with pty_pair() as (rig, board, socat), process([sys.executable, "-c", ECHO, board]) as echo:
        time.sleep(0.3)
        port = SerialTransport(rig)
        out = b"y" * 55
        meter, t0 = CpuMeter(echo.pid, socat.pid), time.perf_counter()
        for _ in range(rounds):
            port.write(out)
            got = 0
            while got < 12:
                got += len(port.read(1.0))
        rate, cpu = rounds / (time.perf_counter() - t0), meter.per_round(rounds)
        port.close()
    return rate, cpu


def lockstep(link: BoardLink, rounds: int, telemetry: bool, meter=None) -> float:
    link.hello()
    link.configure(m.config_values(FirmwareConfig()) | {m.LINK_PREFIX + "telemetry": float(telemetry)})
    link.set_mode("idle")
    frame = SensorFrame(10)
    if meter:
        meter.__init__(*meter.pids)
    t0 = time.perf_counter()
    for k in range(rounds):
        frame.t_us = k * 1000
        link.step(frame)
    return rounds / (time.perf_counter() - t0)


def over_pty(board_args, rounds: int, telemetry: bool, ready: str) -> tuple[float, tuple]:
    with pty_pair() as (rig, board, socat), process([*board_args, board], ready=ready) as proc:
        link, meter = BoardLink(SerialTransport(rig)), CpuMeter(proc.pid, socat.pid)
        try:
            rate = lockstep(link, rounds, telemetry, meter)
            return rate, meter.per_round(rounds)
        finally:
            link.close()


class _Pipe:
    """A transport into a list, for the in-process parts."""

    name = "pipe"

    def __init__(self) -> None:
        self.chunks: list[bytes] = []
        self.peer: _Pipe = self

    def write(self, data: bytes) -> None:
        self.peer.chunks.append(bytes(data))

    def read(self, timeout_s: float) -> bytes:
        data = b"".join(self.chunks)
        self.chunks.clear()
        return data

    def close(self) -> None:
        pass


def parts(n: int = 20000) -> None:
    """CPU µs of each part of a lockstep round trip (warm, one process, best of 7)."""
    from firmware_ref.firmware import ReferenceFirmware
    from firmware_ref.interface import Telemetry
    from hil.link.framing import Deframer, encode_packet

    def cost(fn) -> float:
        return min(timeit.repeat(fn, number=n, repeat=7, timer=time.process_time)) / n * 1e6

    frame, pack, unpack = SensorFrame(10), m.sensor_packer(10), m.sensor_unpacker(10)
    frame.t_us = 1_234_000
    payload, fw, deframer, tel = pack(frame), ReferenceFirmware(), Deframer(), Telemetry()
    fw.set_mode("idle")
    cmd = fw.step(frame)
    sensor, tel_payload = encode_packet(m.SENSOR, 7, payload), m.encode_telemetry(fw.telemetry)
    actuator = encode_packet(m.ACTUATOR, 7, m.encode_actuator(cmd))
    rows = [("rig: pack SENSOR payload", lambda: pack(frame)),
            ("rig: encode SENSOR packet", lambda: encode_packet(m.SENSOR, 7, payload)),
            ("board: deframe SENSOR", lambda: deframer.feed(sensor)),
            ("board: unpack SENSOR", lambda: unpack(payload, frame)),
            ("board: firmware step (idle)", lambda: fw.step(frame)),
            ("board: encode ACTUATOR packet", lambda: encode_packet(m.ACTUATOR, 7, m.encode_actuator(cmd))),
            ("board: encode TELEMETRY packet", lambda: encode_packet(m.TELEMETRY, 7, m.encode_telemetry(fw.telemetry))),
            ("rig: deframe ACTUATOR", lambda: deframer.feed(actuator)),
            ("rig: decode TELEMETRY payload", lambda: m.decode_telemetry(tel_payload, tel))]
    print(f"{'part (in one process, CPU)':48s} {'µs':>9s}")
    for name, fn in rows:
        print(f"{name:48s} {cost(fn):9.2f}")
    for telemetry in (False, True):
        rig_end, board_end = _Pipe(), _Pipe()
        rig_end.peer, board_end.peer = board_end, rig_end
        server, link = BoardServer(board_end), BoardLink(rig_end)
        rig_read = rig_end.read

        def read(timeout_s: float, server=server, board_end=board_end, rig_read=rig_read) -> bytes:
            for packet in server._deframer.feed(board_end.read(0.0)):
                server._handle(*packet)
            return rig_read(timeout_s)
        rig_end.read = read
        lockstep(link, 10, telemetry)
        name = f"whole round trip, both ends, telemetry {'on' if telemetry else 'off'}"
        print(f"{name:48s} {cost(lambda link=link: link.step(frame)):9.2f}")
    print()


def can_virtual(rounds: int) -> float:
    channel = f"bench-{os.getpid()}"
    board_bus = CanTransport("virtual", channel, 0x611, 0x610)
    done = threading.Event()
    thread = threading.Thread(target=BoardServer(board_bus).serve, args=(done.is_set,), daemon=True)
    thread.start()
    link = BoardLink(CanTransport("virtual", channel, 0x610, 0x611))
    try:
        return lockstep(link, rounds, telemetry=False)
    finally:
        done.set()
        thread.join(2)
        link.close()
        board_bus.close()


def can_udp(rounds: int) -> float:
    group = f"239.75.{os.getpid() % 250}.1"
    with process([*HIL, "emulate", "--can", f"udp_multicast:{group}"], ready="hil emulate:"):
        link = BoardLink(CanTransport("udp_multicast", group, 0x610, 0x611), timeout_s=0.5)
        try:
            return lockstep(link, rounds, telemetry=False)
        finally:
            link.close()


def scenario_steps_per_s(target: str) -> float:
    loaded = load_scenario(ROOT / "scenarios/default.yaml")
    report = run_plan(RunPlan(loaded, 125.0, 1, target))
    return report.record["timing"]["steps"] / report.outcome.wall_time_s


def main() -> None:
    args = [a for a in sys.argv[1:] if a != "--parts"]
    passes = 3
    if "--passes" in args:
        i = args.index("--passes")
        passes = int(args[i + 1])
        del args[i:i + 2]
    rounds = int(args[0]) if args else 5000
    if "--parts" in sys.argv[1:]:
        parts()
    with tempfile.TemporaryDirectory() as build:
        subprocess.run(["make", "-s", "-C", str(ROOT / "board/host"), f"BUILD={build}"], check=True)
        c_board = [str(Path(build) / "simple_board")]
        runs = []
        for k in range(passes):
            runs.append([raw_pty(rounds),
                         over_pty([*HIL, "emulate", "--port"], rounds, False, "hil emulate:"),
                         over_pty([*HIL, "emulate", "--port"], rounds, True, "hil emulate:"),
                         over_pty(c_board, rounds, True, "simple_board:")])
            (raw, _), (off, _), (on, _), (c, _) = runs[-1]
            print(f"pass {k + 1} (load {os.getloadavg()[0]:.1f}): raw pty {raw:,.0f}/s; emulator {off:,.0f}/s "
                  f"({off / raw:.0%}) telemetry off, {on:,.0f}/s ({on / raw:.0%}) on; C board {c:,.0f}/s "
                  f"({c / raw:.0%})", flush=True)
        median = sorted(runs, key=lambda run: run[1][0] / run[0][0])[len(runs) // 2]
        rows = [
            ("raw pty (55 B out, 12 B back)", median[0]),
            ("lockstep, emulator, telemetry off", median[1]),
            ("lockstep, emulator, telemetry on", median[2]),
            ("lockstep, C board (lfproto)", median[3]),
            ("lockstep, CAN virtual (board in a thread)", can_virtual(rounds)),
            ("lockstep, CAN udp_multicast (board process)", can_udp(min(rounds, 2000))),
        ]
    raw = rows[0][1][0]
    print(f"\nthe median pass (by the emulator's share); load average {os.getloadavg()[0]:.1f}; "
          "CPU µs per round trip of the rig, the board (or echo), socat")
    print(f"{'link':48s} {'round trips/s':>14s} {'µs each':>9s} {'of raw':>7s} {'CPU rig/board/socat':>22s}")
    for name, result in rows:
        rate, cpu = result if isinstance(result, tuple) else (result, None)
        share = f"{rate / raw:7.0%}" if cpu else ""
        cpus = " / ".join(f"{c:.1f}" for c in cpu) if cpu else ""
        print(f"{name:48s} {rate:14,.0f} {1e6 / rate:9.1f} {share:>7s} {cpus:>22s}")
    cycle, tel = budget.cycle_bytes(10, False), budget.cycle_bytes(10, True)
    print(f"\nbytes per cycle: {cycle.down} down (SENSOR), {cycle.up} up (ACTUATOR), {tel.up} up with TELEMETRY")
    for baud in (115200, 921600, 2_000_000):
        print(f"  {baud:>9} baud: lockstep ≤ {int(budget.uart_max_rate_hz(baud, cycle, False)):>6} Hz "
              f"({int(budget.uart_max_rate_hz(baud, tel, False)):>6} Hz with telemetry), "
              f"real-time ≤ {int(budget.uart_max_rate_hz(baud, cycle, True)):>6} Hz")
    for bitrate, fd in ((500_000, False), (1_000_000, False), (1_000_000, True)):
        max_hz = int(budget.can_max_rate_hz(bitrate, cycle, fd))
        print(f"  {'CAN FD' if fd else 'CAN':>6} {bitrate:>9} bit/s: ≤ {max_hz:>6} Hz")
    with pty_pair() as (rig, board, _), emulator(board):
        serial_rate = scenario_steps_per_s(f"serial:{rig}")
    ref_rate = scenario_steps_per_s("ref")
    print(f"\ndefault scenario: {ref_rate:,.0f} steps/s in-process (ref), {serial_rate:,.0f} steps/s over the pty "
          f"(emulator), i.e. {serial_rate / 1000:.1f}× real time at 1 kHz")


if __name__ == "__main__":
    main()
