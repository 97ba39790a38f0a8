"""The plant FMU path: the reference FMU built from source, validated, and the same robot as the Python plant.

The reference FMU (``fmu/lf_plant``, C) repeats the Python plant's operations in the same order
in IEEE doubles, so the rig's frames and truth are bit-identical with either plant, and so are
the verdicts and metrics (``docs/fmu.md``, tolerances).
"""

from __future__ import annotations

import functools
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, supported_platforms
from fmpy.validation import validate_fmu
from test_device_fused import commands, same, state

from device_models.fmu_plant import FmuPlant
from device_models.frames import ActuatorFrame
from device_models.world import World
from device_models.world_fused import FusedWorld
from hil.api import run_plan
from hil.commands.fmu import build_fmu
from hil.model_params import fmu_params, world_params
from hil.plant import with_plant
from hil.runner import expand_runs
from hil.scenario import FmuSpec, Scenario, TrackSpec
from hil.scenario_loader import load_scenario
from hil.track_build import build_track

HERE = Path(__file__).parent
ROOT = HERE.parent
SHORT = HERE / "data" / "e2e" / "short.yaml"
DEFAULT = ROOT / "scenarios" / "default.yaml"
# Metrics of a scenario on the Python plant and on the reference FMU: identical as built here; a build that
# rounds differently (fused multiply-adds) moved them by ≤ 2e-12 relative (docs/fmu.md, tolerances)
METRIC_REL_TOL = 1e-9


@functools.cache
def build_reference(folder: Path) -> Path:
    """The reference FMU, built once per test session (``folder`` is the session's base temp dir)."""
    return build_fmu(folder / "fmu" / "lf_plant.fmu")


@pytest.fixture(scope="session")
def reference_fmu(tmp_path_factory) -> Path:
    return build_reference(tmp_path_factory.getbasetemp())


def fmu_world(scenario: Scenario, track, fmu: Path, seed: int, spec: FmuSpec | None = None) -> World:
    params = world_params(scenario)
    plant = FmuPlant(fmu_params(spec or FmuSpec(path=str(fmu)), scenario.plant, scenario.robot, str(fmu), fmu.name),
                     params.dt_s)
    return World(params, track, 0.125, np.random.default_rng(seed), plant=plant)


def run_both(scenario: Scenario, track, fmu: Path, steps: int, seed: int = 3) -> World:
    """test_device_fused's command sequence (reversals, brake, coast, a reset) on FusedWorld and on the FMU world."""
    python = FusedWorld(world_params(scenario), track, 0.125, np.random.default_rng(seed))
    other = fmu_world(scenario, track, fmu, seed)
    assert same(state(python), state(other))
    for k, make in enumerate(commands(np.random.default_rng(seed), steps)):
        if k == 1700:  # carried back near the start: the FMU is reset, the carried state and angles run on
            x, y, th = track.start_pose()
            for w in (python, other):
                w.reset(x - 0.125 * math.cos(th), y - 0.125 * math.sin(th) + 0.004, th + 0.05)
        python.sense()
        other.sense()
        assert same(state(python), state(other)), f"sense() differs at step {k}"
        cmd = make(python.truth.bar_lateral_m)
        python.actuate(cmd)
        other.actuate(cmd)
        assert same(state(python), state(other)), f"actuate() differs at step {k}"
    return other


def run(path: Path, plant: str | None = None, **overrides):
    """Judged runs of a scenario file, optionally with ``--plant``'s override."""
    loaded = load_scenario(path)
    if plant is not None:
        loaded = with_plant(loaded, plant)
    return [run_plan(plan) for plan in expand_runs(loaded, **overrides)]


def assert_same_results(python, fmu) -> None:
    """Same verdicts; metrics within METRIC_REL_TOL."""
    for a, b in zip(python, fmu, strict=True):
        assert [(v.name, v.measurement, v.passed) for v in a.verdicts] == \
               [(v.name, v.measurement, v.passed) for v in b.verdicts]
        assert a.metrics.keys() == b.metrics.keys()
        for key, value in a.metrics.items():
            assert b.metrics[key] == (value if value is None else pytest.approx(value, rel=METRIC_REL_TOL)), key


# --------------------------------------------------------------------------- the build
def test_build_passes_fmpy_validation(reference_fmu):
    assert validate_fmu(str(reference_fmu)) == []
    md = read_model_description(str(reference_fmu))
    assert md.fmiVersion == "2.0" and md.coSimulation is not None and md.modelExchange is None
    assert {"linux64", "c-code"} <= set(supported_platforms(str(reference_fmu)))


def test_hil_fmu_build_command(tmp_path):
    out = tmp_path / "sub" / "plant.fmu"
    done = subprocess.run([sys.executable, "-m", "hil.cli", "fmu", "build", "--out", str(out)], capture_output=True,
                          text=True, timeout=60, cwd=tmp_path, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert done.returncode == 0, done.stderr
    assert f"wrote {out}" in done.stdout and out.is_file()
    assert validate_fmu(str(out)) == []
    assert sorted(p.name for p in out.parent.iterdir()) == ["plant.fmu"]  # no partial file left


def test_hil_fmu_build_to_an_unwritable_place_is_one_line(tmp_path):
    done = subprocess.run([sys.executable, "-m", "hil.cli", "fmu", "build", "--out", "/proc/plant.fmu"],
                          capture_output=True, text=True, timeout=60, cwd=tmp_path,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert done.returncode == 2 and done.stderr.startswith("hil: error: --out: cannot write '/proc/plant.fmu'")
    assert len(done.stderr.strip().splitlines()) == 1


# --------------------------------------------------------------------------- the same robot
def test_default_course_bit_identical(reference_fmu):
    loaded = load_scenario(DEFAULT)
    w = run_both(loaded.scenario, loaded.track, reference_fmu, steps=6000)
    assert w.truth.t_s == pytest.approx(6.0)


@pytest.mark.parametrize("sections", [
    {"plant": {"battery": {"voltage_v": 7.4, "internal_resistance_ohm": 0.4}}},  # battery sag
    {"plant": {"tyre": {"mu_longitudinal": 0.2, "mu_lateral": 0.3}}},           # wheel spin, sliding
    {"plant": {"motor": {"backlash_deg": 0.0}}},                                 # no play
    {"plant": {"true_wheel_diameter_mm": (60.0, 61.0), "true_wheel_base_mm": 152.0}},  # unequal wheels
    {"run": {"control_rate_hz": 200.0}, "plant": {"motor": {"rotor_inertia_kgm2": 1e-9}}},  # substeps
], ids=["battery-sag", "spin-slide", "no-backlash", "unequal-wheels", "substeps"])
def test_plant_variants_bit_identical(sections, reference_fmu):
    segments = [{"straight": {"length_mm": 600}}, {"arc": {"radius_mm": 150, "angle_deg": 270}},
                {"straight": {"length_mm": 600}}, {"corner": "right"}, {"straight": {"length_mm": 500}}]
    scenario = Scenario(name="t", track=TrackSpec(segments=segments), **sections)
    run_both(scenario, build_track(scenario.track, HERE), reference_fmu, steps=2400)


def test_short_scenario_same_verdicts_and_metrics(reference_fmu):
    python, fmu = run(SHORT), run(SHORT, f"fmu:{reference_fmu}")
    assert_same_results(python, fmu)
    assert all(r.passed for r in fmu)
    for name in ("x", "y", "theta", "bar_lateral_m"):  # the whole run, not only its summary
        assert np.array_equal(python[0].outcome.trace.truth[name], fmu[0].outcome.trace.truth[name])


def test_default_scenario_same_verdicts_and_metrics(reference_fmu):
    """Both laps: the robot carried back to the start between them (an FMU reset) changes nothing."""
    assert_same_results(run(DEFAULT), run(DEFAULT, f"fmu:{reference_fmu}"))


def test_same_seed_same_results(reference_fmu):
    a, b = run(SHORT, f"fmu:{reference_fmu}"), run(SHORT, f"fmu:{reference_fmu}")
    assert a[0].metrics == b[0].metrics
    for group in ("truth", "frame", "command"):
        for name, column in getattr(a[0].outcome.trace, group).items():
            assert np.array_equal(column, getattr(b[0].outcome.trace, group)[name]), (group, name)
    assert np.array_equal(a[0].outcome.trace.adc, b[0].outcome.trace.adc)


# --------------------------------------------------------------------------- the scenario and the command line
def test_scenario_path_is_relative_to_the_file_that_wrote_it(reference_fmu, tmp_path):
    """A base file in another folder names the FMU relative to itself, like track.file."""
    (tmp_path / "plants").mkdir()
    (tmp_path / "plants" / "lf_plant.fmu").write_bytes(reference_fmu.read_bytes())
    (tmp_path / "plants" / "base.yaml").write_text(
        f"base: true\nextends: {SHORT}\nplant:\n  kind: fmu\n  fmu: {{path: lf_plant.fmu}}\n", encoding="utf-8")
    (tmp_path / "runs").mkdir()
    scenario = tmp_path / "runs" / "mine.yaml"
    scenario.write_text("name: mine\nextends: ../plants/base.yaml\n", encoding="utf-8")
    cwd = os.getcwd()
    try:
        os.chdir(tmp_path / "runs")  # shown paths relative to the working folder
        fmu = run(Path("mine.yaml"))
    finally:
        os.chdir(cwd)
    assert_same_results(run(SHORT), fmu)


def test_hil_run_plant_option(reference_fmu, tmp_path):
    results = {}
    for plant in ("python", f"fmu:{reference_fmu}"):
        out = tmp_path / f"{plant[:3]}.json"
        done = subprocess.run([sys.executable, "-m", "hil.cli", "run", str(SHORT), "--plant", plant, "--no-rerun",
                               "--json", str(out)], capture_output=True, text=True, timeout=120, cwd=tmp_path,
                              env=dict(os.environ, PYTHONPATH=str(ROOT), COLUMNS="200"))
        assert done.returncode == 0, done.stderr
        results[plant[:3]] = json.loads(out.read_text())["runs"][0]["metrics"]
    assert results["pyt"] == results["fmu"]


def test_hil_sweep_plant_option(reference_fmu, tmp_path):
    metrics = {}
    for plant in ("python", f"fmu:{reference_fmu}"):
        out = tmp_path / f"{plant[:3]}.json"
        done = subprocess.run([sys.executable, "-m", "hil.cli", "sweep", str(SHORT), "--offsets", "100,150",
                               "--seeds", "1", "--plant", plant, "--store", str(tmp_path / plant[:3]),
                               "--no-rerun", "--json", str(out)], capture_output=True, text=True, timeout=120,
                              cwd=tmp_path, env=dict(os.environ, PYTHONPATH=str(ROOT)))
        assert done.returncode == 0, done.stderr
        metrics[plant[:3]] = [run["metrics"] for run in json.loads(out.read_text())["runs"]]
    assert len(metrics["pyt"]) == 2 and metrics["pyt"] == metrics["fmu"]


def test_an_fmu_without_carried_state_keeps_the_angles_running(reference_fmu):
    """No ``carry``: a reset starts the FMU afresh (play centred); the rig keeps the encoder angles continuous."""
    loaded = load_scenario(SHORT)
    spec = FmuSpec(path=str(reference_fmu), carry={})
    w = fmu_world(loaded.scenario, loaded.track, reference_fmu, 1, spec)
    drive = ActuatorFrame(3000, 3000, False)
    for _ in range(300):
        w.sense()
        w.actuate(drive)
    before = (w.truth.wheel_angle_left, w.truth.motor_angle_left, w.encoder_left.value)
    assert before[0] > 1.0 and w.truth.v > 0.1
    w.reset(0.1, 0.2, 0.3)
    assert (w.truth.x, w.truth.y, w.truth.theta, w.truth.v, w.truth.omega) == (0.1, 0.2, 0.3, 0.0, 0.0)
    assert (w.truth.wheel_angle_left, w.truth.motor_angle_left) == pytest.approx(before[:2], abs=1e-12)
    w.sense()
    w.actuate(ActuatorFrame(0, 0, False))  # at rest, coasting: the counter stays where it was
    assert abs(w.encoder_left.value - before[2]) <= 1
    w.sense()
    w.actuate(drive)
    assert w.truth.motor_angle_left > before[1]  # driven on from there, forward


def test_optional_outputs_may_be_left_out(reference_fmu):
    """An FMU without wheel angles, slips, currents, sideways speed, sliding or brake: the rig fills in."""
    loaded = load_scenario(SHORT)
    variables = {name: None for name in ("brake", "wheel_angle_left_rad", "wheel_angle_right_rad", "v_lat_mps",
                                         "sliding", "slip_left_mps", "slip_right_mps", "current_left_a",
                                         "current_right_a")}
    w = fmu_world(loaded.scenario, loaded.track, reference_fmu, 1,
                  FmuSpec(path=str(reference_fmu), variables=variables))
    drive = ActuatorFrame(3000, 2500, True)
    for _ in range(200):
        w.sense()
        w.actuate(drive)
    t = w.truth
    assert t.wheel_angle_left == t.motor_angle_left and t.wheel_angle_right == t.motor_angle_right
    assert (t.slip_lateral, t.sliding, t.slip_left, t.current_left_a) == (0.0, False, 0.0, 0.0)
    assert t.v > 0.1 and t.omega < 0.0  # the left wheel drives harder: a right turn


def test_plant_option_switches_both_ways(reference_fmu, tmp_path):
    """``--plant fmu`` runs a scenario's own FMU where ``kind`` says python; ``--plant python`` the reverse."""
    path = tmp_path / "both.yaml"
    path.write_text(f"name: both\nextends: {SHORT}\nplant:\n  fmu: {{path: {reference_fmu}}}\n", encoding="utf-8")
    loaded = load_scenario(path)
    assert loaded.scenario.plant.kind == "python"
    on = with_plant(loaded, "fmu")
    assert on.scenario.plant.kind == "fmu" and on.scenario.plant.fmu == loaded.scenario.plant.fmu
    assert with_plant(on, "python").scenario.plant.kind == "python"
    assert_same_results(run(SHORT), run(path, "fmu"))


@pytest.mark.parametrize("name, message", [("notes.txt", "is not an .fmu file name"),
                                           ("notes.fmu", "exists and is not a file this rig wrote")])
def test_hil_fmu_build_does_not_replace_another_file(tmp_path, name, message):
    other = tmp_path / name
    other.write_text("someone's notes\n")
    done = subprocess.run([sys.executable, "-m", "hil.cli", "fmu", "build", "--out", str(other)],
                          capture_output=True, text=True, timeout=60, cwd=tmp_path,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert done.returncode == 2 and message in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert other.read_text() == "someone's notes\n"
