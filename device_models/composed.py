"""The World composed from its component models: one call per model per step.

The executable specification of ``world.World``: the same plant and sensors, written
as calls into ``Battery.update``, ``Motor.torque``, ``Chassis.step`` (which steps both
drives), ``Encoder.update``, ``ReflectanceArray.read`` and ``Imu.sample``, each
component holding its own state, at about twice the cost per step. ``World`` fuses
these calls into one function per phase for speed; ``tests/test_device_fused.py``
holds it to bit-identical frames and truth against this class. Change the behaviour
here (and in the component) first.
"""

from __future__ import annotations

import math
from math import cos, floor, sin

import numpy as np

from device_models.chassis import Chassis
from device_models.encoder import Encoder
from device_models.frames import ADC_MAX, ADC_VREF_V, DUTY_MAX, TIMESTAMP_MODULUS, ActuatorFrame, SensorFrame
from device_models.imu import Imu
from device_models.motor import Battery, Motor, MotorConstants
from device_models.reflectance import ReflectanceArray
from device_models.world import NOISE_BLOCK_STEPS, SURFACES, Truth, _NoiseBlocks, _substeps
from hil.scenario import Scenario


class ComposedWorld:
    """``World``'s contract (``reset``, ``sense``, ``actuate``, ``surface_override``, ``frame``, ``truth``)."""

    def __init__(self, scenario: Scenario, track, offset_mm: float, rng: np.random.Generator) -> None:
        plant, robot = scenario.plant, scenario.robot
        self.dt = 1.0 / scenario.run.control_rate_hz
        self.offset_m = offset_mm / 1000.0
        self.motor_constants = mc = MotorConstants(plant.motor)
        self.battery = Battery(plant.battery)
        self.motor_left, self.motor_right = Motor(mc), Motor(mc)
        self.chassis = Chassis(plant, robot, mc)
        self.substeps = _substeps(mc, self.dt)
        rate = scenario.faults.encoder_max_count_rate_hz
        self.encoder_left = Encoder(robot.encoder_counts_per_rev, rate, self.dt)
        self.encoder_right = Encoder(robot.encoder_counts_per_rev, rate, self.dt)
        self.imu = Imu(scenario.noise, plant.earth_field_ut, scenario.run.control_rate_hz)
        self.bar = ReflectanceArray(scenario.sensors, robot, scenario.noise.adc_noise_counts, track.line_width_m,
                                    scenario.track.line_color, offset_mm, rng, scenario.faults.dead_sensor)
        n = self.bar.n
        self._cursor = track.cursor()
        self._noise = _NoiseBlocks(rng, self.bar, self.imu, scenario.noise.adc_noise_counts)
        self._noise_step = NOISE_BLOCK_STEPS  # exhausted: the first sense() draws
        self._vbat_gain = ADC_MAX / (plant.battery.adc_divider * ADC_VREF_V)
        self._steps = 0
        self._background = False
        self.frame = SensorFrame(n)
        self.truth = Truth(n)
        x, y, theta = track.start_pose()  # the bar centre on the track's first point
        self.reset(x - self.offset_m * math.cos(theta), y - self.offset_m * math.sin(theta), theta)

    def reset(self, x: float, y: float, theta: float) -> None:
        self.chassis.place(x, y, theta)
        for m in (self.motor_left, self.motor_right):
            m.current_a = m.supply_current_a = 0.0
        self.battery.update(0.0)
        self._update_truth()

    @property
    def surface_override(self) -> str | None:
        return "background" if self._background else None

    @surface_override.setter
    def surface_override(self, value: str | None) -> None:
        if value not in SURFACES:
            raise ValueError(f"surface_override must be one of {SURFACES}, not {value!r}")
        self._background = value is not None

    def sense(self) -> SensorFrame:
        ch, bar, frame, truth, nb = self.chassis, self.bar, self.frame, self.truth, self._noise
        j = self._noise_step
        if j == NOISE_BLOCK_STEPS:
            nb.refill()
            j = 0
        self._noise_step = j + 1
        fk, ik = j * nb.float_width, j * nb.int_width
        c, s = cos(ch.theta), sin(ch.theta)
        xb, yb = ch.x + self.offset_m * c, ch.y + self.offset_m * s
        lateral = truth.sensor_lateral_m
        truth.bar_lateral_m, truth.s_m, _, _ = self._cursor.nearest_bar(xb, yb, c, s, bar.lateral_offsets_m,
                                                                        lateral, truth.sensor_s_m)
        fpre, ipre, n = nb.fpre, nb.ipre, bar.n
        bar.read(lateral, fpre, fk, ipre, ik, frame.adc, self._background)
        self.imu.sample(ch.omega, ch.accel_x, ch.accel_y, c, s, fpre, fk + n, ipre, ik + n,
                        frame.gyro, frame.accel, frame.mag)
        u = self.battery.voltage_v * self._vbat_gain + fpre[fk + nb.float_width - 1]
        frame.vbat_adc = 0 if u <= 0.0 else (ADC_MAX if u >= ADC_MAX else floor(u + 0.5))
        frame.enc_left = self.encoder_left.value
        frame.enc_right = self.encoder_right.value
        truth.t_s = t = self._steps * self.dt
        frame.t_us = floor(t * 1e6 + 0.5) % TIMESTAMP_MODULUS
        return frame

    def actuate(self, cmd: ActuatorFrame) -> None:
        duty_l, duty_r, brake = cmd.duty_left, cmd.duty_right, cmd.brake
        duty_l = DUTY_MAX if duty_l > DUTY_MAX else (-DUTY_MAX if duty_l < -DUTY_MAX else duty_l)
        duty_r = DUTY_MAX if duty_r > DUTY_MAX else (-DUTY_MAX if duty_r < -DUTY_MAX else duty_r)
        ch, ml, mr, bat = self.chassis, self.motor_left, self.motor_right, self.battery
        left, right = ch.left, ch.right
        n = self.substeps
        h = self.dt / n
        for _ in range(n):
            vbat = bat.update(ml.supply_current_a + mr.supply_current_a)
            tl = ml.torque(duty_l, vbat, left.omega_motor, brake)
            tr = mr.torque(duty_r, vbat, right.omega_motor, brake)
            ch.step(tl, tr, h)
        self.encoder_left.update(left.angle_wheel + left.gap)
        self.encoder_right.update(right.angle_wheel + right.gap)
        self._steps += 1
        self._update_truth()

    def _update_truth(self) -> None:
        ch, t = self.chassis, self.truth
        left, right = ch.left, ch.right
        t.t_s = self._steps * self.dt
        t.x, t.y, t.theta, t.v, t.omega = ch.x, ch.y, ch.theta, ch.v, ch.omega
        t.slip_lateral, t.sliding = ch.v_lat, ch.sliding
        t.wheel_angle_left, t.wheel_angle_right = left.angle_wheel, right.angle_wheel
        t.motor_angle_left, t.motor_angle_right = left.angle_wheel + left.gap, right.angle_wheel + right.gap
        t.slip_left, t.slip_right = ch.slip_left, ch.slip_right
        t.current_left_a, t.current_right_a = self.motor_left.current_a, self.motor_right.current_a
        t.vbat_v = self.battery.voltage_v
