"""FusedFirmware as a whole: the contract, modes, the command path and the laps,
on synthetic frames from a one-line drive model (each wheel: dv/dt = b (V − k_e v))."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from device_models.frames import ActuatorFrame, SensorFrame
from firmware_ref.config import FirmwareConfig
from firmware_ref.firmware_fused import FusedFirmware
from firmware_ref.interface import MODES, Firmware, Telemetry
from hil.scenario import Scenario, Straight, StraightSpec, TrackSpec

WHITE, BLACK = 600, 3600
VBAT_ADC = round(7.4 / 3.0 / 3.3 * 4095)
KE_V = 0.61               # back-EMF, V per m/s of wheel speed
B = 0.53                  # (m/s²) per V: the Pololu 10:1 HPCB on 60 mm wheels, 0.15 kg per wheel
TELEMETRY_FIELDS = ("h_m", "line_found", "x_m", "y_m", "theta_rad", "line_x_m", "line_y_m",
                    "v_target_left_mps", "v_target_right_mps", "v_est_left_mps", "v_est_right_mps",
                    "mode", "s_m")


class SimpleDrive:
    """Two first-order wheels and the line under the bar centre (a straight)."""

    def __init__(self, config: FirmwareConfig, line: bool = True) -> None:
        self.c = config
        self.frame = SensorFrame(config.sensor_count)
        self.frame.vbat_adc = VBAT_ADC
        self.line(line)
        self.pos_l = self.pos_r = self.v_l = self.v_r = 0.0

    def line(self, on: bool) -> None:
        adc = [WHITE] * self.c.sensor_count
        if on:
            adc[4] = adc[5] = (WHITE + BLACK) // 2 + 600
        self.frame.adc = adc

    def advance(self, cmd: ActuatorFrame) -> None:
        vbat, dt, mpc = 7.4, self.c.dt_s, self.c.metres_per_count
        self.v_l += dt * B * (cmd.duty_left / 1e4 * vbat - KE_V * self.v_l)
        self.v_r += dt * B * (cmd.duty_right / 1e4 * vbat - KE_V * self.v_r)
        self.pos_l += self.v_l * dt / mpc
        self.pos_r += self.v_r * dt / mpc
        f = self.frame
        f.enc_left, f.enc_right = math.floor(self.pos_l) & 0xFFFF, math.floor(self.pos_r) & 0xFFFF
        f.t_us = (f.t_us + round(dt * 1e6)) & 0xFFFFFFFF


def run(fw: FusedFirmware, plant: SimpleDrive, steps: int) -> ActuatorFrame:
    cmd = None
    for _ in range(steps):
        cmd = fw.step(plant.frame)
        plant.advance(cmd)
    return cmd


def calibrated(config: FirmwareConfig | None = None) -> tuple[FusedFirmware, SimpleDrive]:
    fw = FusedFirmware(config or FirmwareConfig())
    plant = SimpleDrive(fw.config, line=False)
    plant.frame.gyro = [0, 0, 57]
    fw.set_mode("calibrate")
    cmd = run(fw, plant, 50)
    assert cmd.brake and cmd.duty_left == cmd.duty_right == 0
    plant.line(True)
    return fw, plant


def test_contract():
    fw = FusedFirmware()
    assert isinstance(fw, Firmware) and isinstance(fw.telemetry, Telemetry)
    assert set(TELEMETRY_FIELDS) <= set(Telemetry.__slots__)
    assert fw.build_id == f"{fw.version}+{fw.config.digest()}" and len(fw.config.digest()) == 8
    assert FusedFirmware(dataclasses.replace(FirmwareConfig(), line_kp=1.0)).build_id != fw.build_id
    frame = SensorFrame()
    assert fw.step(frame) is fw.step(frame)                      # the same command object, refilled
    assert fw.telemetry.mode == "idle" and not fw.step(frame).brake   # idle: motors coast
    with pytest.raises(ValueError, match="unknown mode"):
        fw.set_mode("race")
    assert MODES == ("idle", "calibrate", "mapping", "fast")


def test_calibration_lambda_and_gyro_bias():
    fw, plant = calibrated()
    assert fw._state["lam"] == pytest.approx([1.0 / (4095 - WHITE)] * 10)
    assert fw._state["gyro_bias"] == pytest.approx(57.0)
    plant.line(False)
    fw.step(plant.frame)
    assert fw._state["p"][1:-1] == pytest.approx([1.0] * 10)


def test_command_path_duty_is_voltage_over_measured_battery():
    fw, plant = calibrated()
    fw.set_mode("mapping")
    cmd = fw.step(plant.frame)
    c = fw.config
    e = c.max_accel_mps2 * c.dt_s                                  # the first ramp step, wheels at rest
    volts = c.wheel_kp * e + 0.5 * c.wheel_ki * c.dt_s * e         # 2.15, trapezoid from ε = 0
    vbat = VBAT_ADC * 3.3 / 4095 * 3.0
    assert fw.telemetry.vbat_v == pytest.approx(vbat)
    assert cmd.duty_left == cmd.duty_right == round(volts / vbat * 10000)
    plant.frame.vbat_adc = 0                                       # no reading: nominal battery
    fw.step(plant.frame)
    assert fw.telemetry.vbat_v == c.vbat_nominal_v


def test_mapping_then_fast_lap_then_stop_at_the_map_end():
    fw, plant = calibrated()
    fw.set_mode("mapping")
    run(fw, plant, 3000)
    tel = fw.telemetry
    assert tel.v_est_left_mps == pytest.approx(0.5, abs=0.01) and tel.line_found
    assert abs(tel.h_m) < 1e-9 and abs(tel.y_m) < 1e-6 and tel.s_m == pytest.approx(tel.x_m)
    assert (tel.line_x_m, tel.line_y_m) == pytest.approx((tel.x_m + 0.125, tel.y_m), abs=1e-6)
    dump = fw.export_map()
    n = len(dump)
    assert tel.s_m / (0.005 + 0.0005) - 2 < n <= tel.s_m / 0.005 + 1    # every ≥ 5 mm (+ ≤ one step)
    for name in ("t_s", "line_x", "line_y", "line_s", "line_k", "line_found", "robot_x", "robot_y",
                 "robot_theta", "robot_k"):
        assert len(getattr(dump, name)) == n
    assert min(dump.robot_s[1:] - dump.robot_s[:-1]) >= 0.005
    assert all(dump.t_s[1:] > dump.t_s[:-1]) and len(dump.profile_v) == 0
    s_end = dump.robot_s[-1]

    fw.set_mode("fast")
    dump = fw.export_map()
    assert len(dump.profile_v) == n and dump.profile_v.max() <= fw.config.top_speed_mps
    v_max, steps = 0.0, 0
    while fw.telemetry.stop_reason == "" and steps < 20000:
        run(fw, plant, 1)
        v_max = max(v_max, fw.telemetry.v_est_left_mps)
        steps += 1
    assert fw.telemetry.stop_reason == "map_end"
    assert v_max > 1.0                                             # it went faster than mapping
    assert fw.telemetry.s_m >= s_end + max(0.03 * s_end, 0.1)      # past the map end by the run-out
    cmd = run(fw, plant, 1)
    assert cmd.duty_left == cmd.duty_right == 0 and cmd.brake


def test_fast_lap_without_a_map_does_not_move():
    fw, plant = calibrated()
    fw.set_mode("fast")
    cmd = run(fw, plant, 10)
    assert fw.telemetry.stop_reason == "no_map" and cmd.duty_left == 0 and cmd.brake


def test_line_lost_too_long_stops_the_robot():
    fw, plant = calibrated()
    fw.set_mode("mapping")
    run(fw, plant, 500)
    plant.line(False)
    run(fw, plant, 900)
    assert fw.telemetry.stop_reason == "" and not fw.telemetry.line_found
    cmd = run(fw, plant, 200)
    assert fw.telemetry.stop_reason == "line_lost" and cmd.duty_left == cmd.duty_right == 0 and cmd.brake


def test_a_full_map_thins_and_keeps_the_whole_lap():
    fw, plant = calibrated(dataclasses.replace(FirmwareConfig(), map_budget_bytes=49 * 101))
    fw.set_mode("mapping")
    run(fw, plant, 3000)
    dump = fw.export_map()
    assert 50 <= len(dump) <= 101 and not dump.truncated                  # thinned, not cut
    assert dump.robot_s[-1] == pytest.approx(fw.telemetry.s_m, abs=0.021)  # the map reaches where the robot is
    spacing = np.diff(dump.robot_s)
    assert spacing.min() >= 0.005 and np.median(spacing[-20:]) >= 0.02     # 5 mm at first, doubled twice


def test_gyro_heading_option():
    config = dataclasses.replace(FirmwareConfig(), gyro_heading=True)
    fw, plant = calibrated(config)
    fw.set_mode("mapping")
    rate_digits = round(math.radians(90.0) / 8.75e-3 / (math.pi / 180))   # 90 °/s above the bias
    plant.frame.gyro = [0, 0, 57 + rate_digits]
    run(fw, plant, 1000)
    assert fw.telemetry.theta_rad == pytest.approx(math.pi / 2, rel=0.01)


def test_from_scenario():
    sc = Scenario(name="t", track=TrackSpec(segments=[Straight(straight=StraightSpec(length_mm=1000))],
                                            line_color="white", background_color="black"))
    c = FirmwareConfig.from_scenario(sc, 50.0)
    assert (c.offset_m, c.tuned_offset_m, c.line_color) == (0.05, 0.2, "white")
    assert (c.wheel_diameter_m, c.wheel_base_m, c.counts_per_rev) == (0.06, 0.15, 40960)
    assert (c.sensor_count, c.sensor_pitch_m, c.control_rate_hz, c.mapping_speed_mps) == (10, 0.012, 1000.0, 0.5)
    assert c.line_kp == sc.firmware.line_kp and c.wheel_kp == sc.firmware.wheel_kp
    fw_spec = sc.firmware.model_copy(update={"wheel_base_mm": 152.0})
    assert FirmwareConfig.from_scenario(sc.model_copy(update={"firmware": fw_spec})).wheel_base_m == 0.152
