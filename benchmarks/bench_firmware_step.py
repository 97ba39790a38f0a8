"""Cost of one FusedFirmware.step in CPython, on frames recorded in closed loop.

    .venv/bin/python benchmarks/bench_firmware_step.py [SCENARIO] [--repeat N]

First the emulated robot (``device_models.world_fused.FusedWorld``) runs the scenario's first offset
with the reference firmware in closed loop — calibration, a mapping lap, a fast lap,
as the runner does — and every ``SensorFrame`` is copied. Then the firmware alone is
timed on a replay of those frames (its commands now differ from the recorded world,
which does not matter for timing: the frames, and so the paths through the step, are
those of a real run, line losses and crossings included).

Two figures per lap (µs per step, best and median of N repeats; the machine may be
shared):

* ``replay alone``: the steps back to back — the firmware's own cost, caches warm;
* ``between world steps``: the world is replayed with the recorded commands (so it
  goes through the same states) and one firmware step, fed the recorded frame, is
  timed between two world steps, as in ``bench_realtime.py``'s closed-loop
  breakdown. The world's step evicts the firmware's bytecode and objects from the
  L1 caches, which makes the step about twice as slow as the warm replay: this is
  the figure that counts against the 20 µs budget.

``ReferenceFirmware`` (the readable one-equation-per-function specification the step
is tested against) is timed the same way for comparison, with the machine reference
loop of ``bench_world_step.py`` so that figures from different moments compare.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from device_models.frames import ActuatorFrame, SensorFrame  # noqa: E402
from device_models.world_fused import FusedWorld  # noqa: E402
from firmware_ref.config import FirmwareConfig  # noqa: E402
from firmware_ref.firmware import ReferenceFirmware  # noqa: E402
from firmware_ref.firmware_fused import FusedFirmware  # noqa: E402
from hil.model_params import world_params  # noqa: E402
from hil.runner import robot_start_pose  # noqa: E402
from hil.scenario_loader import load_scenario  # noqa: E402

CALIBRATION_STEPS = 200
LAPS = ("mapping", "fast")


class Recording:
    """The frames and commands of one closed-loop run, per phase."""

    def __init__(self, loaded, seed: int = 1) -> None:
        sc, track = loaded.scenario, loaded.track
        self.loaded, self.seed = loaded, seed
        self.offset_mm = sc.robot.offsets_mm[0]
        self.config = FirmwareConfig.from_scenario(sc, self.offset_mm)
        self.start = robot_start_pose(track, self.offset_mm / 1e3)
        self.frames: dict[str, list[SensorFrame]] = {}
        self.commands: dict[str, list[tuple[int, int, bool]]] = {}
        fw = FusedFirmware(self.config)
        world = self.world()
        max_steps = int(sc.run.time_limit_s * sc.run.control_rate_hz)
        limit = sc.run.off_line_limit_mm / 1e3
        for phase, steps in (("calibrate", CALIBRATION_STEPS), *((lap, max_steps) for lap in LAPS)):
            self._begin(world, phase)
            fw.set_mode(phase)
            frames, commands = self.frames.setdefault(phase, []), self.commands.setdefault(phase, [])
            for _ in range(steps):
                frame = world.sense()
                cmd = fw.step(frame)
                frames.append(frame.copy())
                commands.append((cmd.duty_left, cmd.duty_right, cmd.brake))
                world.actuate(cmd)
                if phase != "calibrate" and (fw.telemetry.stop_reason or abs(world.truth.bar_lateral_m) > limit
                                             or fw.telemetry.s_m > 1.3 * track.length_m):
                    break
            fw.set_mode("idle")

    def world(self) -> FusedWorld:
        sc = self.loaded.scenario
        return FusedWorld(world_params(sc), self.loaded.track, self.offset_mm / 1000.0,
                          np.random.default_rng(self.seed))

    def _begin(self, world: FusedWorld, phase: str) -> None:
        world.reset(*self.start)
        world.surface_override = "background" if phase == "calibrate" else None

    def replay_world(self, world: FusedWorld, phase: str):
        """Drive ``world`` through ``phase`` with the recorded commands; yields once per step
        (between ``actuate`` and the next ``sense``)."""
        self._begin(world, phase)
        cmd = ActuatorFrame()
        for cmd.duty_left, cmd.duty_right, cmd.brake in self.commands[phase]:
            world.sense()
            world.actuate(cmd)
            yield


def prepared(cls, rec: Recording, lap: str):
    """A firmware calibrated on the recorded frames (and, for the fast lap, with the recorded map)."""
    fw = cls(rec.config)
    fw.set_mode("calibrate")
    for frame in rec.frames["calibrate"]:
        fw.step(frame)
    if lap == "fast":
        fw.set_mode("mapping")
        for frame in rec.frames["mapping"]:
            fw.step(frame)
    return fw


def time_alone(cls, rec: Recording, lap: str, repeat: int) -> list[float]:
    """µs/step of the lap's frames back to back, each repeat from a fresh ``set_mode``."""
    fw = prepared(cls, rec, lap)
    frames = rec.frames[lap if lap != "idle" else "mapping"]
    clock, out = time.perf_counter, []
    for _ in range(repeat):
        fw.set_mode(lap)
        step = fw.step
        t0 = clock()
        for frame in frames:
            step(frame)
        out.append((clock() - t0) / len(frames) * 1e6)
    return out


def time_between_world_steps(cls, rec: Recording, repeat: int) -> dict[str, list[float]]:
    """µs/step of each lap, one firmware step timed between two steps of the replayed world."""
    clock, out = time.perf_counter, {lap: [] for lap in LAPS}
    for _ in range(repeat):
        world = rec.world()
        for _ in rec.replay_world(world, "calibrate"):
            pass
        fw = cls(rec.config)
        fw.set_mode("calibrate")
        for frame in rec.frames["calibrate"]:
            fw.step(frame)
        for lap in LAPS:
            fw.set_mode(lap)
            step, frames, total = fw.step, rec.frames[lap], 0.0
            for frame, _ in zip(frames, rec.replay_world(world, lap)):
                t0 = clock()
                step(frame)
                total += clock() - t0
            out[lap].append(total / len(frames) * 1e6)
    return out


def reference(repeat: int = 7) -> float:
    """µs for 100 float multiply-adds in a Python loop: how fast this machine is right now."""
    def loop() -> None:
        y = 1.5
        for _ in range(100):
            y = y * 1.0000001 + 0.1

    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(1000):
            loop()
        best = min(best, (time.perf_counter() - t0) / 1000)
    return best * 1e6


def fmt(values: list[float]) -> str:
    return f"{min(values):6.2f} / {statistics.median(values):6.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios" / "default.yaml"))
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    loaded = load_scenario(args.scenario)
    ref_before = reference()
    rec = Recording(loaded)
    sizes = ", ".join(f"{len(rec.frames[p])} {p}" for p in ("calibrate", *LAPS))
    print(f"{loaded.scenario.name}, l = {rec.offset_mm:g} mm: frames recorded in closed loop ({sizes}); "
          f"µs per step, best / median of {args.repeat}")
    for cls in (FusedFirmware, ReferenceFirmware):
        alone = {lap: time_alone(cls, rec, lap, args.repeat) for lap in (*LAPS, "idle")}
        between = time_between_world_steps(cls, rec, args.repeat)
        print(f"  {cls.__name__}")
        print(f"    replay alone          : mapping {fmt(alone['mapping'])}   fast {fmt(alone['fast'])}   "
              f"idle {fmt(alone['idle'])}")
        print(f"    between world steps   : mapping {fmt(between['mapping'])}   fast {fmt(between['fast'])}")
    print(f"  machine reference       : {min(ref_before, reference()):6.2f} µs per 100 Python float multiply-adds")


if __name__ == "__main__":
    main()
