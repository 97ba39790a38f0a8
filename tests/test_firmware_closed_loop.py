"""FusedFirmware driving the emulated robot (device_models.world_fused.FusedWorld) in closed loop.

The loop is driven here directly (calibration, then laps), as the runner does, so
the firmware is judged on its own: it must finish the lap with the bar centre
within the runner's off-line limit everywhere. The scenarios' line and wheel gains
are replaced by the tuned defaults of ``FirmwareSpec`` (the reference firmware's
gains, docs/firmware.md); everything else is the shipped scenario.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from device_models.world_fused import FusedWorld
from firmware_ref.config import FirmwareConfig
from firmware_ref.firmware_fused import FusedFirmware
from hil.model_params import world_params
from hil.scenario import FirmwareSpec
from hil.scenario_loader import load_scenario

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
GAINS = ("line_kp", "line_ki", "line_kd", "wheel_kp", "wheel_ki")
JUMP_M = 0.1     # a larger step of the nearest-point arc length is a crossing, not motion


def setup(name: str, offset_mm: float | None = None, **firmware):
    loaded = load_scenario(SCENARIOS / name)
    sc = loaded.scenario
    tuned = {k: getattr(FirmwareSpec(), k) for k in GAINS}
    sc = sc.model_copy(update={"firmware": sc.firmware.model_copy(update={**tuned, **firmware})})
    offset = sc.robot.offsets_mm[0] if offset_mm is None else offset_mm
    track = loaded.track
    world = FusedWorld(world_params(sc), track, offset / 1000.0, np.random.default_rng(1))
    fw = FusedFirmware(FirmwareConfig.from_scenario(sc, offset))
    x, y, th = track.start_pose()
    start = (x - offset / 1e3 * math.cos(th), y - offset / 1e3 * math.sin(th), th)
    world.reset(*start)
    world.surface_override = "background"
    fw.set_mode("calibrate")
    for _ in range(round(sc.run.calibration_s * sc.run.control_rate_hz)):
        world.sense()
        world.actuate(fw.step(world.frame))
    world.surface_override = None
    return sc, track, world, fw, start


def lap(sc, track, world, fw, start, mode: str) -> dict:
    """One lap from the start at rest; returns whether it finished and the bar-centre deviations."""
    world.reset(*start)
    fw.set_mode(mode)
    truth, step, sense, actuate = world.truth, fw.step, world.sense, world.actuate
    limit = sc.run.off_line_limit_mm / 1e3
    s_prev, progress, lateral, at = truth.s_m, 0.0, [], []
    for n in range(1, round(sc.run.time_limit_s * sc.run.control_rate_hz)):
        actuate(step(sense()))
        ds, s_prev = truth.s_m - s_prev, truth.s_m
        if track.closed and ds < -0.5 * track.length_m:
            ds += track.length_m
        if abs(ds) < JUMP_M:
            progress += ds
        lateral.append(truth.bar_lateral_m)
        at.append(progress)
        if abs(truth.bar_lateral_m) > limit:
            break
        if progress >= track.length_m - 0.005 or (
                not track.closed and progress > 0.5 * track.length_m and truth.s_m >= track.length_m - 0.005):
            fw.set_mode("idle")
            return {"done": True, "t": n / sc.run.control_rate_hz, "lateral": np.array(lateral), "s": np.array(at)}
    return {"done": False, "progress": progress, "lateral": np.array(lateral), "s": np.array(at)}


def test_default_track_mapping_and_fast_lap():
    # max_accel 2.5 m/s²: the drive itself reaches ~3 m/s² (current limit), 4.0 is not reachable
    sc, track, world, fw, start = setup("default.yaml", max_accel_mps2=2.5)
    mapping = lap(sc, track, world, fw, start, "mapping")
    assert mapping["done"], f"mapping lap stopped at {mapping['progress']:.2f} m"
    assert np.max(np.abs(mapping["lateral"])) < 0.050
    dump = fw.export_map()
    assert dump.line_s[-1] == pytest.approx(track.length_m, rel=0.03)
    assert np.hypot(dump.line_x[-1] - dump.line_x[0], dump.line_y[-1] - dump.line_y[0]) < 0.15   # the loop closes
    fast = lap(sc, track, world, fw, start, "fast")
    assert fast["done"], f"fast lap stopped at {fast['progress']:.2f} m"
    assert fast["t"] < 0.8 * mapping["t"]
    assert np.max(np.abs(fast["lateral"])) < sc.run.off_line_limit_mm / 1e3


def test_robotrace_course_white_line_mapping_lap():
    sc, track, world, fw, start = setup("robotrace/2020shorttrack.yaml")
    assert fw.config.line_color == "white"
    result = lap(sc, track, world, fw, start, "mapping")
    assert result["done"], f"mapping lap stopped at {result['progress']:.2f} m"
    assert np.max(np.abs(result["lateral"])) < 0.050


def corner_overshoot(result: dict, corner_s: float, window: float = 0.6, dead_band: float = 0.002):
    """After a right angle: sign changes outside the dead band and the largest swing opposite to the first."""
    sel = (result["s"] >= corner_s) & (result["s"] <= corner_s + window)
    x = result["lateral"][sel]
    signs = np.sign(x[np.abs(x) > dead_band])
    changes = int(np.count_nonzero(signs[1:] != signs[:-1]))
    opposite = np.sign(x) == -signs[0]
    return changes, float(np.max(np.abs(x[opposite]), initial=0.0))


def test_thesis_5_1_offset_scheduling_removes_the_oscillation_after_right_angles():
    """Gains tuned at 200 mm, run at 50 mm through four right angles: the plain PID (2.16)
    swings across the line after them, the scheduled one (2.20) settles without (the
    limits of the thesis scenarios: ≤ 1 sign change, overshoot < 15 mm)."""
    worst = {}
    for scheduled in (False, True):
        sc, track, world, fw, start = setup("thesis/right-angle-unscheduled.yaml", offset_scheduling=scheduled)
        result = lap(sc, track, world, fw, start, "mapping")
        reached = [c for c in track.corners_s if c + 0.6 <= result["s"][-1]]
        stats = [corner_overshoot(result, float(c)) for c in reached]
        worst[scheduled] = (result["done"], len(reached), max(c for c, _ in stats), max(o for _, o in stats))
    done, corners, changes, overshoot = worst[True]
    assert done and corners == 4 and changes <= 1 and overshoot < 0.015
    _, _, changes, overshoot = worst[False]
    assert changes > 1 or overshoot > 0.015
