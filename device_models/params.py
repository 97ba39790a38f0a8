"""The device models' parameters: plain, frozen records in SI units (m, rad, s, kg, A, V, T).

The models read only these (and a built track), so they run without the rig: the rig's
adapter ``hil/model_params.py`` builds them from a scenario (mm → m, degrees → rad, ...)
and resolves there, once, which value the plant has (a true value, else the nominal one).
Counts (ADC, encoder) are the sensors' own integers; ``*_hz`` rates are per second.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class MotorParams:
    """A DC gearmotor from its published figures at the rated voltage (speeds and torques at the output shaft)."""

    rated_voltage_v: float
    free_speed_rad_s: float  # at the wheel shaft
    free_current_a: float
    stall_torque_nm: float  # at the wheel shaft
    stall_current_a: float
    gear_ratio: float
    current_limit_a: float  # the driver's limit
    rotor_inertia_kgm2: float  # at the motor shaft (before the gearbox)
    backlash_rad: float  # free play at the wheel


@dataclass(frozen=True, slots=True)
class BatteryParams:
    voltage_v: float  # open circuit
    internal_resistance_ohm: float
    adc_divider: float  # battery voltage ÷ the voltage at the ADC pin


@dataclass(frozen=True, slots=True)
class TyreParams:
    mu_lateral: float
    mu_longitudinal: float


@dataclass(frozen=True, slots=True)
class PlantParams:
    """The true physical values of the robot the plant moves (the wheels as they are, not as nominal)."""

    mass_kg: float
    yaw_inertia_kgm2: float
    wheel_diameter_left_m: float
    wheel_diameter_right_m: float
    wheel_base_m: float
    wheel_inertia_kgm2: float  # one wheel with its tyre
    earth_field_t: tuple[float, float, float]  # world frame (x, y, z up)
    motor: MotorParams
    battery: BatteryParams
    tyre: TyreParams


@dataclass(frozen=True, slots=True)
class RobotParams:
    """What the sensors need of the robot's build: the bar's sensors and the encoders."""

    sensor_count: int
    sensor_pitch_m: float
    encoder_counts_per_rev: int  # per wheel turn, counted on the motor shaft


@dataclass(frozen=True, slots=True)
class ReflectanceParams:
    """The reflectance sensors: footprint, height, and the readings over black and white (ADC counts)."""

    footprint_radius_m: float  # at ``height_m``
    height_m: float  # at the reference offset
    height_per_offset: float  # bar height change per unit of offset (m/m)
    black_counts: float
    white_counts: float
    gain_spread: float  # per-sensor gain ~ 1 + gain_spread·N(0, 1)
    offset_spread_counts: float  # per-sensor offset ~ offset_spread·N(0, 1)
    ambient_counts: float


@dataclass(frozen=True, slots=True)
class NoiseParams:
    adc_noise_counts: float
    gyro_noise_rad_s_per_rthz: float
    gyro_bias_rad_s: float
    gyro_scale_error: float
    accel_noise_m_s2: float
    mag_noise_t: float


@dataclass(frozen=True, slots=True)
class FaultParams:
    encoder_max_count_rate_hz: float | None  # None: no count-rate limit
    dead_sensor: int | None  # a sensor index stuck at white


@dataclass(frozen=True, slots=True)
class WorldParams:
    """Everything the World reads besides the track, the bar offset and the random stream."""

    control_rate_hz: float
    line_color: str  # "black" or "white"
    robot: RobotParams
    plant: PlantParams
    sensors: ReflectanceParams
    noise: NoiseParams
    faults: FaultParams

    @property
    def dt_s(self) -> float:
        """The control period."""
        return 1.0 / self.control_rate_hz


@dataclass(frozen=True, slots=True)
class FmuParams:
    """A plant FMU and how the rig talks to it (``docs/fmu.md``).

    ``variables``: interface field (``x_m``, ``duty_left``, ...) → the FMU's variable (None: unmapped);
    ``parameters``: FMU parameter → the value the plant has (resolved by the rig);
    ``start_values``: FMU parameter → a number; ``carry``: FMU variable → the parameter it restarts from.
    ``shown``: how errors name the FMU (the path as the user wrote it).
    """

    path: str
    shown: str
    variables: Mapping[str, str | None]
    parameters: Mapping[str, float] = field(default_factory=dict)
    start_values: Mapping[str, float] = field(default_factory=dict)
    carry: Mapping[str, str] = field(default_factory=dict)
    duty_full_scale: float = 1.0
