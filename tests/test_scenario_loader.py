"""Scenario loading: extends merging, source lines, track paths, the shipped scenarios, the schema file."""

from __future__ import annotations

import json
import math
import re
import typing
from pathlib import Path

import pytest
import yaml
from pydantic import BaseModel

from hil.commands.schema import render
from hil.scenario import Arc, Corner, Scenario, Straight
from hil.scenario_loader import ScenarioError, check_file, load_scenario
from hil.track_build import build_track

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
SHIPPED = sorted(SCENARIOS.glob("*.yaml")) + sorted(SCENARIOS.glob("*/*.yaml"))
ROBOTRACE = sorted((SCENARIOS / "robotrace").glob("*.yaml"))


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def problems(path: Path) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    return [str(p) for p in info.value.problems]


# --------------------------------------------------------------------------- extends
@pytest.fixture
def suite(tmp_path: Path) -> Path:
    """child.yaml → base/middle.yaml → base/root.yaml, with a track file beside the root."""
    write(tmp_path / "base" / "tracks" / "line.tsv", "x_mm\ty_mm\n0\t0\n1000\t0\n")
    write(tmp_path / "base" / "root.yaml", """\
base: true
track:
  file: tracks/line.tsv
robot:
  wheel_diameter_mm: 58
  offset_mm: [50, 100]
run:
  seeds: 3
  mapping_speed_mps: 0.4
""")
    write(tmp_path / "base" / "middle.yaml", """\
base: true
extends: root.yaml
robot:
  wheel_base_mm: 140
plant:
  motor: {gear_ratio: 9.7}
""")
    return write(tmp_path / "child.yaml", """\
name: child
extends: base/middle.yaml
robot:
  offset_mm: 75
run:
  seeds: [4, 5]
""")


def test_extends_merges_mappings_and_replaces_lists(suite: Path) -> None:
    sc = load_scenario(suite).scenario
    assert sc.name == "child" and not sc.base
    assert sc.robot.wheel_diameter_mm == 58 and sc.robot.wheel_base_mm == 140  # from root and middle
    assert sc.robot.offset_mm == 75.0  # a scalar replaces the base's list
    assert sc.run.seeds == [4, 5] and sc.run.mapping_speed_mps == 0.4
    assert sc.plant.motor.gear_ratio == 9.7 and sc.plant.motor.free_speed_rpm == 3000.0


def test_track_file_is_relative_to_the_file_that_names_it(suite: Path) -> None:
    loaded = load_scenario(suite)
    expected = (suite.parent / "base" / "tracks" / "line.tsv").resolve()
    assert Path(loaded.scenario.track.file) == expected and Path(loaded.raw["track"]["file"]).is_absolute()
    assert loaded.path == suite and loaded.base_dir == suite.parent.resolve()


def test_sources_point_into_the_file_that_supplied_each_field(suite: Path) -> None:
    sources = load_scenario(suite).sources
    base = suite.parent / "base"
    assert sources[("robot", "offset_mm")] == (str(suite), 4)
    assert sources[("robot", "wheel_base_mm")] == (str(base / "middle.yaml"), 4)
    assert sources[("track", "file")] == (str(base / "root.yaml"), 3)
    assert ("robot", "offset_mm", 1) not in sources  # the base's list was replaced


def test_problem_lines_point_into_the_base_file(suite: Path) -> None:
    root = suite.parent / "base" / "root.yaml"
    root.write_text(root.read_text().replace("mapping_speed_mps: 0.4", "mapping_speed_mps: -1"))
    write(suite, suite.read_text() + "  calibration_s: x\n")
    assert problems(suite) == [
        f"{root}:9: run.mapping_speed_mps: must be ≥ 0.01 and ≤ 20 m/s, got -1",
        f"{suite}:7: run.calibration_s: expected a number, got 'x'",
    ]


def test_base_file_validates_alone_but_is_not_run(suite: Path) -> None:
    middle = suite.parent / "base" / "middle.yaml"
    assert check_file(middle) is None
    assert problems(middle) == [f"{middle}:1: base: a base file is extended by scenarios, not run"]


def test_base_file_still_rejects_typos(tmp_path: Path) -> None:
    base = write(tmp_path / "b.yaml", "base: true\nrobot:\n  wheel_diamter_mm: 60\n")
    with pytest.raises(ScenarioError) as info:
        check_file(base)
    assert [str(p) for p in info.value.problems] == [
        f"{base}:3: robot.wheel_diamter_mm: unknown key 'wheel_diamter_mm' (typo of 'wheel_diameter_mm'?)"
    ]


def test_self_extends_is_a_cycle(tmp_path: Path) -> None:
    path = write(tmp_path / "self.yaml", "name: s\nextends: ./self.yaml\n")
    assert problems(path) == [f"{path}:2: extends: cycle: self.yaml → self.yaml"]


def test_problems_are_one_line_each(tmp_path: Path) -> None:
    path = write(tmp_path / "many.yaml", "name: 5\ntrack: {segments: []}\nrobot: {offset_mm: [], rail_mm: [9, 1]}")
    assert problems(path) == [
        f"{path}:1: name: expected text, got 5",
        f"{path}:2: track: 'segments' is empty",
        f"{path}:3: robot.rail_mm: must be [min, max] with min < max",
        f"{path}:3: robot.offset_mm: offset list is empty",
    ]


def test_bad_point_file_is_reported_on_the_track_file_line(tmp_path: Path) -> None:
    write(tmp_path / "bad.tsv", "this is\tnot a\tpoint file\n")
    path = write(tmp_path / "s.yaml", "name: s\n\ntrack:\n  file: bad.tsv\n")
    (line,) = problems(path)
    assert line.startswith(f"{path}:4: track.file: ")


# --------------------------------------------------------------------------- shipped scenarios
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: str(p.relative_to(SCENARIOS)))
def test_shipped_scenario_is_valid_and_names_the_schema(path: Path) -> None:
    first = path.read_text().splitlines()[0]
    prefix = "# yaml-language-server: $schema="
    assert first.startswith(prefix)
    assert (path.parent / first[len(prefix):]).resolve() == ROOT / "hil" / "schema" / "scenario.schema.json"
    loaded = check_file(path)
    assert (loaded is None) == (path.parent.name == "base")


def test_default_scenario_is_a_thesis_like_closed_course() -> None:
    sc = load_scenario(SCENARIOS / "default.yaml").scenario
    track, segments = sc.track, sc.track.segments
    arcs = [s.arc for s in segments if isinstance(s, Arc)]
    assert track.closed and track.line_color == "black" and track.background_color == "white"
    assert all(100 <= a.radius_mm <= 400 for a in arcs)
    assert sum(isinstance(s, Corner) for s in segments) >= 2
    assert any(a.angle_deg * b.angle_deg < 0 for a, b in zip(arcs, arcs[1:]))  # S-bends
    turns = [a.angle_deg for a in arcs] + [90.0 if s.corner == "left" else -90.0 for s in segments
                                           if isinstance(s, Corner)]
    assert sum(turns) == 360.0
    length = sum(s.straight.length_mm for s in segments if isinstance(s, Straight)) + sum(
        a.radius_mm * math.radians(abs(a.angle_deg)) for a in arcs)
    assert 8000 <= length <= 12000
    assert sc.robot.offsets_mm == [125.0] and sc.run.seed_list == [1]


def test_default_track_closes_on_its_start() -> None:
    loaded = load_scenario(SCENARIOS / "default.yaml")
    track = build_track(loaded.scenario.track.model_copy(update={"closed": False}), loaded.base_dir)
    assert math.dist(track.xy[0], track.xy[-1]) < 1e-4  # 0.1 mm
    assert 8.0 <= loaded.track.length_m <= 12.0 and loaded.track.closed


@pytest.mark.parametrize("path", ROBOTRACE, ids=lambda p: p.stem)
def test_robotrace_scenarios_use_their_course(path: Path) -> None:
    track = load_scenario(path).scenario.track
    assert Path(track.file) == SCENARIOS / "tracks" / "robotrace" / f"{path.stem}.tsv"
    assert (track.line_color, track.background_color) == ("white", "black")
    assert track.line_width_mm == 19 and not track.closed


def test_robotrace_scenarios_cover_every_course() -> None:
    courses = {p.stem for p in (SCENARIOS / "tracks" / "robotrace").glob("*.tsv")}
    assert len(courses) >= 6 and courses == {p.stem for p in ROBOTRACE}


# --------------------------------------------------------------------------- JSON Schema
def test_committed_json_schema_matches_the_model() -> None:
    committed = (ROOT / "hil" / "schema" / "scenario.schema.json").read_text(encoding="utf-8")
    assert committed == render(), "run `make schema` to regenerate hil/schema/scenario.schema.json"


# --------------------------------------------------------------------------- docs/scenario-format.md
DOC = (ROOT / "docs" / "scenario-format.md").read_text(encoding="utf-8")


def field_names(tp: object) -> set[str]:
    """Every field name of the models in a type, recursively."""
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return set(tp.model_fields).union(*(field_names(f.annotation) for f in tp.model_fields.values()))
    return set().union(*map(field_names, typing.get_args(tp)))


def test_doc_mentions_every_field() -> None:
    assert {name for name in field_names(Scenario) if not re.search(rf"\b{name}\b", DOC)} == set()


def test_doc_full_example_is_the_merged_default_scenario(tmp_path: Path) -> None:
    example = DOC.split("## A full example")[1].split("```yaml\n")[1].split("```")[0]
    documented = load_scenario(write(tmp_path / "example.yaml", example)).scenario
    shipped = load_scenario(SCENARIOS / "default.yaml").scenario
    assert documented.model_dump(exclude={"extends"}) == shipped.model_dump(exclude={"extends"})


@pytest.fixture(scope="module")
def editor_schema():
    """A validator of the committed JSON Schema, as an editor would use it."""
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((ROOT / "hil" / "schema" / "scenario.schema.json").read_text(encoding="utf-8"))
    return jsonschema.Draft202012Validator(schema)


def test_editors_flag_unknown_keys(editor_schema) -> None:
    assert not editor_schema.is_valid({"name": "x", "track": {"file": "t.tsv"}, "robot": {"radius": 1}})
    assert not editor_schema.is_valid({"description": "no name, no track"})


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: str(p.relative_to(SCENARIOS)))
def test_editors_accept_the_shipped_files(path: Path, editor_schema) -> None:
    editor_schema.validate(yaml.safe_load(path.read_text()))
