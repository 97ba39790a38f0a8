"""Round trips per second through QEMU's emulated STM32, per channel (USART1 on each character
device, semihosting on QEMU's stdin/stdout), beside the same C board built for the host on a pty.

    python benchmarks/bench_qemu.py [ROUNDS] [--default]

All in one run, on the same machine state (the load average is printed before and after):
- ``raw``: 55 bytes out, the same 55 back from the bare-metal echo ELF (board/qemu/echo_main.c),
  for each chardev (pipe = a FIFO pair, unix socket, tcp loopback, pty) and over semihosting;
- ``lockstep``: SENSOR → (TELEMETRY +) ACTUATOR round trips with the controller ELF
  (``--target qemu``, idle mode), telemetry on, and off over the fastest chardev and semihosting;
- ``host``: the same C (board/qemu/lf_board.c built with LF_HOST) over a socat pty pair;
- the short scenario (tests/data/qemu/short.yaml, ~5 200 steps) end to end on each, and with
  ``--default`` the default scenario (31 700 steps) through QEMU on each channel: real-time factors;
- the controller's step on the emulated core: instructions per step per mode (``cost=on``, a
  -DLF_STEP_COST board under ``-icount shift=0``, semihosting), on the short scenario (the
  default one with ``--default``).
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from support.ptys import process, pty_pair  # noqa: E402

from device_models.frames import SensorFrame  # noqa: E402
from firmware_ref.config import FirmwareConfig  # noqa: E402
from hil.api import run_plan  # noqa: E402
from hil.commands.firmware import build  # noqa: E402
from hil.runner import execute, expand_runs  # noqa: E402
from hil.scenario_loader import load_scenario  # noqa: E402
from hil.targets import make_target  # noqa: E402
from hil.targets.qemu import CHARDEVS, QemuProcess, describe_step_cost  # noqa: E402

SHORT = ROOT / "tests" / "data" / "qemu" / "short.yaml"
DEFAULT = ROOT / "scenarios" / "default.yaml"
FRAME = 55


def semihost(elf: Path) -> Path:
    return elf.with_name(elf.stem + "_semihost.elf")


def raw(echo_elf: Path, chardev: str, rounds: int, size: int = FRAME, channel: str = "usart") -> float:
    qemu = QemuProcess(echo_elf, chardev, wait_for_board=False, channel=channel)
    port = qemu.transport
    try:
        got = b""
        while b"\x55" not in got:              # bytes before the USART is enabled are dropped
            port.write(b"\x55")
            got = port.read(0.1)
        while port.read(0.05):
            pass
        out = bytes(range(1, size + 1))
        t0 = time.perf_counter()
        for _ in range(rounds):
            port.write(out)
            n = 0
            while n < size:
                data = port.read(1.0)
                if not data:
                    raise TimeoutError(f"raw {chardev}: no echo within 1 s")
                n += len(data)
        return rounds / (time.perf_counter() - t0)
    finally:
        qemu.stop()


def lockstep(spec: str, rounds: int) -> float:
    target = make_target(spec)
    try:
        target.open(FirmwareConfig())
        target.set_mode("idle")
        frame = SensorFrame(10)
        frame.vbat_adc = 3061
        t0 = time.perf_counter()
        for k in range(rounds):
            frame.t_us = k * 1000
            target.step(frame)
        return rounds / (time.perf_counter() - t0)
    finally:
        target.close()


def scenario_run(spec: str, scenario: Path = SHORT):
    """(steps per wall second, real-time factor, verdicts) of one run of ``scenario`` on ``spec``."""
    report = run_plan(expand_runs(load_scenario(scenario), spec)[0])
    assert report.outcome.completed, report.outcome.target_error
    timing = report.record["timing"]
    verdicts = {(s["name"], s["measurement"]): s["passed"] for s in report.record["specs"]
                if s["name"] != "target_link"}
    return timing["steps"] / report.outcome.wall_time_s, timing["sim_time_s"] / report.outcome.wall_time_s, verdicts


def scenario_steps_per_s(spec: str) -> float:
    return scenario_run(spec)[0]


def load() -> str:
    return "load average " + ", ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    args = [a for a in sys.argv[1:] if a != "--default"]
    rounds = int(args[0]) if args else 2000
    print(f"before: {load()} ({os.cpu_count()} cores)")
    with tempfile.TemporaryDirectory() as out:
        elf, echo = build(Path(out), "qemu")
        elf_sh, echo_sh = semihost(elf), semihost(echo)
        host_board = build(Path(out), "host")[1]
        cost_elf = semihost(build(Path(out) / "cost", "qemu", {"LF_STEP_COST": 1})[0])
        rows = [(f"raw, {c} ({FRAME} B out, {FRAME} B back)", raw(echo, c, rounds)) for c in CHARDEVS]
        rows.append((f"raw, semihosting ({FRAME} B out, {FRAME} B back)", raw(echo_sh, "", rounds, channel="semihost")))
        rows += [(f"raw, pipe ({n} B out, {n} B back)", raw(echo, "pipe", rounds, n)) for n in (43, 20)]
        rows += [(f"lockstep, QEMU {c}, telemetry on", lockstep(f"qemu:{elf}?chardev={c}", rounds)) for c in CHARDEVS]
        rows.append(("lockstep, QEMU semihosting, telemetry on", lockstep(f"qemu:{elf_sh}?channel=semihost", rounds)))
        rows.append(("lockstep, QEMU pipe, telemetry off", lockstep(f"qemu:{elf}?chardev=pipe&telemetry=off", rounds)))
        rows.append(("lockstep, QEMU semihosting, telemetry off",
                     lockstep(f"qemu:{elf_sh}?channel=semihost&telemetry=off", rounds)))
        with pty_pair() as (rig, board, _), process([str(host_board), board], ready="lf_board:"):
            rows.append(("lockstep, host build over a pty, telemetry on", lockstep(f"serial:{rig}", rounds * 5)))
            host_scenario = scenario_steps_per_s(f"serial:{rig}")
        print(f"{'link':48s} {'round trips/s':>14s} {'µs each':>9s}")
        for name, rate in rows:
            print(f"{name:48s} {rate:14,.0f} {1e6 / rate:9.1f}")
        qemu_usart = scenario_steps_per_s(f"qemu:{elf}")
        qemu_sh = scenario_steps_per_s(f"qemu:{elf_sh}?channel=semihost")
        ref = scenario_steps_per_s("ref")
        print(f"\nshort scenario (mapping + fast lap): {ref:,.0f} steps/s in-process (ref), {host_scenario:,.0f} "
              f"over the pty (host build), through QEMU {qemu_usart:,.0f} (USART1, pipe) and {qemu_sh:,.0f} "
              f"(semihosting), i.e. {qemu_usart / 1000:.2f}× and {qemu_sh / 1000:.2f}× real time at 1 kHz")
        if "--default" in sys.argv[1:]:
            ref_verdicts = scenario_run("ref", DEFAULT)[2]
            for name, spec in (("semihosting", f"qemu:{elf_sh}?channel=semihost"), ("USART1, pipe", f"qemu:{elf}")):
                steps_s, factor, verdicts = scenario_run(spec, DEFAULT)
                print(f"default scenario through QEMU ({name}): {steps_s:,.0f} steps/s, {factor:.2f}× real time, "
                      f"verdicts {'equal to' if verdicts == ref_verdicts else 'DIFFERENT from'} ref")
        scenario = DEFAULT if "--default" in sys.argv[1:] else SHORT
        cost = make_target(f"qemu:{cost_elf}?channel=semihost&cost=on")
        execute(expand_runs(load_scenario(scenario), "qemu")[0], target=cost)
        print(f"\n{scenario.stem} scenario, {describe_step_cost(cost.step_cost)}")
    print(f"after: {load()}")


if __name__ == "__main__":
    os.environ.setdefault("COLUMNS", "120")
    main()
