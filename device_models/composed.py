"""The World composed from its component models: one call per model per step.

The executable specification of ``world.World``: the same plant and sensors, written
as calls into the plant (``plant.ComponentPlant``: ``Battery.update``, ``Motor.torque``,
``Chassis.step``), ``Encoder.update``, ``ReflectanceArray.read`` and ``Imu.sample``, each
component holding its own state, at about twice the cost per step. ``World`` fuses
these calls into one function per phase for speed; ``tests/test_device_fused.py``
holds it to bit-identical frames and truth against this class. Change the behaviour
here (and in the component) first.

The plant is pluggable: any object of the ``plant`` contract (e.g. ``fmu_plant.FmuPlant``)
drives the same sensors.
"""

from __future__ import annotations

import math
from math import cos, floor, sin

import numpy as np

from device_models.encoder import Encoder
from device_models.frames import ADC_MAX, ADC_VREF_V, DUTY_MAX, TIMESTAMP_MODULUS, ActuatorFrame, SensorFrame
from device_models.imu import Imu
from device_models.plant import ComponentPlant
from device_models.reflectance import ReflectanceArray
from device_models.world import NOISE_BLOCK_STEPS, SURFACES, Truth, _NoiseBlocks
from hil.scenario import Scenario


class ComposedWorld:
    """``World``'s contract (``reset``, ``sense``, ``actuate``, ``surface_override``, ``frame``, ``truth``).

    ``plant``: the plant the sensors read (default: the scenario's Python plant as components).
    """

    def __init__(self, scenario: Scenario, track, offset_mm: float, rng: np.random.Generator, plant=None) -> None:
        robot = scenario.robot
        self.dt = 1.0 / scenario.run.control_rate_hz
        self.offset_m = offset_mm / 1000.0
        self.plant = plant if plant is not None else ComponentPlant(scenario)
        rate = scenario.faults.encoder_max_count_rate_hz
        self.encoder_left = Encoder(robot.encoder_counts_per_rev, rate, self.dt)
        self.encoder_right = Encoder(robot.encoder_counts_per_rev, rate, self.dt)
        self.imu = Imu(scenario.noise, scenario.plant.earth_field_ut, scenario.run.control_rate_hz)
        self.bar = ReflectanceArray(scenario.sensors, robot, scenario.noise.adc_noise_counts, track.line_width_m,
                                    scenario.track.line_color, offset_mm, rng, scenario.faults.dead_sensor)
        n = self.bar.n
        self._cursor = track.cursor()
        self._noise = _NoiseBlocks(rng, self.bar, self.imu, scenario.noise.adc_noise_counts)
        self._noise_step = NOISE_BLOCK_STEPS  # exhausted: the first sense() draws
        self._vbat_gain = ADC_MAX / (scenario.plant.battery.adc_divider * ADC_VREF_V)
        self._steps = 0
        self._background = False
        self.frame = SensorFrame(n)
        self.truth = Truth(n)
        x, y, theta = track.start_pose()  # the bar centre on the track's first point
        self.reset(x - self.offset_m * math.cos(theta), y - self.offset_m * math.sin(theta), theta)

    def reset(self, x: float, y: float, theta: float) -> None:
        self.plant.place(x, y, theta)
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
        st, bar, frame, truth, nb = self.plant.state, self.bar, self.frame, self.truth, self._noise
        j = self._noise_step
        if j == NOISE_BLOCK_STEPS:
            nb.refill()
            j = 0
        self._noise_step = j + 1
        fk, ik = j * nb.float_width, j * nb.int_width
        c, s = cos(st.theta), sin(st.theta)
        xb, yb = st.x + self.offset_m * c, st.y + self.offset_m * s
        lateral = truth.sensor_lateral_m
        truth.bar_lateral_m, truth.s_m, _, _ = self._cursor.nearest_bar(xb, yb, c, s, bar.lateral_offsets_m,
                                                                        lateral, truth.sensor_s_m)
        fpre, ipre, n = nb.fpre, nb.ipre, bar.n
        bar.read(lateral, fpre, fk, ipre, ik, frame.adc, self._background)
        self.imu.sample(st.omega, st.accel_x, st.accel_y, c, s, fpre, fk + n, ipre, ik + n,
                        frame.gyro, frame.accel, frame.mag)
        u = st.vbat_v * self._vbat_gain + fpre[fk + nb.float_width - 1]
        frame.vbat_adc = 0 if u <= 0.0 else (ADC_MAX if u >= ADC_MAX else floor(u + 0.5))
        frame.enc_left = self.encoder_left.value
        frame.enc_right = self.encoder_right.value
        truth.t_s = t = self._steps * self.dt
        frame.t_us = floor(t * 1e6 + 0.5) % TIMESTAMP_MODULUS
        return frame

    def actuate(self, cmd: ActuatorFrame) -> None:
        duty_l, duty_r = cmd.duty_left, cmd.duty_right
        duty_l = DUTY_MAX if duty_l > DUTY_MAX else (-DUTY_MAX if duty_l < -DUTY_MAX else duty_l)
        duty_r = DUTY_MAX if duty_r > DUTY_MAX else (-DUTY_MAX if duty_r < -DUTY_MAX else duty_r)
        self.plant.step(duty_l, duty_r, cmd.brake)
        st = self.plant.state
        self.encoder_left.update(st.motor_angle_left)
        self.encoder_right.update(st.motor_angle_right)
        self._steps += 1
        self._update_truth()

    def _update_truth(self) -> None:
        st, t = self.plant.state, self.truth
        t.t_s = self._steps * self.dt
        t.x, t.y, t.theta, t.v, t.omega = st.x, st.y, st.theta, st.v, st.omega
        t.slip_lateral, t.sliding = st.v_lat, st.sliding
        t.wheel_angle_left, t.wheel_angle_right = st.wheel_angle_left, st.wheel_angle_right
        t.motor_angle_left, t.motor_angle_right = st.motor_angle_left, st.motor_angle_right
        t.slip_left, t.slip_right = st.slip_left, st.slip_right
        t.current_left_a, t.current_right_a = st.current_left_a, st.current_right_a
        t.vbat_v = st.vbat_v
