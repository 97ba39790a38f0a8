"""Chassis, tyres and gear backlash under prescribed wheel-shaft torques (no motors, no track)."""

import math

import pytest

from device_models.chassis import Chassis, G
from device_models.motor import MotorConstants
from hil.model_params import motor_params, plant_params
from hil.scenario import PlantSpec, RobotSpec, TyreSpec

DT = 1e-3
ROBOT = RobotSpec()


def make(**plant) -> Chassis:
    spec = PlantSpec(**plant)
    return Chassis(plant_params(spec, ROBOT), MotorConstants(motor_params(spec.motor)))


def run(ch: Chassis, tau_l: float, tau_r: float, steps: int) -> None:
    for _ in range(steps):
        ch.step(tau_l, tau_r, DT)


def test_straight_acceleration_matches_newton():
    ch = make()
    run(ch, 0.01, 0.01, 200)  # play taken up, rolling
    v0 = ch.v
    run(ch, 0.01, 0.01, 100)
    r = ROBOT.wheel_diameter_mm / 2000
    spec = PlantSpec()
    rim = (spec.motor.rotor_inertia_kgm2 * 100 + spec.wheel_inertia_kgm2) / r**2
    force = 2 * (0.01 - MotorConstants(motor_params(spec.motor)).friction_nm) / r
    assert (ch.v - v0) / 0.1 == pytest.approx(force / (spec.mass_kg + 2 * rim), rel=1e-6)
    assert ch.y == 0.0 and ch.theta == 0.0 and not ch.sliding


def test_opposite_torques_spin_in_place():
    ch = make()
    run(ch, -0.01, 0.01, 1000)
    assert ch.x == pytest.approx(0.0, abs=1e-12) and ch.y == pytest.approx(0.0, abs=1e-12)
    assert ch.v == pytest.approx(0.0, abs=1e-12)
    assert ch.theta > 1.0 and ch.omega > 0.0


def test_backlash_dead_band_from_rest():
    """From rest the motor turns through half the play before the wheel moves at all."""
    ch = make()
    half = math.radians(PlantSpec().motor.backlash_deg) / 2
    moved = []
    while not ch.left.engaged:
        ch.step(-0.003, -0.003, DT)
        moved.append((ch.left.angle_motor, ch.left.angle_wheel))
    assert len(moved) > 3
    assert all(w == 0.0 for _, w in moved[:-1])  # the wheel stays put while the motor runs
    assert moved[-2][0] == pytest.approx(-half, rel=0.3)
    assert ch.left.gap == pytest.approx(-half)


def test_backlash_dead_band_on_reversal():
    """Reversing the torque: the encoder (motor) side sweeps the whole play while the
    rolling wheel does not feel the reversal; then the wheel decelerates."""
    ch = make()
    run(ch, 0.01, 0.01, 300)
    play = math.radians(PlantSpec().motor.backlash_deg)
    assert ch.left.gap == pytest.approx(play / 2)
    wheel_speed = ch.left.omega_wheel
    rel0 = ch.left.angle_motor - ch.left.angle_wheel
    steps = 0
    while ch.left.engaged >= 0:
        ch.step(-0.01, -0.01, DT)
        steps += 1
        if ch.left.engaged == 0:
            assert ch.left.omega_wheel == pytest.approx(wheel_speed, rel=1e-3)  # coasting, undriven
        assert steps < 100
    assert steps > 3
    assert ch.left.angle_motor - ch.left.angle_wheel - rel0 == pytest.approx(-play)
    run(ch, -0.01, -0.01, 20)
    assert ch.left.omega_wheel < 0.95 * wheel_speed


def test_turn_beyond_lateral_friction_slides_outward():
    ch = make()
    run(ch, 0.015, 0.015, 800)
    v = ch.v
    assert v > 2.0
    mu_g = PlantSpec().tyre.mu_lateral * G
    radii, cmd_radii = [], []
    x0, y0 = ch.x, ch.y
    for _ in range(200):  # left turn: right wheel pushes, left one brakes
        vx = ch.v * math.cos(ch.theta) - ch.v_lat * math.sin(ch.theta)
        vy = ch.v * math.sin(ch.theta) + ch.v_lat * math.cos(ch.theta)
        ch.step(-0.012, 0.015, DT)
        ax = (ch.v * math.cos(ch.theta) - ch.v_lat * math.sin(ch.theta) - vx) / DT
        ay = (ch.v * math.sin(ch.theta) + ch.v_lat * math.cos(ch.theta) - vy) / DT
        speed = math.hypot(vx, vy)
        curvature = abs(vx * ay - vy * ax) / speed**3  # of the true path
        if ch.sliding:
            radii.append(1 / curvature)
            cmd_radii.append(ch.v / ch.omega)  # what the wheels' rolling implies
    assert ch.sliding and len(radii) > 50
    assert ch.v_lat < 0.0  # outward (to the right) in a left turn
    assert ch.accel_y == pytest.approx(mu_g, rel=1e-6)  # the friction limit, no more
    assert all(r > 1.05 * c for r, c in zip(radii[10:], cmd_radii[10:]))
    assert math.hypot(ch.x - x0, ch.y - y0) > 0.3


def test_turn_within_friction_does_not_slide():
    ch = make()
    run(ch, 0.006, 0.006, 500)
    run(ch, 0.004, 0.008, 500)
    assert not ch.sliding and ch.v_lat == 0.0
    assert ch.accel_y == pytest.approx(ch.v * ch.omega, rel=1e-2)


def test_wheel_spin_beyond_longitudinal_friction():
    ch = make(tyre=TyreSpec(mu_longitudinal=0.1))
    run(ch, 0.015, 0.015, 500)
    r = ROBOT.wheel_diameter_mm / 2000
    assert ch.slip_left > 0.1 and ch.slip_right > 0.1  # rims faster than the ground
    assert ch.left.angle_wheel * r > 1.2 * ch.x       # odometry overestimates the travel
    # traction is μ·N per wheel: a = μ g (rim inertia only spins the wheels)
    v0 = ch.v
    run(ch, 0.015, 0.015, 100)
    assert (ch.v - v0) / 0.1 == pytest.approx(0.1 * G, rel=1e-6)


def test_true_geometry_differs_from_nominal():
    ch = make(true_wheel_diameter_mm=(60.0, 61.0), true_wheel_base_mm=152.0)
    assert (ch.left.radius_m, ch.right.radius_m, ch.base_m) == (0.030, 0.0305, 0.152)
    run(ch, 0.008, 0.008, 1000)
    # rolling on the true radii about the true base
    left, right = ch.left, ch.right
    assert ch.omega == pytest.approx((right.omega_wheel * 0.0305 - left.omega_wheel * 0.030) / 0.152)
    assert ch.v == pytest.approx((right.omega_wheel * 0.0305 + left.omega_wheel * 0.030) / 2)
