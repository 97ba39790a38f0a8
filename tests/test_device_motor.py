"""Motor, driver and battery against the published figures they are derived from."""

import math

import pytest

from device_models.motor import Battery, Motor, MotorConstants
from hil.model_params import battery_params, motor_params
from hil.scenario import BatterySpec, MotorSpec

SPEC = MotorSpec()  # Pololu 10:1 HPCB 6 V: 3000 rpm, 0.07 A free; 0.0155 N·m, 1.5 A stall at 6 V
MC = MotorConstants(motor_params(SPEC))
OMEGA_FREE = SPEC.free_speed_rpm * 2 * math.pi / 60


def test_constants_from_rated_figures():
    assert MC.resistance_ohm == pytest.approx(6.0 / 1.5)
    assert MC.k_e == pytest.approx((6.0 - 4.0 * 0.07) / OMEGA_FREE)
    assert MC.k_t == pytest.approx(0.0155 / (1.5 - 0.07))
    assert MC.friction_nm == pytest.approx(MC.k_t * 0.07)
    assert MC.inertia_kgm2 == pytest.approx(1e-7 * 10**2)


def test_rated_operating_points_are_reproduced():
    m = Motor(MC)
    # stall at the rated voltage (full duty from a 6 V battery): I_stall, and τ_stall after friction
    tau = m.torque(10000, 6.0, 0.0, False)
    assert m.current_a == pytest.approx(1.5)
    assert tau - MC.friction_nm == pytest.approx(SPEC.stall_torque_nm)
    # at free speed the motor draws only the free current
    m.torque(10000, 6.0, OMEGA_FREE, False)
    assert m.current_a == pytest.approx(0.07)
    assert MC.steady_speed(6.0) == pytest.approx(OMEGA_FREE)
    assert MC.steady_speed(-3.0) == pytest.approx(-(3.0 - 0.28) / MC.k_e)


def test_duty_scales_battery_voltage_and_current_is_limited():
    m = Motor(MC)
    m.torque(5000, 8.0, 0.0, False)
    assert m.current_a == pytest.approx(4.0 / MC.resistance_ohm)
    assert m.supply_current_a == pytest.approx(0.5 * m.current_a)
    m.torque(-10000, 8.0, 0.0, False)  # 2 A asked, the driver limits it
    assert m.current_a == pytest.approx(-SPEC.current_limit_a)


def test_brake_opposes_motion_and_coast_is_open():
    m = Motor(MC)
    assert m.torque(0, 7.4, 50.0, True) == pytest.approx(-MC.k_t * MC.k_e * 50.0 / MC.resistance_ohm)
    assert m.torque(0, 7.4, 50.0, False) == 0.0
    assert m.current_a == 0.0


def test_battery_sags_with_the_drawn_current():
    b = Battery(battery_params(BatterySpec(voltage_v=7.4, internal_resistance_ohm=0.2)))
    assert b.update(2.0) == pytest.approx(7.0)
    assert b.update(-1.0) == pytest.approx(7.6)  # regeneration lifts it
    assert b.update(100.0) == 0.0
