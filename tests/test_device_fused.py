"""The fused World against the World composed from its component models: bit-identical frames and truth."""

import math
from pathlib import Path

import numpy as np
import pytest

from device_models.frames import ActuatorFrame
from device_models.world import World
from device_models.world_fused import FusedWorld
from hil.model_params import world_params
from hil.scenario import Scenario, TrackSpec
from hil.scenario_loader import load_scenario
from hil.track_build import build_track

HERE = Path(__file__).parent
ROOT = HERE.parent
TRUTH = ("t_s", "x", "y", "theta", "v", "omega", "slip_lateral", "sliding", "wheel_angle_left", "wheel_angle_right",
         "motor_angle_left", "motor_angle_right", "slip_left", "slip_right", "current_left_a", "current_right_a",
         "vbat_v", "sensor_lateral_m", "sensor_s_m", "bar_lateral_m", "s_m")


def state(w) -> tuple:
    f, t = w.frame, w.truth
    frame = (f.t_us, list(f.adc), f.enc_left, f.enc_right, list(f.gyro), list(f.accel), list(f.mag), f.vbat_adc)
    return frame, tuple(getattr(t, name) if not isinstance(getattr(t, name), list) else list(getattr(t, name))
                        for name in TRUTH)


def same(a, b) -> bool:
    """Equal, with nan equal to nan (a sensor beyond the cursor's reach)."""
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


def commands(rng: np.random.Generator, steps: int):
    """A steering law on the true bar lateral plus every kind of command: reversals, brake, coast, saturation."""
    for k in range(steps):
        phase = (k // 400) % 6
        if phase == 3:
            yield lambda lat: ActuatorFrame(-3000, -2500, False)  # reversal: the gear play is swept
        elif phase == 4:
            yield lambda lat, k=k: ActuatorFrame(0, 0, bool(k % 2))  # brake and coast
        else:
            kick = int(rng.integers(-2500, 2500)) if phase == 5 else 0
            yield lambda lat, kick=kick, phase=phase: ActuatorFrame(
                2500 + kick + (int(40000 * lat) if abs(lat) < 1 else 0),
                2500 - kick - (int(40000 * lat) if abs(lat) < 1 else 0) + (20000 if phase == 2 else 0), False)


def run_both(scenario, track, steps=2400, seed=3, offset_mm=125.0):
    fused = FusedWorld(world_params(scenario), track, offset_mm / 1000.0, np.random.default_rng(seed))
    composed = World(world_params(scenario), track, offset_mm / 1000.0, np.random.default_rng(seed))
    assert same(state(fused), state(composed))
    rng = np.random.default_rng(seed)
    for k, make in enumerate(commands(rng, steps)):
        if k == 300:
            for w in (fused, composed):
                w.surface_override = "background"
        if k == 500:
            for w in (fused, composed):
                w.surface_override = None
        if k == 1700:  # carried back near the start, the clock and counters run on
            x, y, th = track.start_pose()
            for w in (fused, composed):
                w.reset(x - 0.125 * math.cos(th), y - 0.125 * math.sin(th) + 0.004, th + 0.05)
        fused.sense(), composed.sense()
        assert same(state(fused), state(composed)), f"sense() differs at step {k}"
        cmd = make(fused.truth.bar_lateral_m)
        fused.actuate(cmd)
        composed.actuate(cmd)
        assert same(state(fused), state(composed)), f"actuate() differs at step {k}"
    return fused


def test_default_course_bit_identical():
    loaded = load_scenario(ROOT / "scenarios" / "default.yaml")
    w = run_both(loaded.scenario, loaded.track, steps=6000)
    assert w.truth.t_s == pytest.approx(6.0)


@pytest.mark.parametrize("sections", [
    {"plant": {"battery": {"voltage_v": 7.4, "internal_resistance_ohm": 0.4}}},  # battery sag
    {"plant": {"tyre": {"mu_longitudinal": 0.2, "mu_lateral": 0.3}}},           # wheel spin, sliding
    {"faults": {"encoder_max_count_rate_hz": 2.0e5, "dead_sensor": 4}},         # aliasing, stuck sensor
    {"plant": {"motor": {"backlash_deg": 0.0}}},                                 # no play
    {"plant": {"true_wheel_diameter_mm": (60.0, 61.0), "true_wheel_base_mm": 152.0}},  # odometry errors
    {"run": {"control_rate_hz": 200.0}, "plant": {"motor": {"rotor_inertia_kgm2": 1e-9}}},  # substeps
])
def test_plant_variants_bit_identical(sections):
    segments = [{"straight": {"length_mm": 600}}, {"arc": {"radius_mm": 150, "angle_deg": 270}},
                {"straight": {"length_mm": 600}}, {"corner": "right"}, {"straight": {"length_mm": 500}}]
    track = TrackSpec(segments=segments, line_color="white", background_color="black")
    scenario = Scenario(name="t", track=track, **sections)
    run_both(scenario, build_track(scenario.track, HERE), steps=2400)


def test_substeps_are_exercised():
    scenario = Scenario(name="t", track=TrackSpec(segments=[{"straight": {"length_mm": 500}}]),
                        run={"control_rate_hz": 200.0}, plant={"motor": {"rotor_inertia_kgm2": 1e-9}})
    world = FusedWorld(world_params(scenario), build_track(scenario.track, HERE), 0.125, np.random.default_rng(0))
    assert world.substeps > 1
