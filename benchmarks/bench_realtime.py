"""Real-time factor of a scenario in closed loop (simulated s per wall s), with and without Rerun.

    python benchmarks/bench_realtime.py [SCENARIO] [--repeat N]

Prints the whole-run figures of ``hil.api.run_plan`` (what ``hil run`` does), the
Rerun overhead, a per-step breakdown of the closed loop (world sense, firmware
step, world actuate) measured in the same process, and the runner's course judge
(``hil.course_progress``) replayed over the run's recorded truth.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from device_models.world_fused import FusedWorld  # noqa: E402
from firmware_ref.config import FirmwareConfig  # noqa: E402
from firmware_ref.firmware_fused import FusedFirmware  # noqa: E402
from hil.api import run_plan  # noqa: E402
from hil.model_params import world_params  # noqa: E402
from hil.runner import _course, execute, expand_runs, robot_start_pose  # noqa: E402
from hil.scenario_loader import load_scenario  # noqa: E402


def whole_runs(plan, repeat: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for label, rec in (("without Rerun", None), ("with Rerun", Path(tmp) / "run.rrd")):
            best = None
            for _ in range(repeat):
                t0 = time.perf_counter()
                report = run_plan(plan, rec)
                wall = time.perf_counter() - t0
                best = wall if best is None else min(best, wall)
            timing = report.record["timing"]
            sim = timing["sim_time_s"]
            print(f"  {label:14s}: {sim:6.2f} s simulated in {best:5.2f} s wall → {sim / best:5.1f}× real time "
                  f"({1e6 * best / timing['steps']:5.1f} µs/step over {timing['steps']} steps, loop only "
                  f"{1e6 * timing['wall_time_s'] / timing['steps']:5.1f} µs/step)")
            if rec is None:
                without = best
        print(f"  Rerun overhead: {100 * (best - without) / without:5.1f} %")


def breakdown(loaded, offset_mm: float, steps: int = 15000) -> None:
    """Per-step cost of each part of the loop on the mapping lap."""
    scenario, track = loaded.scenario, loaded.track
    world = FusedWorld(world_params(scenario), track, offset_mm / 1000.0, np.random.default_rng(1))
    fw = FusedFirmware()
    fw.reset(FirmwareConfig.from_scenario(scenario, offset_mm))
    start = robot_start_pose(track, offset_mm / 1000)
    world.reset(*start)
    world.surface_override = "background"
    fw.set_mode("calibrate")
    for _ in range(200):
        world.actuate(fw.step(world.sense()))
    world.surface_override = None
    world.reset(*start)
    fw.set_mode("mapping")
    clock = time.perf_counter
    t_sense = t_fw = t_act = 0.0
    for _ in range(steps):
        t0 = clock()
        frame = world.sense()
        t1 = clock()
        cmd = fw.step(frame)
        t2 = clock()
        world.actuate(cmd)
        t3 = clock()
        t_sense += t1 - t0
        t_fw += t2 - t1
        t_act += t3 - t2
    k = 1e6 / steps
    print(f"  closed-loop breakdown over {steps} mapping steps (s = {world.truth.s_m:.2f} m): "
          f"world.sense {k * t_sense:5.1f} µs, firmware.step {k * t_fw:5.1f} µs, "
          f"world.actuate {k * t_act:5.1f} µs")


class _Truth:
    __slots__ = ("s_m", "bar_lateral_m", "x", "y", "theta", "v", "omega")


def judge_replay(plan, repeat: int = 5) -> None:
    """Per-step cost of the course judge: the run's truth fed back step by step, less the bare loop."""
    outcome = execute(plan)
    trace, scenario = outcome.trace, plan.loaded.scenario
    driven = trace.phase > 0
    rows = list(zip(*(trace.truth[name][driven].tolist() for name in _Truth.__slots__)))
    truth = _Truth()
    world = type("W", (), {"truth": truth})()

    def replay(judged: bool) -> float:
        course = _course(outcome.track, world, scenario, plan.offset_mm)
        advance = course.advance if judged else (lambda: 0)
        t0 = time.perf_counter()
        for truth.s_m, truth.bar_lateral_m, truth.x, truth.y, truth.theta, truth.v, truth.omega in rows:
            advance()
        return time.perf_counter() - t0

    judged = min(replay(True) for _ in range(repeat))
    bare = min(replay(False) for _ in range(repeat))
    print(f"  course judge: {1e9 * (judged - bare) / len(rows):5.0f} ns/step over {len(rows)} steps "
          f"(replayed with the judge {1e9 * judged / len(rows):.0f} ns/step, bare loop {1e9 * bare / len(rows):.0f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios" / "default.yaml"))
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    loaded = load_scenario(args.scenario)
    plan = expand_runs(loaded)[0]
    print(f"{loaded.scenario.name} at {loaded.scenario.run.control_rate_hz:g} Hz, l = {plan.offset_mm:g} mm, "
          f"mode {loaded.scenario.run.mode} (best of {args.repeat})")
    whole_runs(plan, args.repeat)
    breakdown(loaded, plan.offset_mm)
    judge_replay(plan)


if __name__ == "__main__":
    main()
