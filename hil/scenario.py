"""The scenario schema: the single source of truth for scenario files.

Every field carries its unit in its name (``_mm``, ``_deg``, ``_mps``, ``_hz``,
``_s``, ...). Unknown keys are errors. ``hil schema`` writes the JSON Schema
generated from these models to ``hil/schema/scenario.schema.json``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Any, Final, Literal

from pydantic import (
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic import Strict as StrictInput
from pydantic_core import InitErrorDetails, PydanticCustomError

from hil import limits
from hil.field_range import number_text, ranged
from hil.model_base import Strict
from hil.specs import specs_model

SCHEMA_VERSION: Final = 1


def _one_or_list(one: Any, item: Any, max_items: int) -> Any:
    """``one | list[item]``, validated as the branch the input's shape picks (one clear error, not two)."""
    return Annotated[
        Annotated[one, Tag("one")] | Annotated[list[item], Field(max_length=max_items), Tag("list")],
        Discriminator(lambda v: "list" if isinstance(v, list) else "one"),
    ]


Offset = Annotated[float, ranged(0, limits.MAX_OFFSET_MM, lo_open=True)]
if TYPE_CHECKING:  # what the validators below produce
    OffsetOrList = float | list[float]
    SeedsOrList = int | list[int]
else:
    OffsetOrList = _one_or_list(Offset, Offset, limits.MAX_OFFSETS)
    SeedsOrList = _one_or_list(Annotated[int, ranged(1, limits.MAX_SEEDS, kind=int, unit="seeds")],
                               Annotated[int, ranged(0, limits.MAX_SEED, kind=int, unit="")], limits.MAX_SEEDS)


# --------------------------------------------------------------------------- track
class StraightSpec(Strict):
    length_mm: Annotated[float, ranged(limits.MIN_SEGMENT_MM, limits.MAX_COURSE_MM)]


class ArcSpec(Strict):
    radius_mm: Annotated[float, ranged(1, 1e5)]
    angle_deg: Annotated[float, ranged(-360, 360, description="signed turn angle, positive = left (counter-clockwise)")]

    @field_validator("angle_deg")
    @classmethod
    def _nonzero(cls, v: float) -> float:
        if v == 0:
            raise ValueError("must be non-zero and within ±360")
        return v

    @property
    def length_mm(self) -> float:
        return self.radius_mm * math.radians(abs(self.angle_deg))

    @model_validator(mode="after")
    def _long_enough(self) -> ArcSpec:
        if self.length_mm < limits.MIN_SEGMENT_MM:
            raise ValueError(f"the arc is {self.length_mm:.3g} mm long (radius_mm × angle); "
                             f"the shortest segment is {number_text(limits.MIN_SEGMENT_MM)} mm")
        return self


class Straight(Strict):
    straight: StraightSpec


class Arc(Strict):
    arc: ArcSpec


class Corner(Strict):
    corner: Literal["left", "right"] = Field(description="zero-radius right angle")


SEGMENT_KINDS = {"straight": Straight, "arc": Arc, "corner": Corner}


def _segment_kind(value: Any) -> str | None:
    """Tag of a segment: the class named by its only key (``None`` when zero or several)."""
    if isinstance(value, dict):
        kinds = [SEGMENT_KINDS[k].__name__ for k in SEGMENT_KINDS if k in value]
        return kinds[0] if len(kinds) == 1 else None
    return type(value).__name__ if isinstance(value, (Straight, Arc, Corner)) else None


Segment = Annotated[
    Annotated[Straight, Tag("Straight")] | Annotated[Arc, Tag("Arc")] | Annotated[Corner, Tag("Corner")],
    Discriminator(
        _segment_kind,
        custom_error_type="segment_kind",
        custom_error_message="a segment has exactly one key: 'straight', 'arc' or 'corner'",
    ),
]


class StartPose(Strict):
    """Pose of the track's first point in the world frame."""

    x_mm: Annotated[float, ranged(-limits.MAX_COURSE_MM, limits.MAX_COURSE_MM)] = 0.0
    y_mm: Annotated[float, ranged(-limits.MAX_COURSE_MM, limits.MAX_COURSE_MM)] = 0.0
    heading_deg: Annotated[float, ranged(-360, 360)] = 0.0


class TrackSpec(Strict):
    """Inline segments, or a file of centreline points (CSV/TSV, robotrace TSV)."""

    segments: Annotated[list[Segment], Field(max_length=limits.MAX_SEGMENTS)] | None = None
    file: str | None = Field(None, description="path of a point file, relative to the scenario file")
    line_width_mm: Annotated[float, ranged(1, 100)] = 19.0
    line_color: Literal["black", "white"] = "black"
    background_color: Literal["black", "white"] = "white"
    closed: bool = Field(False, description="the course is a loop: the end joins the start")
    start: StartPose = StartPose()
    marker_spacing_mm: Annotated[float, ranged(10, limits.MAX_COURSE_MM)] = 500.0

    @model_validator(mode="after")
    def _one_source(self) -> TrackSpec:
        if self.segments is not None and self.file is not None:
            raise ValueError("give 'segments' or 'file', not both")
        if self.segments is None and self.file is None:
            raise ValueError("give 'segments' (inline) or 'file' (a point file)")
        if self.segments is not None and not self.segments:
            raise ValueError("'segments' is empty")
        if self.line_color == self.background_color:
            raise ValueError("line_color and background_color are the same")
        if self.segments:
            length = self.segments_length_mm()
            if length > limits.MAX_COURSE_MM:
                raise ValueError(f"the course is {length / 1e6:.3g} km long; the limit is "
                                 f"{limits.MAX_COURSE_MM / 1e6:g} km")
            if length < limits.MIN_COURSE_MM:
                raise ValueError(f"the course is {length:.3g} mm long: a lap needs at least "
                                 f"{number_text(limits.MIN_COURSE_MM)} mm of line")
        return self

    def segments_length_mm(self) -> float:
        """Length of the inline course (corners have none); 0 for a point file."""
        return sum(seg.straight.length_mm if isinstance(seg, Straight) else seg.arc.length_mm
                   for seg in self.segments or () if not isinstance(seg, Corner))


# --------------------------------------------------------------------------- robot
# StrictInput: a number, an int or a float; not text, not a Boolean (inside lax tuples too)
RailEnd = Annotated[float, ranged(0, limits.MAX_OFFSET_MM, lo_open=True), StrictInput()]
TrueDiameter = Annotated[float, ranged(1, 500), StrictInput()]
EarthField = Annotated[float, ranged(-200, 200), StrictInput()]
WheelDiameter = Annotated[float, ranged(1, 500)]
WheelBase = Annotated[float, ranged(10, 1000)]


class RobotSpec(Strict):
    """Nominal geometry: what the robot was built to be (the firmware believes it)."""

    wheel_diameter_mm: WheelDiameter = 60.0
    wheel_base_mm: WheelBase = 150.0
    sensor_count: Annotated[int, ranged(3, 32, kind=int, unit="sensors")] = 10
    sensor_pitch_mm: Annotated[float, ranged(0.5, 100)] = 12.0
    rail_mm: tuple[RailEnd, RailEnd] = Field(
        (40.0, 220.0), strict=False, description="range the bar can slide on its rail")
    offset_mm: OffsetOrList = Field(
        125.0, description="sensor-bar offset l ahead of the wheel axis; a list gives one run per offset"
    )
    length_mm: Annotated[float, ranged(10, 2000)] = Field(
        297.0, description="outline length (A4 rule), wheel axis to the rear")
    width_mm: Annotated[float, ranged(10, 2000)] = 210.0
    rear_overhang_mm: Annotated[float, ranged(0, 2000)] = 40.0
    encoder_counts_per_rev: Annotated[int, ranged(1, 10_000_000, kind=int)] = 40960

    @field_validator("rail_mm")
    @classmethod
    def _rail_ordered(cls, v: tuple[float, float]) -> tuple[float, float]:
        if v[0] >= v[1]:
            raise ValueError("must be [min, max] with min < max")
        return v

    @field_validator("offset_mm")
    @classmethod
    def _offsets_on_rail(cls, v: float | list[float], info: ValidationInfo) -> float | list[float]:
        if isinstance(v, list) and not v:
            raise ValueError("offset list is empty")
        if "rail_mm" in info.data:  # absent when rail_mm itself is invalid
            lo, hi = info.data["rail_mm"]
            bad = [off for off in (v if isinstance(v, list) else [v]) if not lo <= off <= hi]
            if bad:
                listed = ", ".join(f"{off:g}" for off in bad)
                raise ValueError(f"offset{'s' if len(bad) > 1 else ''} {listed} mm "
                                 f"{'are' if len(bad) > 1 else 'is'} outside the bar's rail [{lo:g}, {hi:g}] mm")
        return v

    @property
    def offsets_mm(self) -> list[float]:
        return list(self.offset_mm) if isinstance(self.offset_mm, list) else [self.offset_mm]


# --------------------------------------------------------------------------- plant
class MotorSpec(Strict):
    """Pololu 10:1 Micro Metal Gearmotor HPCB 6 V (published figures at 6 V)."""

    rated_voltage_v: Annotated[float, ranged(0.5, 100)] = 6.0
    free_speed_rpm: Annotated[float, ranged(1, 1e6)] = 3000.0
    free_current_a: Annotated[float, ranged(0, 100)] = 0.07
    stall_torque_nm: Annotated[float, ranged(1e-6, 100)] = 0.0155  # 0.16 kg·cm
    stall_current_a: Annotated[float, ranged(1e-3, 1000)] = 1.5
    gear_ratio: Annotated[float, ranged(0.1, 10_000)] = 10.0
    current_limit_a: Annotated[float, ranged(1e-3, 1000)] = 1.5
    rotor_inertia_kgm2: Annotated[float, ranged(1e-12, 1e-2)] = 1.0e-7
    backlash_deg: Annotated[float, ranged(0, 90, description="free play at the wheel")] = 1.0

    @model_validator(mode="after")
    def _free_below_stall(self) -> MotorSpec:
        if self.free_current_a >= self.stall_current_a:
            raise ValueError(f"free_current_a ({self.free_current_a:g} A) must be below "
                             f"stall_current_a ({self.stall_current_a:g} A)")
        return self


class BatterySpec(Strict):
    voltage_v: Annotated[float, ranged(0.5, 100)] = 7.4
    internal_resistance_ohm: Annotated[float, ranged(0, 100)] = 0.0
    adc_divider: Annotated[float, ranged(1, 100, description="battery voltage ÷ the voltage at the ADC pin") ]= 3.0


class TyreSpec(Strict):
    mu_lateral: Annotated[float, ranged(0.01, 5)] = 0.8
    mu_longitudinal: Annotated[float, ranged(0.01, 5)] = 0.9


# the plant values an FMU's parameters can take (``plant.fmu.parameters``): PlantSpec's fields by their
# dotted path, the wheel diameters and base as the plant has them (true, else the robot's nominal values)
PLANT_QUANTITIES = (
    "mass_kg", "yaw_inertia_kgm2", "wheel_inertia_kgm2",
    "wheel_diameter_left_mm", "wheel_diameter_right_mm", "wheel_base_mm",
    "motor.rated_voltage_v", "motor.free_speed_rpm", "motor.free_current_a", "motor.stall_torque_nm",
    "motor.stall_current_a", "motor.gear_ratio", "motor.current_limit_a", "motor.rotor_inertia_kgm2",
    "motor.backlash_deg", "battery.voltage_v", "battery.internal_resistance_ohm",
    "tyre.mu_lateral", "tyre.mu_longitudinal",
)
if TYPE_CHECKING:
    PlantQuantity = str
else:
    PlantQuantity = Literal[PLANT_QUANTITIES]
# state the reference FMU keeps across a reset (variable → its start parameter), like the Python plant
# (wheel angles, gear play, engaged flank ±1/0, last wheel acceleration)
REFERENCE_CARRY = {f"{name}_{side}{unit}": f"{name}_{side}_start{unit}"
                   for name, unit in (("wheel_angle", "_rad"), ("gap", "_rad"), ("engaged", ""), ("alpha", "_radps2"))
                   for side in ("left", "right")}


class FmuVariables(Strict):
    """The FMU's variable for each signal of the plant interface; the defaults are the reference FMU's names.

    Inputs (set every period), outputs (read after every step; null = the FMU has none),
    and the start-pose parameters set at each (re)initialisation.
    """

    duty_left: str = Field("duty_left", description="input: PWM duty, ±duty_full_scale at ±100 %")
    duty_right: str = "duty_right"
    brake: str | None = Field("brake", description="input: terminals shorted at zero duty; null = none")
    x_m: str = Field("x_m", description="output: wheel-axis midpoint in the world frame")
    y_m: str = "y_m"
    theta_rad: str = Field("theta_rad", description="output: heading, CCW from +x, not wrapped")
    v_mps: str = Field("v_mps", description="output: forward speed")
    omega_radps: str = Field("omega_radps", description="output: yaw rate")
    accel_x_mps2: str = Field("accel_x_mps2", description="output: body-frame acceleration (no gravity)")
    accel_y_mps2: str = "accel_y_mps2"
    motor_angle_left_rad: str = Field("motor_angle_left_rad",
                                      description="output: motor angle ÷ gear ratio, what the encoder counts")
    motor_angle_right_rad: str = "motor_angle_right_rad"
    vbat_v: str = Field("vbat_v", description="output: battery terminal voltage")
    wheel_angle_left_rad: str | None = Field("wheel_angle_left_rad", description="output; null = the motor angle")
    wheel_angle_right_rad: str | None = "wheel_angle_right_rad"
    v_lat_mps: str | None = Field("v_lat_mps", description="output: sideways speed; null = 0")
    sliding: str | None = Field("sliding", description="output: lateral friction saturated; null = false")
    slip_left_mps: str | None = Field("slip_left_mps", description="output: rim − ground speed; null = 0")
    slip_right_mps: str | None = "slip_right_mps"
    current_left_a: str | None = Field("current_left_a", description="output: winding current; null = 0")
    current_right_a: str | None = "current_right_a"
    x_start_m: str = Field("x_start_m", description="parameter: start pose, set at each (re)initialisation")
    y_start_m: str = "y_start_m"
    theta_start_rad: str = "theta_start_rad"


class FmuSpec(Strict):
    """A plant FMU (FMI 2.0 co-simulation) in place of the Python plant; docs/fmu.md."""

    path: str = Field(description="the .fmu file, relative to the file that wrote it (like track.file)")
    variables: FmuVariables = FmuVariables()
    parameters: dict[str, PlantQuantity] = Field(
        default_factory=lambda: {q: q for q in PLANT_QUANTITIES},
        description="FMU parameter → the plant value (of this section) it is set to; default: the reference FMU's",
    )
    start_values: dict[str, float] = Field(default_factory=dict, description="FMU parameter → a number")
    carry: dict[str, str] = Field(
        default_factory=lambda: dict(REFERENCE_CARRY),
        description="FMU variable → the start parameter that takes its value at a reset (the robot carried)",
    )
    duty_full_scale: Annotated[float, ranged(0, 1e6, lo_open=True)] = Field(
        1.0, description="the duty inputs' value at 100 % PWM")


class PlantSpec(Strict):
    """True physical values of the emulated robot."""

    kind: Literal["python", "fmu"] = Field("python", description="python: the rig's plant; fmu: plant.fmu")
    fmu: FmuSpec | None = Field(None, description="the plant FMU (used when kind is fmu)")
    mass_kg: Annotated[float, ranged(0.01, 100)] = 0.30
    yaw_inertia_kgm2: Annotated[float, ranged(1e-7, 10)] = 1.2e-3
    true_wheel_diameter_mm: tuple[TrueDiameter, TrueDiameter] | None = Field(
        None, strict=False, description="(left, right) true diameters; null = nominal"
    )
    true_wheel_base_mm: WheelBase | None = Field(None, description="true wheel base; null = nominal")
    wheel_inertia_kgm2: Annotated[float, ranged(1e-10, 1)] = Field(
        8.0e-6, description="one wheel with its tyre (60 mm, ~18 g)")
    earth_field_ut: tuple[EarthField, EarthField, EarthField] = Field(
        (19.9, 0.0, -45.7), strict=False,
        description="geomagnetic field in the world frame (x, y, z up), µT; default Wrocław"
    )
    motor: MotorSpec = MotorSpec()
    battery: BatterySpec = BatterySpec()
    tyre: TyreSpec = TyreSpec()

    @model_validator(mode="after")
    def _fmu_given(self) -> PlantSpec:
        if self.kind == "fmu" and self.fmu is None:
            raise ValueError("kind 'fmu' needs the 'fmu' section (path, variables)")
        return self


# --------------------------------------------------------------------------- sensors and noise
REFERENCE_OFFSET_MM = 125.0  # offset at which the bar sits at ``height_mm``
MAX_FOOTPRINT_MM = 50.0


class ReflectanceSpec(Strict):
    """KTIR0711S reflective opto-sensors read by a 12-bit ADC."""

    footprint_radius_mm: Annotated[float, ranged(0.1, MAX_FOOTPRINT_MM)] = 3.0
    height_mm: Annotated[float, ranged(0.5, 100)] = 5.0
    height_per_offset_mm: Annotated[float, ranged(-0.1, 0.1)] = Field(
        0.003, description="bar height change per mm of offset from 125 mm")
    black_counts: Annotated[float, ranged(0, 4095)] = 3600.0
    white_counts: Annotated[float, ranged(0, 4095)] = 600.0
    gain_spread: Annotated[float, ranged(0, 1)] = 0.05
    offset_spread_counts: Annotated[float, ranged(0, 4095)] = 40.0
    ambient_counts: Annotated[float, ranged(0, 4095)] = 0.0

    def height_at(self, offset_mm: float) -> float:
        """Bar height above the floor (mm) at an offset (as ``device_models.reflectance`` has it)."""
        return self.height_mm + self.height_per_offset_mm * (offset_mm - REFERENCE_OFFSET_MM)


class NoiseSpec(Strict):
    adc_noise_counts: Annotated[float, ranged(0, 4095)] = 8.0
    gyro_noise_dps_per_rthz: Annotated[float, ranged(0, 100)] = 0.03
    gyro_bias_dps: Annotated[float, ranged(-500, 500)] = 0.5
    gyro_scale_error: Annotated[float, ranged(-0.5, 0.5)] = 0.0
    accel_noise_mg: Annotated[float, ranged(0, 1000)] = 2.0
    mag_noise_ut: Annotated[float, ranged(0, 1000)] = 0.5


class FaultSpec(Strict):
    """Faults injected by the rig (device level). Link faults belong to the targets."""

    encoder_max_count_rate_hz: Annotated[float, ranged(1, 1e9)] | None = Field(
        6.5e5, description="pulses beyond this rate are lost (aliasing); null = unlimited"
    )
    dead_sensor: Annotated[int, ranged(0, 31, kind=int, unit="")] | None = Field(
        None, description="index (0-based) of a sensor stuck at white; below robot.sensor_count")
    actuation_latency_steps: Annotated[int, ranged(0, 1000, kind=int)] = 0


# --------------------------------------------------------------------------- firmware
TUNED_GAINS = ("line_kp", "line_ki", "line_kd", "corner_accel_mps2", "max_accel_mps2", "turn_rate_fraction")
Speed = Annotated[float, ranged(0.01, 20)]
LineKp = Annotated[float, ranged(0, 1000)]
LineKi = Annotated[float, ranged(0, 1000)]
LineKd = Annotated[float, ranged(0, 10)]
Accel = Annotated[float, ranged(0.01, 50)]
TurnRateFraction = Annotated[float, ranged(0.01, 1)]


class OffsetGains(Strict):
    """Firmware settings for the runs at one bar offset (``hil tune`` writes them); a field left out
    keeps the firmware section's value."""

    offset_mm: Annotated[float, ranged(0, limits.MAX_OFFSET_MM, lo_open=True,
                                       description="the offset these settings are for, mm")]
    line_kp: LineKp | None = Field(None, description="(m/s)/m at tuned_offset_mm")
    line_ki: LineKi | None = Field(None, description="(m/s)/(m·s)")
    line_kd: LineKd | None = Field(None, description="(m/s)/(m/s)")
    corner_accel_mps2: Accel | None = Field(None, description="a_d,max of eq. 4.1, m/s²")
    max_accel_mps2: Accel | None = Field(None, description="a_w,max of eq. 4.2, m/s²")
    turn_rate_fraction: TurnRateFraction | None = Field(None, description="of line_u_limit / L")


class FirmwareSpec(Strict):
    """Settings of the reference firmware (thesis algorithms, and where beyond them the thesis forms as options)."""

    line_kp: LineKp = Field(7.5, description="(m/s of v_R − v_L) per m of h, at tuned_offset_mm (docs/firmware.md)")
    line_ki: LineKi = Field(0.0, description="(m/s) per (m·s)")
    line_kd: LineKd = Field(0.1, description="(m/s) per (m/s)")
    tuned_offset_mm: Annotated[float, ranged(1, limits.MAX_OFFSET_MM)] = 200.0
    offset_scheduling: bool = True
    wheel_kp: Annotated[float, ranged(0, 10_000)] = Field(60.0, description="V per m/s of wheel-speed error")
    wheel_ki: Annotated[float, ranged(0, 1e6)] = Field(600.0, description="V per m of integrated wheel-speed error")
    speed_window: Annotated[int, ranged(2, 256, kind=int, unit="samples")] = 6
    odometry: Literal["thesis", "midpoint"] = "thesis"
    gyro_heading: bool = False
    corner_accel_mps2: Accel = 5.0
    max_accel_mps2: Accel = Field(2.5, description="a_w,max of eq. 4.2; the default drive reaches ~3 m/s²")
    top_speed_mps: Speed = 2.5
    curvature_window_mm: Annotated[float, ranged(1, 5000)] = 50.0
    profile: Literal["global", "per_corner"] = "global"
    turn_rate_fraction: TurnRateFraction = Field(0.7, description="the profile plans turn rates up to this "
                                                 "fraction of the line loop's limit (docs/firmware.md)")
    line_vertex_at: Literal["darkest", "centroid"] = Field(
        "centroid", description="2.4 fitted around the darkest sensor (thesis) or the one nearest the centroid")
    curvature_feedforward: bool = Field(True, description="fast lap: v·K·L from the map added to the line loop")
    resync_gain: Annotated[float, ranged(0, 1)] = Field(0.2, description="fast lap: heading re-synchronisation on the "
                                      "map per sample; 0 = travelled distance only (thesis)")
    wheel_diameter_mm: WheelDiameter | None = Field(None, description="firmware's constant; null = robot nominal")
    wheel_base_mm: WheelBase | None = Field(None, description="firmware's constant; null = robot nominal")
    gains_by_offset: list[OffsetGains] = Field(
        default_factory=list, max_length=limits.MAX_OFFSETS,
        description="per-offset settings (hil tune), used by the runs at that offset (± 0.5 mm)")

    @field_validator("gains_by_offset")
    @classmethod
    def _one_entry_per_offset(cls, v: list[OffsetGains]) -> list[OffsetGains]:
        offsets = sorted(entry.offset_mm for entry in v)
        twins = [f"{a:g}" for a, b in zip(offsets, offsets[1:]) if b - a <= 1.0]
        if twins:
            raise ValueError(f"two entries for offset {twins[0]} mm (entries must be more than 1 mm apart)")
        return v

    def at_offset(self, offset_mm: float) -> FirmwareSpec:
        """This section with the ``gains_by_offset`` entry for ``offset_mm`` (± 0.5 mm) applied, if any."""
        for entry in self.gains_by_offset:
            if abs(entry.offset_mm - offset_mm) <= 0.5:
                return self.model_copy(update=entry.model_dump(exclude={"offset_mm"}, exclude_none=True))
        return self


# --------------------------------------------------------------------------- run
class RunSpec(Strict):
    mode: Literal["mapping", "fast", "both"] = "mapping"
    control_rate_hz: Annotated[float, ranged(10, 20_000)] = 1000.0
    mapping_speed_mps: Speed = 0.5
    time_limit_s: Annotated[float, ranged(0.1, 36_000, description="per lap")] = 120.0
    off_line_limit_mm: Annotated[float, ranged(1, 1000)] = 60.0
    calibration_s: Annotated[float, ranged(0, 3600)] = 0.2
    seeds: SeedsOrList = Field(1, description="a list of seeds, or a count (seeds 1..N)")
    min_pass_rate: float = Field(
        1.0, ge=0, le=1, description="the scenario passes at an offset when at least this fraction of its seeds pass "
                         "every spec (docs/regression.md)")

    @property
    def seed_list(self) -> list[int]:
        return list(self.seeds) if isinstance(self.seeds, list) else list(range(1, self.seeds + 1))

    @field_validator("seeds")
    @classmethod
    def _seeds_ok(cls, v: list[int] | int) -> list[int] | int:
        if isinstance(v, list) and not v:
            raise ValueError("seed list is empty")
        return v

    @property
    def laps(self) -> int:
        return 2 if self.mode == "both" else 1

    def control_steps(self) -> float:
        """The most control steps one run can take: the calibration and every lap to its time limit."""
        return (self.calibration_s + self.laps * self.time_limit_s) * self.control_rate_hz


# --------------------------------------------------------------------------- specs
if TYPE_CHECKING:  # built from the registry at import: a model of optional spec sections
    SpecsSpec = Strict
else:
    SpecsSpec = specs_model(__name__)  # a section per registered spec (hil/specs.py; plugins: hil/spec_registry.py)


# --------------------------------------------------------------------------- scenario
def _base_needs_less(schema: dict[str, Any]) -> None:
    """JSON Schema: a base file (``base: true``) need not give a name or a track, and a
    file that ``extends`` another may take its track from there (editors see one file)."""
    schema.pop("required")
    is_base = {"properties": {"base": {"const": True}}, "required": ["base"]}
    schema["allOf"] = [
        {"if": is_base, "else": {"required": ["name"]}},
        {"if": {"anyOf": [is_base, {"required": ["extends"]}]}, "else": {"required": ["track"]}},
    ]


class Scenario(Strict):
    """One scenario file (after ``extends`` has been merged)."""

    model_config = ConfigDict(json_schema_extra=_base_needs_less)

    schema_version: Literal[1] = SCHEMA_VERSION
    name: str
    description: str = ""
    extends: str | None = Field(None, description="base file (path relative to this one) that this file overrides")
    base: bool = Field(
        False, description="a base file of shared defaults: may omit name and track, is not run; not inherited"
    )
    track: TrackSpec
    robot: RobotSpec = RobotSpec()
    plant: PlantSpec = PlantSpec()
    sensors: ReflectanceSpec = ReflectanceSpec()
    noise: NoiseSpec = NoiseSpec()
    faults: FaultSpec = FaultSpec()
    firmware: FirmwareSpec = FirmwareSpec()
    run: RunSpec = RunSpec()
    specs: SpecsSpec = SpecsSpec()

    # whole-scenario rules, checked here so that no run finds them
    @model_validator(mode="after")
    def _across_sections(self) -> Scenario:
        problems = [*self._bar_problems(), *self._fault_problems(), *self._work_problems()]
        if problems:  # each on the field it is about (a ValidationError keeps its locations)
            raise ValidationError.from_exception_data(type(self).__name__, [
                InitErrorDetails(type=PydanticCustomError("scenario_rule", "{text}", {"text": text}), loc=loc,
                                 input=None) for loc, text in problems])
        return self

    def _bar_problems(self):
        """The bar's height and footprint at each end of the rail (they are linear in the offset, and every
        offset a run may take, ``--offset`` too, is on the rail)."""
        s = self.sensors
        for offset in self.robot.rail_mm:
            height = s.height_at(offset)
            if height < MIN_HEIGHT_MM:
                yield ("sensors", "height_per_offset_mm"), (
                    f"the bar is {height:.3g} mm above the floor at offset {offset:g} mm (height_mm + "
                    f"height_per_offset_mm × (offset − {REFERENCE_OFFSET_MM:g} mm), at an end of the rail); it "
                    f"must be at least "
                    f"{MIN_HEIGHT_MM:g} mm")
                return
            radius = s.footprint_radius_mm * height / s.height_mm
            if radius > MAX_FOOTPRINT_MM:
                yield ("sensors", "footprint_radius_mm"), (
                    f"the footprint is {radius:.3g} mm in radius at offset {offset:g} mm (footprint_radius_mm × "
                    f"height ÷ height_mm, at an end of the rail); the limit is {MAX_FOOTPRINT_MM:g} mm")
                return

    def _fault_problems(self):
        dead, count = self.faults.dead_sensor, self.robot.sensor_count
        if dead is not None and dead >= count:
            yield ("faults", "dead_sensor"), (f"{dead} is not a sensor index: robot.sensor_count is {count}, "
                                              f"so 0..{count - 1}")

    def _work_problems(self):
        run = self.run
        steps = run.control_steps()
        where = ("run", "calibration_s" if run.calibration_s > run.laps * run.time_limit_s else "time_limit_s")
        formula = f"(calibration_s + {run.laps} lap{'s' * (run.laps > 1)} × time_limit_s) × control_rate_hz"
        if steps > limits.MAX_RUN_STEPS:
            yield where, (f"this run would take {_count_text(steps)} control steps ({formula}); "
                          f"the limit is {_count_text(limits.MAX_RUN_STEPS)}")
        course_m = self.track.segments_length_mm() / 1e3
        memory = limits.run_bytes(steps, self.robot.sensor_count, course_m)
        if memory > limits.MAX_RUN_BYTES and steps <= limits.MAX_RUN_STEPS:  # one problem, not two
            yield where, (f"this run would need about {memory / 2**30:.1f} GiB of memory "
                          f"({_count_text(steps)} control steps with {self.robot.sensor_count} sensors"
                          + (f", a {course_m:.0f} m course" if course_m else "")
                          + f"); the limit is {limits.MAX_RUN_BYTES / 2**30:g} GiB")
        runs = len(self.robot.offsets_mm) * len(run.seed_list)
        if runs > limits.MAX_RUNS:
            yield ("run", "seeds"), (f"this scenario asks for {runs} runs (robot.offset_mm × run.seeds); "
                                     f"the limit is {limits.MAX_RUNS}")
        if self.plant.kind == "python":
            substeps = plant_substeps(self.plant.motor, run.control_rate_hz)
            if substeps > limits.MAX_SUBSTEPS:
                yield ("plant", "motor", "rotor_inertia_kgm2"), (
                    f"the motor model would need {_count_text(substeps)} substeps per control period at "
                    f"{run.control_rate_hz:g} Hz (a rotor this light, rotor_inertia_kgm2 × gear_ratio², spins up "
                    f"too fast to integrate); the limit is {limits.MAX_SUBSTEPS}")


MIN_HEIGHT_MM = 0.1


def plant_substeps(motor: MotorSpec, control_rate_hz: float) -> int:
    """Plant substeps per control period of the Python plant (``device_models.plant.substeps``)."""
    from device_models.motor import MotorConstants
    from device_models.plant import substeps
    from hil.model_params import motor_params

    return substeps(MotorConstants(motor_params(motor)), 1.0 / control_rate_hz)


_count_text = limits.count_text
