"""The adapter hil.model_params: a scenario's sections → device_models' SI records, errors → HilError."""

from __future__ import annotations

import ast
import dataclasses
import math
from pathlib import Path

import pytest

from device_models.errors import ModelError
from device_models.params import WorldParams
from hil.errors import HilError
from hil.model_params import fmu_params, model_errors, plant_quantities, world_params
from hil.scenario import FmuSpec, Scenario

ROOT = Path(__file__).resolve().parent.parent


def scenario(**sections) -> Scenario:
    return Scenario(name="t", track={"segments": [{"straight": {"length_mm": 500}}]}, **sections)


def test_the_models_import_nothing_from_hil():
    for package in ("device_models", "firmware_ref"):
        for path in sorted((ROOT / package).glob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                    [node.module or ""] if isinstance(node, ast.ImportFrom) else []
                assert not any(n == "hil" or n.startswith("hil.") for n in names), f"{path.name}:{node.lineno}"


def test_units_are_converted_to_si():
    p = world_params(scenario(robot={"sensor_pitch_mm": 12.0}, sensors={"height_mm": 5.0},
                              noise={"gyro_bias_dps": 180.0, "mag_noise_ut": 2.0}))
    assert isinstance(p, WorldParams) and p.dt_s == 1e-3
    assert p.robot.sensor_pitch_m == 0.012 and p.sensors.height_m == 0.005
    assert p.noise.gyro_bias_rad_s == pytest.approx(math.pi) and p.noise.mag_noise_t == pytest.approx(2e-6)
    assert p.plant.motor.free_speed_rad_s == pytest.approx(3000 * 2 * math.pi / 60)
    assert p.plant.motor.backlash_rad == pytest.approx(math.radians(1.0))
    assert p.plant.earth_field_t == pytest.approx((19.9e-6, 0.0, -45.7e-6))


def test_the_records_are_frozen():
    p = world_params(scenario())
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.plant.mass_kg = 1.0  # type: ignore[misc]


def test_true_wheels_else_nominal_once_for_both_plants():
    nominal = scenario(robot={"wheel_diameter_mm": 60.0, "wheel_base_mm": 150.0})
    true = scenario(robot={"wheel_diameter_mm": 60.0, "wheel_base_mm": 150.0},
                    plant={"true_wheel_diameter_mm": [59.0, 61.0], "true_wheel_base_mm": 152.0})
    for sc, (d_l, d_r, b) in ((nominal, (60.0, 60.0, 150.0)), (true, (59.0, 61.0, 152.0))):
        plant = world_params(sc).plant
        assert (plant.wheel_diameter_left_m, plant.wheel_diameter_right_m, plant.wheel_base_m) == \
            (d_l / 1000, d_r / 1000, b / 1000)
        q = plant_quantities(sc.plant, sc.robot)
        assert (q["wheel_diameter_left_mm"], q["wheel_diameter_right_mm"], q["wheel_base_mm"]) == (d_l, d_r, b)


def test_fmu_parameters_get_the_plants_values():
    sc = scenario(plant={"true_wheel_base_mm": 152.0})
    spec = FmuSpec(path="p.fmu", parameters={"L": "wheel_base_mm", "m": "mass_kg"}, start_values={"k": 2.0})
    p = fmu_params(spec, sc.plant, sc.robot, "/abs/p.fmu", "p.fmu")
    assert p.parameters == {"L": 152.0, "m": sc.plant.mass_kg} and p.start_values == {"k": 2.0}
    assert p.path == "/abs/p.fmu" and p.variables["x_m"] == "x_m" and p.variables["brake"] == "brake"


def test_model_errors_become_one_line_hil_errors():
    with pytest.raises(HilError, match="^bad bar$") as err, model_errors():
        raise ModelError("bad bar")
    assert err.value.__cause__ is None and isinstance(ModelError("x"), ValueError)
