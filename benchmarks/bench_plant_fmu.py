"""Cost of the plant FMU beside the Python plant; prints µs per step and whole-loop steps per second.

    python benchmarks/bench_plant_fmu.py [--fmu PATH] [SCENARIO]

Builds the reference FMU (``hil fmu build``) into a temporary folder unless ``--fmu`` names one.
Each figure is the best of several repeats (the machine may be shared):

- ``plant step``: one control period of the plant alone at constant PWM on the start straight
  (``ComponentPlant.step``, the Python plant as component calls, and ``FmuPlant.step``:
  set the inputs, ``fmi2DoStep``, read the outputs);
- ``world step``: ``sense()`` and ``actuate()`` of the World a run uses: the ``FusedWorld`` for
  the Python plant, ``World`` around the ``FmuPlant`` for the FMU;
- ``whole loop``: ``runner.execute`` of the scenario (calibration and laps, reference firmware,
  trace recording), steps per second of wall time and the real-time factor.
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

from device_models.fmu_plant import FmuPlant  # noqa: E402
from device_models.frames import ActuatorFrame  # noqa: E402
from device_models.plant import ComponentPlant  # noqa: E402
from device_models.world import World  # noqa: E402
from device_models.world_fused import FusedWorld  # noqa: E402
from hil.commands.fmu import build_fmu  # noqa: E402
from hil.model_params import fmu_params, world_params  # noqa: E402
from hil.plant import with_plant  # noqa: E402
from hil.runner import execute, expand_runs  # noqa: E402
from hil.scenario import FmuSpec  # noqa: E402
from hil.scenario_loader import load_scenario  # noqa: E402

REPEATS = 7
STEPS = 4000
DUTY = 1500


def plant_step(plant, start) -> float:
    """µs per ``plant.step`` at constant duty, put back at the start every 0.8 m."""
    best = float("inf")
    for _ in range(REPEATS):
        plant.place(*start)
        step, st = plant.step, plant.state
        t0 = time.perf_counter()
        for _ in range(STEPS):
            step(DUTY, DUTY, False)
            if st.x > start[0] + 0.8:
                plant.place(*start)
        best = min(best, (time.perf_counter() - t0) / STEPS)
    return best * 1e6


def world_step(w) -> tuple[float, float]:
    """µs per (sense, actuate) at constant PWM on the start straight."""
    start = w.truth.x, w.truth.y, w.truth.theta
    cmd = ActuatorFrame(DUTY, DUTY)
    best = (float("inf"), float("inf"))
    for _ in range(REPEATS):
        w.reset(*start)
        sense, actuate, truth, clock = w.sense, w.actuate, w.truth, time.perf_counter
        t_sense = t_act = 0.0
        for _ in range(STEPS):
            t0 = clock()
            sense()
            t1 = clock()
            actuate(cmd)
            t_act += clock() - t1
            t_sense += t1 - t0
            if truth.x > start[0] + 0.8:
                w.reset(*start)
        best = min(best, (t_sense / STEPS * 1e6, t_act / STEPS * 1e6), key=sum)
    return best


def whole_loop(loaded) -> tuple[float, float]:
    """(steps per second, real-time factor) of ``execute`` on the scenario's first plan, best of 3."""
    plan = expand_runs(loaded)[0]
    best = 0.0
    for _ in range(3):
        outcome = execute(plan)
        best = max(best, len(outcome.trace) / outcome.wall_time_s)
    return best, best / loaded.scenario.run.control_rate_hz


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", type=Path, default=ROOT / "scenarios" / "default.yaml")
    parser.add_argument("--fmu", type=Path, help="a built reference FMU (default: build one now)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        fmu = args.fmu or build_fmu(Path(tmp) / "lf_plant.fmu")
        loaded = load_scenario(args.scenario)
        scenario, track = loaded.scenario, loaded.track
        offset = scenario.robot.offsets_mm[0]
        params = world_params(scenario)
        dt = params.dt_s

        def fmu_plant() -> FmuPlant:
            return FmuPlant(fmu_params(scenario.plant.fmu or FmuSpec(path=str(fmu)), scenario.plant, scenario.robot,
                                       str(fmu), fmu.name), dt)

        python_world = FusedWorld(params, track, offset / 1000.0, np.random.default_rng(1))
        fmu_world = World(params, track, offset / 1000.0, np.random.default_rng(1), plant=fmu_plant())
        start = python_world.truth.x, python_world.truth.y, python_world.truth.theta
        print(f"plant FMU vs Python plant, {args.scenario.name} at l = {offset:g} mm, {dt * 1e3:g} ms period")
        python_plant = ComponentPlant(params.plant, dt)
        print(f"  plant step alone   : Python (components) {plant_step(python_plant, start):5.2f} µs"
              f"   FMU {plant_step(fmu_plant(), start):5.2f} µs")
        for name, w in (("Python, fused World", python_world), ("FMU, World       ", fmu_world)):
            s, a = world_step(w)
            print(f"  world step, {name}: {s + a:5.2f} µs (sense {s:.2f} + actuate {a:.2f})")
        for name, plant in (("Python", "python"), ("FMU   ", f"fmu:{fmu}")):
            steps, factor = whole_loop(with_plant(loaded, plant))
            print(f"  whole loop, {name}    : {steps:7.0f} steps/s ({factor:.1f}× real time, "
                  f"{1e6 / steps:.1f} µs per step)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
