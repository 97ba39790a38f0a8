"""The fused control loop (``firmware_fused.FusedFirmware``) against its readable
specification (``firmware.ReferenceFirmware``, one equation per function): the same
frames in, bit-identical commands, telemetry and maps out, in every mode and option.

The frames come from the emulated robot in closed loop (``device_models.world_fused.FusedWorld``
driven by the fused firmware), then are replayed into both firmwares with other
settings: in a replay the commands no longer match the recorded world, which does
not matter here — both firmwares see the same frames.
"""

from __future__ import annotations

import dataclasses
import math
import random
from pathlib import Path

import numpy as np
import pytest

from device_models.frames import SensorFrame
from device_models.world_fused import FusedWorld
from firmware_ref.config import FirmwareConfig
from firmware_ref.firmware import ReferenceFirmware
from firmware_ref.firmware_fused import FirmwareHalted, FusedFirmware
from firmware_ref.interface import Telemetry
from firmware_ref.line_position import live_normaliser, normaliser
from hil.model_params import world_params
from hil.runner import robot_start_pose
from hil.scenario_loader import load_scenario

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
OFF_LINE_M = 0.06


def assert_same_step(k: int, fused: FusedFirmware, spec: ReferenceFirmware, a, b) -> None:
    assert (a.duty_left, a.duty_right, a.brake) == (b.duty_left, b.duty_right, b.brake), f"step {k}: command"
    for name in Telemetry.__slots__:
        x, y = getattr(fused.telemetry, name), getattr(spec.telemetry, name)
        assert type(x) is type(y) and (x == y or (x != x and y != y)), f"step {k}: telemetry {name} {x!r} != {y!r}"


def assert_same_map(fused: FusedFirmware, spec: ReferenceFirmware) -> int:
    a, b = fused.export_map(), spec.export_map()
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and np.array_equal(x, y, equal_nan=True), f"map {f.name}"
        else:
            assert x == y or (x != x and y != y), f"map {f.name}: {x!r} != {y!r}"
    return len(a)


def lockstep(config: FirmwareConfig, frames: list[SensorFrame], plan) -> tuple[FusedFirmware, ReferenceFirmware]:
    """``plan``: (mode, number of frames) in order; both firmwares step every frame."""
    fused, spec = FusedFirmware(config), ReferenceFirmware(config)
    i = 0
    for mode, count in plan:
        fused.set_mode(mode)
        spec.set_mode(mode)
        assert_same_map(fused, spec)
        for frame in frames[i:i + count]:
            assert_same_step(i, fused, spec, fused.step(frame), spec.step(frame))
            i += 1
    assert_same_map(fused, spec)
    return fused, spec


def closed_loop(name: str, steps_per_lap: int, laps=("mapping", "fast")):
    """Both firmwares on the same World frames, the world driven by the fused one.
    Returns the recorded frames, the config, (mode, count, stop reason) per mode, the fused firmware."""
    loaded = load_scenario(SCENARIOS / name)
    sc, track = loaded.scenario, loaded.track
    offset = sc.robot.offsets_mm[0]
    config = FirmwareConfig.from_scenario(sc, offset)
    world = FusedWorld(world_params(sc), track, offset / 1000.0, np.random.default_rng(1))
    start = robot_start_pose(track, offset / 1e3)
    fused, spec = FusedFirmware(config), ReferenceFirmware(config)
    frames, plan, k = [], [], 0
    for mode, cap in (("calibrate", 200), *((lap, steps_per_lap) for lap in laps), ("idle", 3)):
        world.reset(*start)
        world.surface_override = "background" if mode == "calibrate" else None
        fused.set_mode(mode)
        spec.set_mode(mode)
        n = 0
        while n < cap:
            frame = world.sense()
            frames.append(frame.copy())
            a, b = fused.step(frame), spec.step(frame)
            assert_same_step(k, fused, spec, a, b)
            world.actuate(a)
            k += 1
            n += 1
            if mode in ("mapping", "fast") and (fused.telemetry.stop_reason
                                                or abs(world.truth.bar_lateral_m) > OFF_LINE_M
                                                or fused.telemetry.s_m > (1.02 if mode == "mapping" else 1.3)
                                                * track.length_m):
                break
        plan.append((mode, n, fused.telemetry.stop_reason))
        assert_same_map(fused, spec)
    return frames, config, plan, fused


@pytest.fixture(scope="module")
def default_run():
    return closed_loop("default.yaml", 40_000)


def test_closed_loop_default_track_mapping_and_fast_lap(default_run):
    frames, config, plan, fused = default_run
    modes = {mode: (n, stop) for mode, n, stop in plan}
    assert modes["mapping"][0] > 5000 and modes["fast"][0] > 2000
    assert modes["fast"][1] == "map_end"                       # stopped past the map's end
    assert len(fused.export_map()) > 500 and len(fused.export_map().profile_v) > 0


@pytest.mark.parametrize("changes", [
    {"odometry": "midpoint"},
    {"gyro_heading": True},
    {"offset_scheduling": False, "line_ki": 2.0, "line_i_limit_mps": 0.05},
    {"map_budget_bytes": 49 * 301},                  # thinned twice in the mapping lap
    {"profile": "per_corner", "corner_accel_mps2": 2.0},
    {"speed_window": 5},
    {"lost_stop_s": 0.02},
    {"max_line_sensors": 3, "line_threshold": 0.7},
    {"line_vertex_at": "darkest", "curvature_feedforward": False, "resync_gain": 0.0},   # the thesis forms
    {"turn_rate_fraction": 0.4, "resync_gain": 1.0, "resync_max_step_m": 0.05, "resync_min_curvature": 0.5},
], ids=lambda d: ",".join(d))
def test_replay_with_other_settings(default_run, changes):
    frames, config, plan, _ = default_run
    config = dataclasses.replace(config, **changes)
    n_map = plan[1][1]
    fused, _ = lockstep(config, frames, [("calibrate", 200), ("mapping", n_map), ("fast", 3000)])
    assert fused.telemetry.mode == "fast"


def test_replay_mode_changes_and_stops(default_run):
    frames, config, _, _ = default_run
    config = dataclasses.replace(config, lost_stop_s=0.005)
    lockstep(config, frames, [("mapping", 300), ("calibrate", 100), ("idle", 20), ("calibrate", 200),
                                         ("fast", 50), ("mapping", 4000), ("fast", 2), ("fast", 3000),
                                         ("idle", 10), ("mapping", 2000)])
    stops = set()
    fused, spec = FusedFirmware(config), ReferenceFirmware(config)
    for mode, count in (("fast", 5), ("calibrate", 200), ("mapping", 6000)):
        fused.set_mode(mode)
        spec.set_mode(mode)
        for i, frame in enumerate(frames[200:200 + count]):
            assert_same_step(i, fused, spec, fused.step(frame), spec.step(frame))
        stops.add(fused.telemetry.stop_reason)
    assert {"no_map", "line_lost"} <= stops


def test_closed_loop_white_line():
    frames, config, plan, _ = closed_loop("robotrace/2020shorttrack.yaml", 5000, laps=("mapping",))
    assert config.line_color == "white" and plan[1][:2] == ("mapping", 5000)


def test_normaliser_is_the_comprehension_bit_for_bit():
    rng = random.Random(7)
    for n in (3, 10, 32):
        C = [rng.uniform(-2.0, 2.0) for _ in range(n)]
        G = [rng.choice((1.0, -1.0)) * rng.uniform(1e-5, 1e-2) for _ in range(n)]
        fast, live = normaliser(C, G), live_normaliser(C, G)
        padded = normaliser(C, G, 1.0)
        for _ in range(200):
            adc = [rng.randrange(4096) for _ in range(n)]
            expected = [c - g * u for c, g, u in zip(C, G, adc)]
            assert fast(adc) == expected and live(adc) == expected and padded(adc) == [1.0, *expected, 1.0]
        with pytest.raises(ValueError):
            fast([0] * (n + 1))
    assert normaliser([math.inf, 1.0], [1.0, 1.0])([1, 2]) == [math.inf, -1.0]    # not compilable: the live path


def test_a_step_that_raises_halts_the_firmware_until_reset():
    fw = FusedFirmware()
    bad = SensorFrame(9)                                          # a frame with the wrong sensor count
    with pytest.raises(ValueError):
        fw.step(bad)
    with pytest.raises(FirmwareHalted, match="reset"):
        fw.step(SensorFrame())
    fw.reset(fw.config)
    assert not fw.step(SensorFrame()).brake and fw.telemetry.mode == "idle"
