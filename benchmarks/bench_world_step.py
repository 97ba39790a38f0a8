"""Cost of one World step (``sense()`` + ``actuate()``) for the default robot; prints µs per step.

    python benchmarks/bench_world_step.py [SCENARIO]

Three figures, each the best of several repeats (the machine may be shared; a reference
loop is timed too, so figures from different moments can be compared):

- ``straight``: constant PWM along the default track's first straight (the robot is put
  back at the start every 0.8 m so the bar stays on the line), the loop as the runner
  calls it;
- ``mapping lap``: the calibration and the mapping lap as ``hil run`` drives them, in
  closed loop with the reference firmware, recorded (the firmware's commands), then
  replayed open loop on a fresh World of the same seed: the same lap, bit for bit, with
  the firmware's steering, speed and line losses, but only the World in the timing;
- ``closed loop``: the same lap live, World and firmware interleaved, timing only the
  World's calls: what the runner sees (the firmware's code and data share the caches).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from device_models.frames import ActuatorFrame  # noqa: E402
from device_models.world_fused import FusedWorld  # noqa: E402
from firmware_ref.config import FirmwareConfig  # noqa: E402
from firmware_ref.firmware_fused import FusedFirmware  # noqa: E402
from hil.model_params import world_params  # noqa: E402
from hil.runner import robot_start_pose  # noqa: E402
from hil.scenario_loader import load_scenario  # noqa: E402

REPEATS = 7
STEPS = 4000


def straight(w: FusedWorld) -> float:
    """µs per step at constant PWM on the start straight."""
    start = w.truth.x, w.truth.y, w.truth.theta
    cmd = ActuatorFrame(1500, 1500)
    best = float("inf")
    for _ in range(REPEATS):
        w.reset(*start)
        sense, actuate, truth = w.sense, w.actuate, w.truth
        t0 = time.perf_counter()
        for _ in range(STEPS):
            sense()
            actuate(cmd)
            if truth.x > start[0] + 0.8:  # the first straight is 1 m long
                w.reset(*start)
        best = min(best, (time.perf_counter() - t0) / STEPS)
    return best * 1e6


class Lap:
    """The runner's calibration + mapping lap with the reference firmware, on a World of a fixed seed."""

    def __init__(self, loaded, offset_mm: float, max_steps: int = 40000) -> None:
        self.loaded, self.offset_mm, self.max_steps = loaded, offset_mm, max_steps
        run = loaded.scenario.run
        self.calibration_steps = int(round(run.calibration_s * run.control_rate_hz))
        self.start = robot_start_pose(loaded.track, offset_mm / 1000.0)

    def world(self) -> FusedWorld:
        return FusedWorld(world_params(self.loaded.scenario), self.loaded.track, self.offset_mm / 1000.0,
                          np.random.default_rng(1))

    def calibrate(self, w: FusedWorld, step) -> list[ActuatorFrame]:
        w.reset(*self.start)
        w.surface_override = "background"
        cmds = []
        for _ in range(self.calibration_steps):
            cmd = _copy(step(w.sense()))
            w.actuate(cmd)
            cmds.append(cmd)
        w.surface_override = None
        w.reset(*self.start)
        return cmds

    def record(self) -> tuple[list[ActuatorFrame], list[ActuatorFrame], float]:
        """(calibration commands, mapping commands, arc length covered) of one closed-loop lap."""
        w, fw = self.world(), self.firmware()
        fw.set_mode("calibrate")
        calibration = self.calibrate(w, fw.step)
        fw.set_mode("mapping")
        truth, length = w.truth, self.loaded.track.length_m
        cmds, covered, s_last = [], 0.0, truth.s_m
        while len(cmds) < self.max_steps and covered < 0.98 * length:
            cmd = _copy(fw.step(w.sense()))
            w.actuate(cmd)
            cmds.append(cmd)
            ds = truth.s_m - s_last
            if ds == ds:  # not nan: the bar is within reach of the line
                covered += ds if ds > -0.5 * length else ds + length  # across the start of a loop
                s_last = truth.s_m
        return calibration, cmds, covered

    def firmware(self) -> FusedFirmware:
        fw = FusedFirmware()
        fw.reset(FirmwareConfig.from_scenario(self.loaded.scenario, self.offset_mm))
        return fw

    def closed_loop(self, steps: int) -> tuple[float, float]:
        """µs per step of the World's calls (sense, actuate) in the live closed loop."""
        w, fw = self.world(), self.firmware()
        fw.set_mode("calibrate")
        self.calibrate(w, fw.step)
        fw.set_mode("mapping")
        sense, actuate, step, clock = w.sense, w.actuate, fw.step, time.perf_counter
        t_sense = t_act = 0.0
        for _ in range(steps):
            t0 = clock()
            frame = sense()
            t1 = clock()
            cmd = step(frame)
            t2 = clock()
            actuate(cmd)
            t_act += clock() - t2
            t_sense += t1 - t0
        return 1e6 * t_sense / steps, 1e6 * t_act / steps


def _copy(cmd: ActuatorFrame) -> ActuatorFrame:
    return ActuatorFrame(cmd.duty_left, cmd.duty_right, cmd.brake)


def replay(lap: Lap, calibration: list[ActuatorFrame], cmds: list[ActuatorFrame]) -> tuple[float, float]:
    """µs per step replaying the recorded lap open loop (same seed, same commands: the same lap)."""
    best = float("inf")
    for _ in range(3):
        w = lap.world()
        w.reset(*lap.start)
        w.surface_override = "background"
        for cmd in calibration:
            w.sense()
            w.actuate(cmd)
        w.surface_override = None
        w.reset(*lap.start)
        sense, actuate = w.sense, w.actuate
        t0 = time.perf_counter()
        for cmd in cmds:
            sense()
            actuate(cmd)
        best = min(best, (time.perf_counter() - t0) / len(cmds))
    return best * 1e6, w.truth.s_m


def reference() -> float:
    """µs for 100 float multiply-adds in a Python loop: how fast this machine is right now."""
    def loop() -> None:
        y = 1.5
        for _ in range(100):
            y = y * 1.0000001 + 0.1

    best = float("inf")
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for _ in range(1000):
            loop()
        best = min(best, (time.perf_counter() - t0) / 1000)
    return best * 1e6


def main() -> int:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "scenarios" / "default.yaml"
    loaded = load_scenario(path)
    offset = loaded.scenario.robot.offsets_mm[0]
    lap = Lap(loaded, offset)
    w = lap.world()
    print(f"world step, {path.name} at l = {offset:g} mm: {w.bar.n} sensors, "
          f"{w.substeps} substep(s) per {w.dt * 1e3:g} ms period")
    print(f"  straight, constant PWM  : {straight(w):6.2f} µs/step (best of {REPEATS} × {STEPS})")
    calibration, cmds, covered = lap.record()
    us, s_end = replay(lap, calibration, cmds)
    print(f"  mapping lap, replayed   : {us:6.2f} µs/step ({len(cmds)} steps of the reference firmware's "
          f"lap, {covered:.2f} m, ends at s = {s_end:.2f} m)")
    best = min((lap.closed_loop(len(cmds)) for _ in range(3)), key=sum)
    print(f"  mapping lap, closed loop: {sum(best):6.2f} µs/step (sense {best[0]:.2f} + actuate {best[1]:.2f}, "
          f"firmware between)")
    print(f"  machine reference       : {reference():6.2f} µs per 100 Python float multiply-adds")
    return 0


if __name__ == "__main__":
    sys.exit(main())
