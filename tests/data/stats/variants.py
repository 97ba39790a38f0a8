"""Firmware variants for the regression statistics (tests/test_regression_stats.py, docs/regression.md and
benchmarks/regression_power.py): the reference firmware with constants scaled, each under its own
identity, run with ``--target python:tests/data/stats/variants.py:CLASS``."""

from dataclasses import replace

from firmware_ref.firmware_fused import FusedFirmware


def scaled(name: str, doc: str, **factors: float) -> type:
    """A subclass of the reference firmware that multiplies the named ``FirmwareConfig`` fields."""

    def reset(self, config) -> None:
        FusedFirmware.reset(self, replace(config, **{k: getattr(config, k) * f for k, f in factors.items()}))

    return type(name, (FusedFirmware,), {"__doc__": doc, "name": name, "version": "1.0.0", "reset": reset})


NudgedKp = scaled("nudged_kp", "line_kp × (1 + 1e-9): the same firmware for every practical purpose.",
                  line_kp=1 + 1e-9)
WideWheelBase = scaled("wide_wheel_base", "Believes the wheel base 0.5 % wider (odometry 3.6): a real defect.",
                       wheel_base_m=1.005)
WheelBase01 = scaled("wheel_base_0.1pct", "Wheel base believed 0.1 % wider.", wheel_base_m=1.001)
LineKp12 = scaled("line_kp_x1.2", "Line PID gain (2.16) × 1.2.", line_kp=1.2)
LineKp08 = scaled("line_kp_x0.8", "Line PID gain (2.16) × 0.8.", line_kp=0.8)
LineKd2 = scaled("line_kd_x2", "Line PID derivative gain (2.16) × 2.", line_kd=2.0)
CornerAccel095 = scaled("corner_accel_x0.95", "Corner acceleration a_d,max of the profile (4.1) × 0.95.",
                        corner_accel_mps2=0.95)
