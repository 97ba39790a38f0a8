"""``hil bench --port PORT [--baud B] | --can INTERFACE:CHANNEL | --target SPEC [SCENARIO...]``: a board on the desk.

Handshake (name, version, build id), lockstep round-trip latency, real-time
streaming at the control rate (latency, missed deadlines), the link budget, then
the scenarios in lockstep. Exit 0 when every scenario passes, 1 otherwise.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from rich.console import Console

from device_models.frames import SensorFrame
from firmware_ref.config import FirmwareConfig
from hil.api import run_plan
from hil.commands import SUMMARIES
from hil.errors import HilError
from hil.link import budget
from hil.link import messages as m
from hil.link.client import BoardLink
from hil.runner import expand_runs
from hil.scenario_loader import load_scenario
from hil.targets import make_target
from hil.targets.link import LinkTarget


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("bench",
                                   help=SUMMARIES["bench"],
                                   description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", type=Path, metavar="SCENARIO", help="scenarios to run after the checks")
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--port", help="the board's serial port (see `hil ports`)")
    where.add_argument("--can", metavar="INTERFACE:CHANNEL", help="the board on a python-can bus instead")
    where.add_argument("--target", metavar="SPEC", help="any wire target of the registry, e.g. labgrid:PLACE")
    parser.add_argument("--baud", type=int, help="baud rate; also checks the link budget (default 115200, unchecked)")
    parser.add_argument("--rounds", type=int, default=2000, help="lockstep round trips to time (default 2000)")
    parser.add_argument("--realtime-s", type=float, default=2.0, help="seconds of real-time streaming (default 2)")
    parser.add_argument("--rate", type=float, default=1000.0, help="real-time control rate, Hz (default 1000)")
    parser.set_defaults(func=run)


def _stats_ms(samples_s: list[float]) -> str:
    ms = np.asarray(samples_s) * 1e3
    return (f"median {np.median(ms):.3f} ms, p99 {np.percentile(ms, 99):.3f} ms, max {ms.max():.3f} ms "
            f"({len(ms)} samples)")


def run(args: argparse.Namespace) -> int:
    baud = args.baud or 115200
    if args.rounds < 1 or args.realtime_s < 0 or args.rate <= 0 or baud <= 0:
        raise HilError("--rounds must be ≥ 1, --realtime-s ≥ 0, --rate and --baud > 0")
    loaded = [load_scenario(path) for path in args.scenarios]  # bad files fail before the board is touched
    console = Console(width=None if sys.stdout.isatty() else 110, highlight=False)

    def say(text: str) -> None:
        console.print(text, soft_wrap=True)

    if args.port:
        target = f"serial:{args.port}" + (f"?baud={args.baud}" if args.baud else "")
    else:
        target = args.target or f"can:{args.can}"
    wire = make_target(target)
    if not isinstance(wire, LinkTarget):
        raise HilError(f"--target {target}: hil bench needs a board on a wire (serial, can, labgrid, a plugin's)")
    link = BoardLink(wire.open_transport(), timeout_s=0.5)
    try:
        hello = link.hello()
        say(f"board    {hello.name} {hello.version}  build {hello.build_id}  protocol {hello.protocol_version}"
            f"  frame layout {hello.frame_layout_version}  {hello.sensor_count} sensors"
            f"  capabilities {hello.capabilities:#x}")
        config = FirmwareConfig(control_rate_hz=args.rate, sensor_count=hello.sensor_count)
        link.configure(m.config_values(config) | {m.LINK_PREFIX + "telemetry": 0.0})
        link.set_mode("idle")
        frame = SensorFrame(hello.sensor_count)
        times = []
        for k in range(args.rounds):
            frame.t_us = k * 1000
            t0 = time.perf_counter()
            link.step(frame)
            times.append(time.perf_counter() - t0)
        say(f"lockstep {1.0 / np.mean(times):,.0f} round trips/s; {_stats_ms(times)}")
        if args.realtime_s > 0:
            link.start_realtime(args.rate)
            for k in range(int(args.realtime_s * args.rate)):
                frame.t_us = k * 1000
                link.step_realtime(frame)
            link.finish_realtime()
            stats = link.realtime
            assert stats is not None  # start_realtime() made it
            rt = stats.summary()
            say(f"realtime {args.rate:g} Hz for {args.realtime_s:g} s: {rt['missed_deadlines']} missed "
                          f"deadlines; latency median {rt['median_ms']:.3f} ms, p99 {rt['p99_ms']:.3f} ms, "
                          f"max {rt['max_ms']:.3f} ms ({rt['replies']} replies)")
            link.realtime = None
        cycle = budget.cycle_bytes(hello.sensor_count, False, hello.sensor_omit)
        with_tel = budget.cycle_bytes(hello.sensor_count, True, hello.sensor_omit)
        fits = (f"at {baud} baud lockstep fits {int(budget.uart_max_rate_hz(baud, cycle, False))} Hz"
                f" ({int(budget.uart_max_rate_hz(baud, with_tel, False))} Hz with telemetry)"
                " — a pty or USB CDC port ignores the baud rate") if args.port else (
                f"CAN at 1 Mbit/s fits {int(budget.can_max_rate_hz(1_000_000, cycle, False))} Hz, "
                f"CAN FD {int(budget.can_max_rate_hz(1_000_000, cycle, True))} Hz") if args.can else (
                f"{target}: see the link budget of its kind (docs/protocol.md)")
        say(f"budget   {cycle.down} B down + {cycle.up} B up a cycle ({with_tel.up} B up with telemetry): {fits}")
        if link.event_count:
            say(f"link     {link.event_count} faults: " + "; ".join(e.describe() for e in link.events[:3]))
    finally:
        link.close()
        wire.close()
    from hil.commands.run import verdict_table

    passed = True
    for scenario in loaded:
        for plan in expand_runs(scenario, target=target):
            report = run_plan(plan)
            console.print(verdict_table(report))
            passed &= report.passed
    return 0 if passed else 1
