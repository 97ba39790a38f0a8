"""The emulated robot on its track: plant + sensors, one control period per ``actuate``.

``World(params, track, offset_m, rng, plant=None)`` joins the plant (motors, battery,
chassis), encoders, IMU and reflectance bar on a built track (contract in
``docs/architecture.md``); ``params`` is a ``params.WorldParams`` (SI; the rig builds it
from a scenario with ``hil.model_params.world_params``). ``sense()`` refills the one
``SensorFrame`` from the current state; ``actuate(cmd)`` integrates one period
``1/control_rate_hz``; ``truth`` is refreshed by both. Everything random comes from the
``numpy.random.Generator`` given here: the per-run draws (sensor gain and offset spread)
at construction, then standard normals in blocks of ``NOISE_BLOCK_STEPS`` steps, so the
same seed gives the same stream.

This is the readable form and the executable specification: one call per component
model per step (``plant.ComponentPlant``: ``Battery.update``, ``Motor.torque``,
``Chassis.step``; ``Encoder.update``, ``ReflectanceArray.read``, ``Imu.sample``), each
component holding its own state. ``world_fused.FusedWorld`` is the fast path (about
twice the speed) for the Python plant: the same operations in the same order on local
floats; ``tests/test_device_fused.py`` holds it to bit-identical frames and truth
against this class. Change the behaviour here (and in the component) first.

The plant is pluggable: any object of the ``plant`` contract (e.g. ``fmu_plant.FmuPlant``)
drives the same sensors.
"""

from __future__ import annotations

import math
from math import cos, floor, sin
from typing import TYPE_CHECKING, Protocol

import numpy as np

from device_models.encoder import Encoder
from device_models.errors import ModelError
from device_models.frames import (
    ADC_MAX,
    ADC_VREF_V,
    DUTY_MAX,
    I16_MAX,
    I16_MIN,
    TIMESTAMP_MODULUS,
    ActuatorFrame,
    SensorFrame,
)
from device_models.imu import NOISE_COLUMNS, Imu
from device_models.params import WorldParams
from device_models.plant import ComponentPlant, PlantState
from device_models.reflectance import ReflectanceArray

if TYPE_CHECKING:
    from device_models.track import Track

NOISE_BLOCK_STEPS = 4096
SURFACES = (None, "background")


class Plant(Protocol):
    """The plant contract (``plant.py``): ``ComponentPlant``, ``fmu_plant.FmuPlant``."""

    state: PlantState

    def place(self, x: float, y: float, theta: float) -> None: ...

    def step(self, duty_left: float, duty_right: float, brake: bool) -> None: ...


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
    """One robot on one track for one offset and one random stream, as calls into its components.

    ``reset``, ``sense``, ``actuate``, ``surface_override``, ``frame``, ``truth`` (the contract);
    ``plant``: the plant the sensors read (default: ``params.plant`` as ``plant.ComponentPlant``).
    """

    def __init__(self, params: WorldParams, track: Track, offset_m: float, rng: np.random.Generator,
                 plant: Plant | None = None) -> None:
        robot, faults = params.robot, params.faults
        self.dt = params.dt_s
        self.offset_m = offset_m
        self.plant: Plant = plant if plant is not None else ComponentPlant(params.plant, self.dt)
        rate = faults.encoder_max_count_rate_hz
        self.encoder_left = Encoder(robot.encoder_counts_per_rev, rate, self.dt)
        self.encoder_right = Encoder(robot.encoder_counts_per_rev, rate, self.dt)
        self.imu = Imu(params.noise, params.plant.earth_field_t, params.control_rate_hz)
        self.bar = ReflectanceArray(params.sensors, robot, params.noise.adc_noise_counts, track.line_width_m,
                                    params.line_color, offset_m, rng, faults.dead_sensor)
        n = self.bar.n
        self._cursor = track.cursor()
        self._noise = NoiseBlocks(rng, self.bar, self.imu, params.noise.adc_noise_counts)
        self._noise_step = NOISE_BLOCK_STEPS  # exhausted: the first sense() draws
        self._vbat_gain = ADC_MAX / (params.plant.battery.adc_divider * ADC_VREF_V)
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
            raise ModelError(f"surface_override must be one of {SURFACES}, not {value!r}")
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


class NoiseBlocks:
    """Standard normals for ``NOISE_BLOCK_STEPS`` steps at a time, one column per noisy channel
    (bar sensors, IMU axes, battery ADC), turned into each channel's noisy base reading, in
    two flat lists of ``float_width``/``int_width`` entries per step (flat, so that a block
    is a few hundred thousand numbers and not thousands of small lists for the garbage
    collector to walk): ``fpre`` the floats (the bar's background readings, the IMU's
    ``float_channels``, the battery ADC; the true signal is added per step), ``ipre`` the
    rounded and clipped readings (the bar's background, the IMU's ``int_channels``)."""

    __slots__ = ("_rng", "_columns", "_fcol", "_fbase", "_fsig", "_icol", "_ibase", "_isig", "_lo", "_hi",
                 "float_width", "int_width", "fpre", "ipre")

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

    def refill(self) -> None:
        z = self._rng.standard_normal((NOISE_BLOCK_STEPS, self._columns))
        self.fpre = (self._fbase + self._fsig * z[:, self._fcol]).ravel().tolist()
        ints = np.clip(np.floor(self._ibase + self._isig * z[:, self._icol] + 0.5), self._lo, self._hi)
        self.ipre = _int_objects()[ints.astype(np.intp).ravel() - I16_MIN].tolist()  # shared, not new, ints


_INT_OBJECTS: np.ndarray | None = None


def _int_objects() -> np.ndarray:
    """The Python ints I16_MIN..I16_MAX (every register value) in an object array, made once per process:
    a block's integer readings are looked up in it instead of being created anew."""
    global _INT_OBJECTS
    if _INT_OBJECTS is None:
        _INT_OBJECTS = np.array(range(I16_MIN, I16_MAX + 1), dtype=object)
    return _INT_OBJECTS
