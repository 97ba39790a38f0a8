"""Cost of one World step (``sense()`` + ``actuate()``) for the default robot; prints µs per step.

    python benchmarks/bench_world_step.py [SCENARIO]

Two figures, each the best of several repeats (the machine may be shared; a reference
loop is timed too, so figures from different moments can be compared):

- ``straight``: constant PWM along the default track's first straight (the robot is put
  back at the start every 0.8 m so the bar stays on the line), the loop as the runner
  calls it;
- ``lap``: one lap of the track, steered by a PD law on the true bar lateral (a stand-in
  for the firmware), recorded, then replayed open loop on a fresh World of the same
  seed (the same lap, without the steering in the timing), so every kind of piece
  (arcs, right angles, S-bends) is in the average.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from device_models.frames import ActuatorFrame  # noqa: E402
from device_models.world import World  # noqa: E402
from hil.scenario_loader import load_scenario  # noqa: E402

REPEATS = 7
STEPS = 4000


def straight(w: World) -> float:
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


def steer_lap(w: World, length_m: float) -> list[ActuatorFrame]:
    """Commands of one lap steered by a PD law on the true bar lateral (a stand-in for the firmware)."""
    cmds, prev, covered, s_last = [], 0.0, 0.0, w.truth.s_m
    truth = w.truth
    while len(cmds) < 40000 and covered < 0.98 * length_m:
        w.sense()
        lat = truth.bar_lateral_m
        u = int(40000.0 * lat + 8000.0 * (lat - prev) / w.dt) if abs(lat) < 1.0 else 0
        prev = lat
        cmd = ActuatorFrame(800 + u, 800 - u)
        w.actuate(cmd)
        cmds.append(cmd)
        ds = truth.s_m - s_last
        if ds == ds:  # not nan: the bar is within reach of the line
            covered += ds if ds > -0.5 * length_m else ds + length_m  # across the start of a loop
            s_last = truth.s_m
    return cmds


def lap(make: callable, length_m: float) -> tuple[float, float]:
    """µs per step replaying one steered lap open loop (same seed, same commands: the same lap)."""
    cmds = steer_lap(make(), length_m)
    best = float("inf")
    for _ in range(3):
        w = make()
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

    def make() -> World:
        return World(loaded.scenario, loaded.track, offset, np.random.default_rng(1))

    w = make()
    print(f"world step, {path.name} at l = {offset:g} mm: {w.bar.n} sensors, "
          f"{w.substeps} substep(s) per {w.dt * 1e3:g} ms period")
    print(f"  straight, constant PWM : {straight(w):6.2f} µs/step (best of {REPEATS} × {STEPS})")
    us, s_end = lap(make, loaded.track.length_m)
    print(f"  one steered lap        : {us:6.2f} µs/step (replayed open loop, ends at s = {s_end:.2f} m)")
    print(f"  machine reference      : {reference():6.2f} µs per 100 Python float multiply-adds")
    return 0


if __name__ == "__main__":
    sys.exit(main())
