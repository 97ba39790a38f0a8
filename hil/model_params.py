"""The one adapter between the rig and the device models: a scenario's sections → SI parameters.

The device models (``device_models``) read only their own frozen records
(``device_models.params``), in SI; a scenario speaks mm, degrees, rpm, µT, mg.
Here, once, each section is converted, and the plant's values resolved: the true
wheel diameters and base where the scenario gives them, else the robot's nominal
ones, for the Python plant and the FMU's parameters alike.

The models raise ``device_models.errors.ModelError`` (a ``ValueError``); where the rig
builds them (``hil.plant.make_world``) :func:`model_errors` turns it into a
:class:`HilError`, one line for the user (``hil.runner.execute`` does the same for a
plant FMU that fails mid-run).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager

from device_models.errors import ModelError
from device_models.params import (
    BatteryParams,
    FaultParams,
    FmuParams,
    MotorParams,
    NoiseParams,
    PlantParams,
    ReflectanceParams,
    RobotParams,
    TyreParams,
    WorldParams,
)
from hil.errors import HilError
from hil.scenario import (
    PLANT_QUANTITIES,
    BatterySpec,
    FaultSpec,
    FmuSpec,
    MotorSpec,
    NoiseSpec,
    PlantSpec,
    ReflectanceSpec,
    RobotSpec,
    Scenario,
    TyreSpec,
)

MM = 1000.0  # mm per m
UT = 1e6     # µT per T
G0 = 9.80665  # m/s² per g (as the IMU model has it)


@contextmanager
def model_errors() -> Iterator[None]:
    """Re-raise a device model's ``ModelError`` as a ``HilError`` (the same one-line message)."""
    try:
        yield
    except ModelError as err:
        raise HilError(str(err)) from None


def world_params(scenario: Scenario) -> WorldParams:
    """Everything a World reads of a scenario (``device_models.world.World``, ``world_fused.FusedWorld``)."""
    return WorldParams(
        control_rate_hz=float(scenario.run.control_rate_hz),
        line_color=scenario.track.line_color,
        robot=robot_params(scenario.robot),
        plant=plant_params(scenario.plant, scenario.robot),
        sensors=reflectance_params(scenario.sensors),
        noise=noise_params(scenario.noise),
        faults=fault_params(scenario.faults),
    )


def motor_params(spec: MotorSpec) -> MotorParams:
    return MotorParams(
        rated_voltage_v=spec.rated_voltage_v,
        free_speed_rad_s=spec.free_speed_rpm * 2.0 * math.pi / 60.0,
        free_current_a=spec.free_current_a,
        stall_torque_nm=spec.stall_torque_nm,
        stall_current_a=spec.stall_current_a,
        gear_ratio=spec.gear_ratio,
        current_limit_a=spec.current_limit_a,
        rotor_inertia_kgm2=spec.rotor_inertia_kgm2,
        backlash_rad=math.radians(spec.backlash_deg),
    )


def battery_params(spec: BatterySpec) -> BatteryParams:
    return BatteryParams(voltage_v=spec.voltage_v, internal_resistance_ohm=spec.internal_resistance_ohm,
                         adc_divider=spec.adc_divider)


def tyre_params(spec: TyreSpec) -> TyreParams:
    return TyreParams(mu_lateral=spec.mu_lateral, mu_longitudinal=spec.mu_longitudinal)


def true_wheels_mm(plant: PlantSpec, robot: RobotSpec) -> tuple[float, float, float]:
    """(left diameter, right diameter, base) of the plant in mm: the true values, else the nominal ones."""
    d_l, d_r = plant.true_wheel_diameter_mm or (robot.wheel_diameter_mm, robot.wheel_diameter_mm)
    return d_l, d_r, plant.true_wheel_base_mm or robot.wheel_base_mm


def plant_params(plant: PlantSpec, robot: RobotSpec) -> PlantParams:
    d_l, d_r, base = true_wheels_mm(plant, robot)
    return PlantParams(
        mass_kg=plant.mass_kg,
        yaw_inertia_kgm2=plant.yaw_inertia_kgm2,
        wheel_diameter_left_m=d_l / MM,
        wheel_diameter_right_m=d_r / MM,
        wheel_base_m=base / MM,
        wheel_inertia_kgm2=plant.wheel_inertia_kgm2,
        earth_field_t=(plant.earth_field_ut[0] / UT, plant.earth_field_ut[1] / UT, plant.earth_field_ut[2] / UT),
        motor=motor_params(plant.motor),
        battery=battery_params(plant.battery),
        tyre=tyre_params(plant.tyre),
    )


def robot_params(robot: RobotSpec) -> RobotParams:
    return RobotParams(sensor_count=robot.sensor_count, sensor_pitch_m=robot.sensor_pitch_mm / MM,
                       encoder_counts_per_rev=robot.encoder_counts_per_rev)


def reflectance_params(spec: ReflectanceSpec) -> ReflectanceParams:
    return ReflectanceParams(
        footprint_radius_m=spec.footprint_radius_mm / MM,
        height_m=spec.height_mm / MM,
        height_per_offset=spec.height_per_offset_mm,  # mm per mm of offset = m per m
        black_counts=spec.black_counts,
        white_counts=spec.white_counts,
        gain_spread=spec.gain_spread,
        offset_spread_counts=spec.offset_spread_counts,
        ambient_counts=spec.ambient_counts,
    )


def noise_params(spec: NoiseSpec) -> NoiseParams:
    return NoiseParams(
        adc_noise_counts=spec.adc_noise_counts,
        gyro_noise_rad_s_per_rthz=math.radians(spec.gyro_noise_dps_per_rthz),
        gyro_bias_rad_s=math.radians(spec.gyro_bias_dps),
        gyro_scale_error=spec.gyro_scale_error,
        accel_noise_m_s2=spec.accel_noise_mg * 1e-3 * G0,
        mag_noise_t=spec.mag_noise_ut / UT,
    )


def fault_params(spec: FaultSpec) -> FaultParams:
    return FaultParams(encoder_max_count_rate_hz=spec.encoder_max_count_rate_hz, dead_sensor=spec.dead_sensor)


def plant_quantities(plant: PlantSpec, robot: RobotSpec) -> dict[str, float]:
    """The values ``plant.fmu.parameters`` can name (``hil.scenario.PLANT_QUANTITIES``), in the scenario's units."""
    d_l, d_r, base = true_wheels_mm(plant, robot)
    values = {"wheel_diameter_left_mm": d_l, "wheel_diameter_right_mm": d_r, "wheel_base_mm": base}
    for name in PLANT_QUANTITIES:
        if name not in values:  # a field of PlantSpec, dotted into its sections
            section, _, field = name.rpartition(".")
            values[name] = float(getattr(getattr(plant, section) if section else plant, field))
    return values


def fmu_params(spec: FmuSpec, plant: PlantSpec, robot: RobotSpec, path: str, shown: str) -> FmuParams:
    """The FMU of ``plant.fmu`` at ``path`` (resolved by the caller), its parameters' values resolved here."""
    quantities = plant_quantities(plant, robot)
    return FmuParams(
        path=str(path),
        shown=shown,
        variables=spec.variables.model_dump(),
        parameters={name: quantities[q] for name, q in spec.parameters.items()},
        start_values=dict(spec.start_values),
        carry=dict(spec.carry),
        duty_full_scale=spec.duty_full_scale,
    )
