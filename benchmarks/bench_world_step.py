"""Cost of one World step (``sense()`` + ``actuate()``) for the default robot; prints µs per step.

    python benchmarks/bench_world_step.py [SCENARIO]

Two figures, each the best of several repeats (the machine is shared):

- ``straight``: constant PWM along the default track's first straight (the robot is put
  back at the start every 1.5 m so the bar stays on the line), the loop as the runner
  calls it;
- ``lap``: a whole lap of the default track, steered by a proportional law on the
  true bar lateral (its cost is timed apart and subtracted), so every piece of the
  track (arcs, right angles, S-bends) is in the average.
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


def make_world(path: Path) -> World:
    loaded = load_scenario(path)
    offset = loaded.scenario.robot.offsets_mm[0]
    return World(loaded.scenario, loaded.track, offset, np.random.default_rng(1))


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
            if truth.x > start[0] + 1.5:
                w.reset(*start)
        best = min(best, (time.perf_counter() - t0) / STEPS)
    return best * 1e6


def lap(w: World) -> tuple[float, float]:
    """µs per step over one steered lap (steering cost subtracted), and the lap's length covered."""
    start = w.truth.x, w.truth.y, w.truth.theta
    cmd = ActuatorFrame()
    best = float("inf")
    for _ in range(3):
        w.reset(*start)
        steps, t_world, s_max = 0, 0.0, 0.0
        truth, clock = w.truth, time.perf_counter
        while steps < 40000:
            t0 = clock()
            w.sense()
            t1 = clock()
            if truth.bar_lateral_m == truth.bar_lateral_m and abs(truth.bar_lateral_m) < 1.0:
                u = int(60000.0 * truth.bar_lateral_m)  # steer towards the line (truth-based)
                cmd.duty_left, cmd.duty_right = 2000 + u, 2000 - u
            t2 = clock()
            w.actuate(cmd)
            t3 = clock()
            t_world += (t1 - t0) + (t3 - t2)
            steps += 1
            s_max = max(s_max, truth.s_m if truth.s_m == truth.s_m else 0.0)
        overhead = _timer_overhead(clock)
        best = min(best, t_world / steps - 2 * overhead)
    return best * 1e6, s_max


def _timer_overhead(clock) -> float:
    t0 = clock()
    for _ in range(10000):
        clock()
    return (clock() - t0) / 10000


def main() -> int:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "scenarios" / "default.yaml"
    w = make_world(path)
    print(f"world step, {path.name}: {w.bar.n} sensors, {w.substeps} substep(s) per {w.dt * 1e3:g} ms period")
    print(f"  straight, constant PWM : {straight(w):6.2f} µs/step (best of {REPEATS} × {STEPS})")
    us, s = lap(w)
    print(f"  steered lap ({s:5.2f} m)  : {us:6.2f} µs/step (world calls only)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
