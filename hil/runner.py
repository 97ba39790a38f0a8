"""The lockstep runner: world → SensorFrame → target → ActuatorFrame → world.

The rig owns time: every control tick the world is sensed, the frame goes to the
target, the command comes back (optionally delayed by ``faults.actuation_latency_steps``)
and the plant integrates one control period. A run is calibration, then the
mapping lap and/or the fast lap, as ``run.mode`` says.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from device_models.errors import ModelError
from device_models.frames import ActuatorFrame
from device_models.track import Track
from firmware_ref.config import FirmwareConfig
from hil.course_progress import STOP_REASONS, CourseProgress
from hil.errors import HilError
from hil.evaluation import bar_half_width_m
from hil.plant import RigWorld, make_world
from hil.scenario_loader import LoadedScenario
from hil.targets import FirmwareIdentity, Target, make_target
from hil.targets.base import TargetError
from hil.trace import Trace, TraceRecorder

LAP_END_TOLERANCE_M = 0.005
PHASES = {"mapping": ("mapping",), "fast": ("fast",), "both": ("mapping", "fast")}
FIRMWARE_STOP_CHECK_STEPS = 50  # how often a lap looks for a firmware that stopped itself (no map, line lost)
REST_MPS = 1e-3  # slower than this the robot is at rest


@dataclass(frozen=True)
class RunPlan:
    """One run: a scenario at one offset and seed against one target."""

    loaded: LoadedScenario
    offset_mm: float
    seed: int
    target: str = "ref"

    @property
    def label(self) -> str:
        return f"{self.loaded.scenario.name}[l={self.offset_mm:g}mm,seed={self.seed},{self.target}]"


@dataclass
class LapResult:
    phase: str
    completed: bool
    stop_reason: str  # "lap_done", "off_line", "wrong_way", "course_order", "time_limit", "interrupted",
    # "target_error", "firmware:<why>"
    t_start_s: float
    t_end_s: float
    steps: int
    markers_passed: int = 0  # course markers passed in order (hil.course_progress)
    markers_total: int = 0
    detail: str = ""  # what the stop means, in words (wrong_way, course_order)

    @property
    def time_s(self) -> float:
        return self.t_end_s - self.t_start_s


@dataclass
class RunOutcome:
    plan: RunPlan
    track: Track
    identity: FirmwareIdentity
    trace: Trace
    laps: list[LapResult]
    start_pose: tuple[float, float, float]
    wall_time_s: float
    interrupted: bool = False
    target_error: str = ""              # why the target failed mid-run (link lost, board reset, …)
    link_events: list = field(default_factory=list)  # faults a wire link recovered from (``LinkEvent``)
    link_summary: dict = field(default_factory=dict)  # a wire link's counters and real-time statistics

    @property
    def completed(self) -> bool:
        return not self.interrupted and bool(self.laps) and all(lap.completed for lap in self.laps)

    def lap(self, phase: str) -> LapResult | None:
        return next((lap for lap in self.laps if lap.phase == phase), None)


def check_offsets(loaded: LoadedScenario, offsets_mm, option: str) -> None:
    """Offsets asked for beside the scenario's (a CLI option, a fixture argument) must be on the bar's rail."""
    lo, hi = loaded.scenario.robot.rail_mm
    bad = [off for off in offsets_mm if not lo <= off <= hi]
    if bad:
        listed = ", ".join(f"{off:g}" for off in bad)
        raise HilError(f"{option}: {listed} mm {'is' if len(bad) == 1 else 'are'} outside the bar's rail "
                       f"[{lo:g}, {hi:g}] mm")


def check_seed(seed: int, option: str) -> None:
    if seed < 0:
        raise HilError(f"{option}: {seed} is negative (seeds are integers ≥ 0)")


def expand_runs(loaded: LoadedScenario, target: str = "ref", offsets_mm=None, seeds=None) -> list[RunPlan]:
    """One plan per offset × seed (the scenario's lists unless overridden)."""
    scenario = loaded.scenario
    offsets = offsets_mm if offsets_mm is not None else scenario.robot.offsets_mm
    seed_list = seeds if seeds is not None else scenario.run.seed_list
    return [RunPlan(loaded, float(off), int(seed), target) for off in offsets for seed in seed_list]


class _LatencyLine:
    """Delays commands by a fixed number of steps (zero-order hold of the initial zero)."""

    def __init__(self, steps: int) -> None:
        self._queue = deque((0, 0, False) for _ in range(steps))
        self._out = ActuatorFrame()

    def __call__(self, cmd: ActuatorFrame) -> ActuatorFrame:
        self._queue.append((cmd.duty_left, cmd.duty_right, cmd.brake))
        out = self._out
        out.duty_left, out.duty_right, out.brake = self._queue.popleft()
        return out


def robot_start_pose(track: Track, offset_m: float) -> tuple[float, float, float]:
    """Wheel-axis pose that puts the sensor-bar centre on the track's first point."""
    x, y, theta = track.start_pose()
    return x - offset_m * math.cos(theta), y - offset_m * math.sin(theta), theta


def execute(plan: RunPlan, track: Track | None = None, target: Target | None = None) -> RunOutcome:
    """Run one plan to the end; Ctrl-C ends it early with ``interrupted`` set.

    A target that cannot be opened raises ``HilError``; one that fails mid-run
    (``TargetError``) ends the run as failed, with what was recorded until then.
    """
    scenario = plan.loaded.scenario
    track = track or plan.loaded.track
    rng = np.random.default_rng(plan.seed)
    if scenario.plant.kind == "fmu":
        from hil.extras import require

        require("fmpy", "fmu", "the FMU plant (plant.kind: fmu, --plant fmu)")
    world = make_world(plan.loaded, track, plan.offset_mm, rng)  # the Python plant, or an FMU
    target = target or make_target(plan.target)
    recorder = TraceRecorder()
    start = robot_start_pose(track, plan.offset_mm / 1000.0)
    laps: list[LapResult] = []
    wall0 = time.perf_counter()
    interrupted, target_error = False, ""
    maps = {}
    try:
        identity = target.open(FirmwareConfig.from_scenario(scenario, plan.offset_mm))
        phase, lap_start, course = "calibrate", world.truth.t_s, None
        try:
            _calibrate(world, target, recorder, start, scenario)
            for phase in PHASES[scenario.run.mode]:
                world.reset(*start)
                lap_start = world.truth.t_s
                course = _course(track, world, scenario, plan.offset_mm)
                lap = _drive_lap(phase, world, target, recorder, scenario, course)
                laps.append(lap)
                target.set_mode("idle")
                if not lap.completed:
                    break
            maps["firmware"] = target.export_map()
        except KeyboardInterrupt:
            interrupted = True
            laps.append(_cut_short(phase, "interrupted", lap_start, world, course, track))
        except ModelError as err:  # a device model that failed mid-run (a plant FMU's step)
            raise HilError(str(err)) from None
        except TargetError as err:
            target_error = str(err)
            if not laps or laps[-1].phase != phase:
                laps.append(_cut_short(phase, "target_error", lap_start, world, course, track))
    finally:
        target.close()
    wall = time.perf_counter() - wall0
    meta = {"offset_mm": plan.offset_mm, "seed": plan.seed, "control_rate_hz": scenario.run.control_rate_hz}
    trace = recorder.finish(maps, meta)
    return RunOutcome(plan, track, identity, trace, laps, start, wall, interrupted, target_error,
                      target.link_events(), target.link_summary())


def _course(track: Track, world: RigWorld, scenario, offset_mm: float) -> CourseProgress:
    """The judge of one lap: the bar is on a line within the off-line limit and under the bar."""
    lock = min(scenario.run.off_line_limit_mm / 1000.0, bar_half_width_m(scenario))
    lap_end = track.length_m - (0.0 if track.closed else LAP_END_TOLERANCE_M)
    return CourseProgress(track, world.truth, track.cursor(), lock_m=lock, offset_m=offset_mm / 1000.0,
                          dt_s=1.0 / scenario.run.control_rate_hz, lap_end_m=lap_end)


def _cut_short(phase: str, reason: str, lap_start: float, world: RigWorld, course: CourseProgress | None,
               track: Track) -> LapResult:
    """A lap (or the calibration) ended by Ctrl-C or a failed target, with the markers it had passed."""
    passed = course.markers_passed if course is not None and phase != "calibrate" else 0
    return LapResult(phase, False, reason, lap_start, world.truth.t_s, 0, passed, len(track.markers_s))


def _calibrate(world: RigWorld, target: Target, recorder: TraceRecorder, start, scenario) -> None:
    """Robot at rest over the bare background: λ of eq. 2.3 and the gyro bias."""
    world.reset(*start)
    world.surface_override = "background"
    target.set_mode("calibrate")
    steps = int(round(scenario.run.calibration_s * scenario.run.control_rate_hz))
    frame = world.sense()
    record = recorder.recorder("calibrate", world, frame, target)
    step, sense, actuate = target.step, world.sense, world.actuate
    for _ in range(steps):
        sense()
        cmd = step(frame)
        record(cmd, 0.0)
        actuate(cmd)
    world.surface_override = None


def _drive_lap(phase: str, world: RigWorld, target: Target, recorder: TraceRecorder, scenario,
               course: CourseProgress) -> LapResult:
    """Drive one lap in lockstep until the course judge ends it or a stop condition fires."""
    run = scenario.run
    rate = run.control_rate_hz
    max_steps = int(run.time_limit_s * rate)
    off_limit = run.off_line_limit_mm / 1000.0
    latency = scenario.faults.actuation_latency_steps
    delay = _LatencyLine(latency) if latency else None

    target.set_mode(phase)
    truth = world.truth
    frame = world.sense()
    record = recorder.recorder(phase, world, frame, target)
    step, sense, actuate, advance = target.step, world.sense, world.actuate, course.advance
    t0 = truth.t_s
    reason = "time_limit"
    n = 0
    for n in range(1, max_steps + 1):
        sense()
        cmd = step(frame)
        record(cmd, course.progress_m)
        actuate(delay(cmd) if delay else cmd)
        verdict = advance()
        if verdict:
            reason = STOP_REASONS[verdict]
            break
        lateral = truth.bar_lateral_m
        if not -off_limit <= lateral <= off_limit:
            reason = "off_line"
            break
        if not n % FIRMWARE_STOP_CHECK_STEPS and -REST_MPS < truth.v < REST_MPS and target.telemetry.stop_reason:
            reason = f"firmware:{target.telemetry.stop_reason}"  # it stopped itself and the robot is at rest
            break
    return LapResult(phase, reason == "lap_done", reason, t0, truth.t_s, n, course.markers_passed,
                     course.markers_total, course.detail)
