"""The emulated robot on its track: plant + sensors, one control period per ``actuate``.

``World(scenario, track, offset_mm, rng)`` composes the motors, battery, chassis,
encoders, IMU and reflectance bar (contract in ``docs/architecture.md``). ``sense()``
refills the one ``SensorFrame`` from the current state; ``actuate(cmd)`` integrates
one period ``1/control_rate_hz``; ``truth`` is refreshed by both. Everything random
comes from the ``numpy.random.Generator`` given here: the per-run draws (sensor gain
and offset spread) at construction, then standard normals in blocks of
``NOISE_BLOCK_STEPS`` steps, so the same seed gives the same stream.
"""

from __future__ import annotations

import math
from math import cos, floor, sin

import numpy as np

from device_models.chassis import Chassis
from device_models.encoder import Encoder
from device_models.frames import ADC_MAX, ADC_VREF_V, DUTY_MAX, TIMESTAMP_MODULUS, ActuatorFrame, SensorFrame
from device_models.imu import NOISE_COLUMNS, Imu
from device_models.motor import Battery, Motor, MotorConstants
from device_models.reflectance import ReflectanceArray
from hil.scenario import Scenario

NOISE_BLOCK_STEPS = 4096
SURFACES = (None, "background")


class Truth:
    """Ground truth at the last ``sense()``/``actuate()`` (SI; lateral + = left of the line direction)."""

    __slots__ = (
        "t_s", "x", "y", "theta", "v", "omega", "slip_lateral", "sliding",
        "wheel_angle_left", "wheel_angle_right", "motor_angle_left", "motor_angle_right",
        "slip_left", "slip_right", "current_left_a", "current_right_a", "vbat_v",
        "sensor_lateral_m", "sensor_s_m", "bar_lateral_m", "s_m",
    )

    def __init__(self, n_sensors: int) -> None:
        self.t_s = 0.0
        self.x = self.y = self.theta = 0.0      # axle midpoint (m), heading (rad, CCW from +x, not wrapped)
        self.v = self.omega = 0.0               # forward speed (m/s), yaw rate (rad/s)
        self.slip_lateral = 0.0                 # sideways speed v_y (m/s, + = left)
        self.sliding = False                    # lateral friction saturated this period
        self.wheel_angle_left = self.wheel_angle_right = 0.0   # rad, + = forward
        self.motor_angle_left = self.motor_angle_right = 0.0   # rad referred to the wheel (encoder side)
        self.slip_left = self.slip_right = 0.0  # longitudinal slip, rim − ground speed (m/s)
        self.current_left_a = self.current_right_a = 0.0
        self.vbat_v = 0.0
        self.sensor_lateral_m = [math.inf] * n_sensors  # per sensor, to the nearest line piece
        self.sensor_s_m = [0.0] * n_sensors             # arc length of that nearest point
        self.bar_lateral_m = math.inf                   # bar centre
        self.s_m = 0.0                                  # arc length of the point nearest the bar centre


class World:
    """One robot on one track for one offset and one random stream."""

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
        self._xs, self._ys = [0.0] * n, [0.0] * n
        self._vbat_gain = ADC_MAX / (plant.battery.adc_divider * ADC_VREF_V)
        self._steps = 0
        self._background = False
        self.frame = SensorFrame(n)
        self.truth = Truth(n)
        x, y, theta = track.start_pose()  # the bar centre on the track's first point
        self.reset(x - self.offset_m * math.cos(theta), y - self.offset_m * math.sin(theta), theta)

    # ------------------------------------------------------------------ contract
    def reset(self, x: float, y: float, theta: float) -> None:
        """Place the robot (wheel-axis midpoint, heading) at rest. The clock, counters, angles
        and gear play run on: the MCU is not rebooted when the robot is carried."""
        self.chassis.place(x, y, theta)
        for m in (self.motor_left, self.motor_right):
            m.current_a = m.supply_current_a = 0.0
        self.battery.update(0.0)
        self._update_truth()

    @property
    def surface_override(self) -> str | None:
        """``"background"``: every sensor sees bare background (the calibration sheet); ``None``: the track."""
        return "background" if self._background else None

    @surface_override.setter
    def surface_override(self, value: str | None) -> None:
        if value not in SURFACES:
            raise ValueError(f"surface_override must be one of {SURFACES}, not {value!r}")
        self._background = value is not None

    def sense(self) -> SensorFrame:
        """The frame the MCU reads now (the same object every call, refilled)."""
        ch, bar, frame, truth, nb = self.chassis, self.bar, self.frame, self.truth, self._noise
        j = nb.step
        if j == NOISE_BLOCK_STEPS:
            nb.refill()
            j = 0
        nb.step = j + 1
        fpre, ipre = nb.fpre, nb.ipre
        fk, ik = j * nb.float_width, j * nb.int_width
        c, s = cos(ch.theta), sin(ch.theta)
        xb, yb = ch.x + self.offset_m * c, ch.y + self.offset_m * s
        xs, ys = self._xs, self._ys
        for i, off in enumerate(bar.lateral_offsets_m):
            xs[i] = xb - off * s
            ys[i] = yb + off * c
        lateral = truth.sensor_lateral_m
        cursor = self._cursor
        cursor.nearest_many(xs, ys, lateral, truth.sensor_s_m)
        truth.bar_lateral_m, truth.s_m = cursor.nearest(xb, yb)
        n = bar.n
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
        """Apply a command for one control period (duties clamped to ±DUTY_MAX).

        ``faults.actuation_latency_steps`` is applied by the runner, not here."""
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

    # ------------------------------------------------------------------ internals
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


class _NoiseBlocks:
    """Standard normals for ``NOISE_BLOCK_STEPS`` steps at a time, one column per noisy channel
    (bar sensors, IMU axes, battery ADC), turned into each channel's noisy base reading:
    ``fpre`` as floats (the true signal is added per step), ``ipre`` rounded and clipped
    (channels whose true value is constant)."""

    __slots__ = ("_rng", "_columns", "_fcol", "_fbase", "_fsig", "_icol", "_ibase", "_isig", "_lo", "_hi",
                 "float_width", "int_width", "fpre", "ipre", "step")

    def __init__(self, rng: np.random.Generator, bar: ReflectanceArray, imu: Imu, vbat_sigma: float) -> None:
        n = bar.n
        fch = bar.float_channels + [(c + n, b, sg) for c, b, sg in imu.float_channels]
        fch.append((n + NOISE_COLUMNS, 0.0, vbat_sigma))  # battery ADC: last float channel
        ich = bar.int_channels + [(c + n, b, sg, lo, hi) for c, b, sg, lo, hi in imu.int_channels]
        self._rng = rng
        self._columns = n + NOISE_COLUMNS + 1
        self._fcol, self._fbase, self._fsig = (np.array(v) for v in zip(*fch))
        self._icol, self._ibase, self._isig, self._lo, self._hi = (np.array(v) for v in zip(*ich))
        self.float_width, self.int_width = len(fch), len(ich)
        self.fpre: list[float] = []
        self.ipre: list[int] = []
        self.step = NOISE_BLOCK_STEPS  # exhausted: the first sense() draws

    def refill(self) -> None:
        z = self._rng.standard_normal((NOISE_BLOCK_STEPS, self._columns))
        self.fpre = (self._fbase + self._fsig * z[:, self._fcol]).ravel().tolist()
        ints = np.clip(np.floor(self._ibase + self._isig * z[:, self._icol] + 0.5), self._lo, self._hi)
        self.ipre = ints.astype(np.int64).ravel().tolist()


def _substeps(mc: MotorConstants, dt: float) -> int:
    """Substeps keeping the explicit back-EMF damping of a free rotor well-damped: ``h·k_t k_e/(R J_m) ≤ 0.5``."""
    rate = mc.k_t * mc.k_e / (mc.resistance_ohm * mc.inertia_kgm2)
    return max(1, math.ceil(dt * rate / 0.5))
