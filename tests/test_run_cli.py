"""``hil run`` end to end, as a user runs it: a subprocess, its exit code, its table, its JSON.

The scenarios under ``tests/data/e2e/`` are a 1.7 m open course (a mapping lap of
~3.5 s simulated, ~0.2 s wall), so every run here is short.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).parent / "data" / "e2e"
SHORT = DATA / "short.yaml"          # passes, one run (l = 125 mm, seed 1)
FAIL = DATA / "short-fail.yaml"      # mapping_error.max_mean_mm = 0.001: fails
BOTH = DATA / "short-both.yaml"      # offsets [100, 150] × seeds 2, mapping + fast lap
PLACED = DATA / "points-placed.yaml"  # the short course placed at (3 m, -2 m) heading north
TIMEOUT_S = 120

RUN_FIELDS = {"scenario", "scenario_file", "target", "firmware", "seed", "offset_mm", "completed", "passed",
              "laps", "specs", "metrics", "metric_notes", "timing", "recording"}
SPEC_FIELDS = {"name", "measurement", "passed", "value", "limit", "unit", "where_s_m", "where_t_s", "detail",
               "comparator"}
LAP_FIELDS = {"phase", "completed", "stop_reason", "detail", "markers_passed", "markers_total", "time_s", "steps"}
METRIC_FIELDS = {"lap_time_s", "mapping_time_s", "mapping_error_mean_mm", "mapping_error_max_mm",
                 "shape_error_mean_mm", "map_length_error_pct", "max_lateral_error_mm", "max_lateral_accel_mps2"}
TIMING_FIELDS = {"sim_time_s", "wall_time_s", "steps", "real_time_factor"}


def hil(*args, cwd: Path) -> subprocess.CompletedProcess:
    """``python -m hil.cli ARGS`` in ``cwd`` (so that default output paths land in a tmp folder)."""
    env = dict(os.environ, COLUMNS="200")
    return subprocess.run([sys.executable, "-m", "hil.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=TIMEOUT_S, env=env)


def read_json(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


# --------------------------------------------------------------------------- verdict table, exit codes
def test_passing_scenario_prints_the_table_and_exits_0(tmp_path):
    r = hil("run", SHORT, "--no-rerun", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "short[l=125mm,seed=1,ref]  PASS" in r.stdout
    for row in ("mapping_error.mean_mm", "mapping_error.max_mm", "shape_error.mean_mm", "map_length_error.pct",
                "stays_on_line.max_lateral_mm"):
        line = next(line for line in r.stdout.splitlines() if row in line)
        assert "PASS" in line and "≤" in line, line
    assert "FAIL" not in r.stdout
    for row in ("right_angle_oscillation.sign_changes", "right_angle_oscillation.settling_mm"):  # no right angle
        line = next(line for line in r.stdout.splitlines() if row in line)
        assert "n/a" in line and "PASS" not in line, line
    assert "right_angle_oscillation: the track has no right angle" in r.stdout
    assert "steps" in r.stdout and "simulated in" in r.stdout
    assert r.stderr == ""


def test_the_installed_console_script_is_the_same_command(tmp_path):
    script = Path(sys.executable).parent / "hil"
    if not script.exists():
        pytest.skip("console script not installed beside the interpreter")
    r = subprocess.run([str(script), "run", str(SHORT), "--no-rerun"], cwd=tmp_path, capture_output=True,
                       text=True, timeout=TIMEOUT_S)
    assert r.returncode == 0, r.stderr
    assert "PASS" in r.stdout


def test_failing_spec_exits_1_and_the_table_says_fail(tmp_path):
    r = hil("run", FAIL, "--no-rerun", cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    assert "short-fail[l=125mm,seed=1,ref]  FAIL" in r.stdout
    line = next(line for line in r.stdout.splitlines() if "mapping_error.mean_mm" in line)
    assert "FAIL" in line and "≤ 0.001 mm" in line
    # the other specs of the same run still pass
    assert "PASS" in next(line for line in r.stdout.splitlines() if "mapping_error.max_mm" in line)
    assert "Traceback" not in r.stderr


def _file(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def _bad_points(tmp_path: Path) -> Path:
    return _file(tmp_path / "bad.csv", "x_mm,y_mm\n0,0\n100,abc\n200,0\n")


# the bad inputs, each through a real subprocess
BAD_INPUT = {
    "missing scenario": (lambda tmp: ["run", tmp / "nowhere.yaml"], "nowhere.yaml"),
    "malformed scenario": (lambda tmp: ["run", Path(__file__).parent / "data" / "bad" / "yaml_syntax.yaml"],
                           "YAML syntax error"),
    "unknown target": (lambda tmp: ["run", SHORT, "--target", "nope"], "unknown target 'nope'"),
    "offset outside the rail": (lambda tmp: ["run", SHORT, "--offset", "500"], "outside the bar's rail"),
    "track missing": (lambda tmp: ["run", SHORT, "--track", tmp / "nowhere.tsv"], "no such file"),
    "track bad point file": (lambda tmp: ["run", SHORT, "--track", _bad_points(tmp)], "bad.csv:3"),
    "seed not a number": (lambda tmp: ["run", SHORT, "--seed", "abc"], "invalid int value: 'abc'"),
}
# more of them, in process (``hil.cli.main``): the same code path without the start-up second each
MORE_BAD_INPUT = {
    "base file": (lambda tmp: ["run", Path(__file__).parents[1] / "scenarios" / "base" / "thesis-robot.yaml"],
                  "base file"),
    "scenario is a folder": (lambda tmp: ["run", tmp], "cannot read"),
    "ref with options": (lambda tmp: ["run", SHORT, "--target", "ref:fast"], "takes no options"),
    "offset below the rail": (lambda tmp: ["run", SHORT, "--offset", "-5"], "outside the bar's rail"),
    "offset nan": (lambda tmp: ["run", SHORT, "--offset", "nan"], "--offset"),
    "offset not a number": (lambda tmp: ["run", SHORT, "--offset", "wide"], "invalid float value"),
    "track unknown kind": (lambda tmp: ["run", SHORT, "--track", _file(tmp / "track.json", "{}")],
                           "neither a scenario"),
    "track empty point file": (lambda tmp: ["run", SHORT, "--track", _file(tmp / "e.csv", "")], "no header"),
    "track of a base file": (lambda tmp: ["run", SHORT, "--track", Path(__file__).parents[1] / "scenarios" / "base"
                                          / "thesis-robot.yaml"], "base file"),
    "seed negative": (lambda tmp: ["run", SHORT, "--seed", "-1"], "--seed"),
    "track of no length": (lambda tmp: ["run", SHORT, "--track", _file(tmp / "dot.csv", "x_mm,y_mm\n0,0\n0.001,0\n")],
                           "dot.csv: the course is 0.001 mm long"),
    "track beyond a km": (lambda tmp: ["run", SHORT, "--track", _file(tmp / "far.csv", "x_mm,y_mm\n0,0\n1e308,0\n")],
                          "far.csv: the course is 1e+302 km long"),
    "rerun and no-rerun": (lambda tmp: ["run", SHORT, "--rerun", tmp / "x.rrd", "--no-rerun"], "not allowed"),
}


def _check_bad(code: int, stdout: str, stderr: str, expected: str) -> None:
    assert code == 2, (stdout, stderr)
    assert "Traceback" not in stderr and "Traceback" not in stdout
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith(("hil: error:", "hil run: error:")), lines[0]
    assert expected in lines[0]
    assert "PASS" not in stdout


def _bad_args(tmp_path: Path, make_args) -> list[str]:
    args = make_args(tmp_path)
    if "--rerun" not in args:
        args.append("--no-rerun")
    return [*map(str, args), "--json", str(tmp_path / "results" / "r.json")]


@pytest.mark.parametrize("case", BAD_INPUT, ids=list(BAD_INPUT))
def test_bad_input_exits_2_with_a_one_line_message(tmp_path, case):
    make_args, expected = BAD_INPUT[case]
    args = _bad_args(tmp_path, make_args)
    before = set(tmp_path.rglob("*"))
    r = hil(*args, cwd=tmp_path)
    _check_bad(r.returncode, r.stdout, r.stderr, expected)
    assert set(tmp_path.rglob("*")) == before  # no results file, no recording, no folder


@pytest.mark.parametrize("case", MORE_BAD_INPUT, ids=list(MORE_BAD_INPUT))
def test_more_bad_input_exits_2_with_a_one_line_message(tmp_path, monkeypatch, capsys, case):
    from hil import cli

    make_args, expected = MORE_BAD_INPUT[case]
    args = _bad_args(tmp_path, make_args)
    monkeypatch.chdir(tmp_path)
    before = set(tmp_path.rglob("*"))
    try:
        code = cli.main(args)
    except SystemExit as exit_:  # argparse
        code = exit_.code
    out = capsys.readouterr()
    _check_bad(code, out.out, out.err, expected)
    assert set(tmp_path.rglob("*")) == before


def test_no_scenario_argument_exits_2_with_one_line(tmp_path):
    r = hil("run", cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr.strip() == "hil run: error: the following arguments are required: scenario"


# --------------------------------------------------------------------------- --json
def _check_run(run: dict) -> None:
    assert RUN_FIELDS <= set(run), RUN_FIELDS - set(run)
    assert set(run["firmware"]) == {"name", "version", "build_id"}
    assert all(isinstance(run["firmware"][k], str) and run["firmware"][k] for k in run["firmware"])
    assert isinstance(run["seed"], int) and isinstance(run["offset_mm"], float)
    assert isinstance(run["completed"], bool) and isinstance(run["passed"], bool)
    assert run["laps"] and all(set(lap) == LAP_FIELDS for lap in run["laps"])
    for lap in run["laps"]:
        assert lap["phase"] in ("mapping", "fast")
        assert lap["stop_reason"] in ("lap_done", "off_line", "wrong_way", "course_order", "time_limit", "interrupted")
        assert lap["time_s"] > 0 and lap["steps"] > 0
        assert isinstance(lap["markers_passed"], int) and isinstance(lap["markers_total"], int)
        assert lap["markers_passed"] == lap["markers_total"] if lap["completed"] else lap["markers_passed"] >= 1
    assert run["specs"]
    for spec in run["specs"]:
        assert set(spec) == SPEC_FIELDS, spec
        assert spec["comparator"] in ("le", "ge", "range", "eq")
        if spec["passed"] is None:  # n/a: the reason, no value
            assert spec["value"] is None and spec["detail"]
        else:
            assert isinstance(spec["passed"], bool) and isinstance(spec["value"], float)
        assert isinstance(spec["limit"], float) and isinstance(spec["unit"], str)
        assert spec["where_s_m"] is None or isinstance(spec["where_s_m"], float)
        assert spec["where_t_s"] is None or isinstance(spec["where_t_s"], float)
    assert METRIC_FIELDS <= set(run["metrics"]), METRIC_FIELDS - set(run["metrics"])
    assert set(run["timing"]) == TIMING_FIELDS
    timing = run["timing"]
    assert isinstance(timing["steps"], int) and timing["steps"] >= sum(lap["steps"] for lap in run["laps"])
    assert timing["sim_time_s"] > 0 and timing["wall_time_s"] > 0 and timing["real_time_factor"] > 0
    assert math.isclose(timing["real_time_factor"], timing["sim_time_s"] / timing["wall_time_s"])
    assert run["passed"] == (run["completed"] and all(s["passed"] is not False for s in run["specs"]))
    assert all(run["metrics"][name] is None for name in run["metric_notes"])


def test_json_has_every_documented_field_and_one_run_per_offset_and_seed(tmp_path):
    out = tmp_path / "deep" / "results.json"
    r = hil("run", BOTH, "--json", out, "--no-rerun", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    doc = read_json(out)
    assert set(doc) == {"format_version", "complete", "runs"}
    assert doc["format_version"] == 1 and doc["complete"] is True
    runs = doc["runs"]
    assert [(run["offset_mm"], run["seed"]) for run in runs] == [(100.0, 1), (100.0, 2), (150.0, 1), (150.0, 2)]
    for run in runs:
        _check_run(run)
        assert run["scenario"] == "short-both" and run["target"] == "ref"
        assert Path(run["scenario_file"]).resolve() == BOTH.resolve()
        assert run["completed"] and run["passed"] and run["recording"] is None
        assert [lap["phase"] for lap in run["laps"]] == ["mapping", "fast"]
        m = run["metrics"]
        assert math.isclose(m["lap_time_s"], run["laps"][1]["time_s"])
        assert math.isclose(m["mapping_time_s"], run["laps"][0]["time_s"])
        assert 0 < m["mapping_error_mean_mm"] <= m["mapping_error_max_mm"] < 50
        assert 0 <= m["shape_error_mean_mm"] < 10 and 0 <= m["map_length_error_pct"] < 3
        assert 0 < m["max_lateral_error_mm"] < 63.5
        names = {(s["name"], s["measurement"]) for s in run["specs"]}
        assert {("mapping_error", "mean_mm"), ("lap_time", "s"), ("velocity_profile", "corner_ratio")} <= names
        spec = {(s["name"], s["measurement"]): s for s in run["specs"]}
        assert math.isclose(spec["mapping_error", "mean_mm"]["value"], m["mapping_error_mean_mm"])
        assert spec["mapping_error", "max_mm"]["where_s_m"] is not None
    assert not list(tmp_path.rglob("*.rrd")) and not (tmp_path / "out").exists()  # --no-rerun: no recording
    # the printed lines agree with the file: one PASS line per passing run (no table: -v gives them), a summary
    lines = r.stdout.splitlines()
    assert [line.split(":")[0] for line in lines if line.startswith("PASS  ")] == [
        f"PASS  l={o} mm, seed {s}" for o in (100, 150) for s in (1, 2)]
    assert "short-both[" not in r.stdout and lines[-1] == "4 runs: 4 passed, 0 failed"
    assert len({json.dumps(run["metrics"], sort_keys=True) for run in runs}) == 4  # every run is its own


def test_offset_and_seed_pick_one_run(tmp_path):
    out = tmp_path / "one.json"
    r = hil("run", BOTH, "--offset", "150", "--seed", "2", "--json", out, "--rerun", tmp_path / "one.rrd",
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    [run] = read_json(out)["runs"]
    assert (run["offset_mm"], run["seed"]) == (150.0, 2)
    # one run: the requested recording file is used as is, without a suffix
    assert [p.name for p in tmp_path.glob("*.rrd")] == ["one.rrd"] and run["recording"] == str(tmp_path / "one.rrd")
    assert r.stdout.count("short-both[") == 1 and "short-both[l=150mm,seed=2,ref]" in r.stdout


def test_offset_alone_keeps_the_scenario_seeds_and_any_offset_on_the_rail_runs(tmp_path):
    out = tmp_path / "r.json"
    r = hil("run", BOTH, "--offset", "80", "--json", out, "--no-rerun", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert [(run["offset_mm"], run["seed"]) for run in read_json(out)["runs"]] == [(80.0, 1), (80.0, 2)]


def test_failing_run_is_in_the_json_with_its_failing_verdict(tmp_path):
    out = tmp_path / "r.json"
    r = hil("run", FAIL, "--json", out, "--no-rerun", cwd=tmp_path)
    assert r.returncode == 1
    doc = read_json(out)
    assert doc["complete"] is True
    [run] = doc["runs"]
    _check_run(run)
    assert run["completed"] is True and run["passed"] is False
    [failed] = [s for s in run["specs"] if s["passed"] is False]
    assert (failed["name"], failed["measurement"], failed["limit"]) == ("mapping_error", "mean_mm", 0.001)
    assert failed["value"] > failed["limit"]


def test_json_overwrites_an_old_results_file_and_leaves_no_temporary_files(tmp_path):
    out = tmp_path / "r.json"
    out.write_text('{\n  "format_version": 1, "complete": false, "runs": []}')  # a results file of an earlier run
    r = hil("run", SHORT, "--json", out, "--no-rerun", cwd=tmp_path)
    assert r.returncode == 0
    assert read_json(out)["complete"] is True
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


@pytest.mark.parametrize("option", ["--json", "--rerun"])
def test_a_file_the_rig_did_not_write_is_not_replaced(tmp_path, option):
    """A mistyped output path (say --json /etc/passwd as root) must not destroy another file."""
    other = tmp_path / "notes.txt"
    other.write_text("someone's notes\n")
    r = hil("run", SHORT, option, other, cwd=tmp_path)
    assert r.returncode == 2 and "simulated" not in r.stdout
    assert r.stderr == f"hil: error: {option}: '{other}' exists and is not a file this rig wrote; not replacing it\n"
    assert other.read_text() == "someone's notes\n"


# --------------------------------------------------------------------------- --track
def _points_csv(path: Path) -> float:
    """A 0.8 m straight east then a 90° left arc of R = 400 mm, from the origin; returns its length (m)."""
    rows = ["x_mm,y_mm"] + [f"{x:.1f},0.0" for x in range(0, 800, 10)]
    for k in range(0, 91):
        a = math.radians(k)
        rows.append(f"{800 + 400 * math.sin(a):.3f},{400 - 400 * math.cos(a):.3f}")
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return 0.8 + 0.4 * math.pi / 2


def test_track_point_file_replaces_the_track_and_the_start_follows_it(tmp_path):
    points = tmp_path / "points.csv"
    length = _points_csv(points)
    own = tmp_path / "own.json"
    assert hil("run", PLACED, "--json", own, "--no-rerun", cwd=tmp_path).returncode == 0
    out = tmp_path / "r.json"
    r = hil("run", PLACED, "--track", points, "--json", out, "--no-rerun", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    [run] = read_json(out)["runs"]
    [own_run] = read_json(own)["runs"]
    # the run drove the new course from its own start (a start pose left at the scenario's
    # placement, 3.6 m away, would stop at once off the line)
    assert run["completed"] and run["laps"][0]["stop_reason"] == "lap_done"
    speed = 0.5
    assert run["laps"][0]["time_s"] == pytest.approx(length / speed, rel=0.1)
    assert own_run["laps"][0]["time_s"] == pytest.approx(1.7 / speed, rel=0.1)
    assert run["metrics"]["mapping_error_mean_mm"] < 50


def test_track_from_another_scenario_file(tmp_path):
    out = tmp_path / "r.json"
    r = hil("run", SHORT, "--track", PLACED, "--json", out, "--no-rerun", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    [run] = read_json(out)["runs"]
    assert run["scenario"] == "short" and run["completed"]


def test_with_track_moves_the_start_pose_to_the_new_track(tmp_path):
    from hil.api import with_track
    from hil.runner import robot_start_pose
    from hil.scenario_loader import load_scenario

    points = tmp_path / "points.csv"
    length = _points_csv(points)
    loaded = load_scenario(PLACED)
    assert loaded.track.start_pose() == pytest.approx((3.0, -2.0, math.pi / 2))
    swapped, _ = with_track(loaded, points)
    assert swapped.track.start_pose() == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    assert swapped.track.length_m == pytest.approx(length, rel=1e-3)
    assert robot_start_pose(swapped.track, 0.125) == pytest.approx((-0.125, 0.0, 0.0), abs=1e-9)
    assert swapped.scenario.track.file is not None and swapped.scenario.track.segments is None
    assert swapped.scenario.robot == loaded.scenario.robot  # only the track changes
    assert loaded.track.start_pose() == pytest.approx((3.0, -2.0, math.pi / 2))  # the original is untouched


# --------------------------------------------------------------------------- determinism
def _metrics_of(tmp_path: Path, name: str, *args) -> dict:
    out = tmp_path / f"{name}.json"
    r = hil("run", BOTH, "--offset", "100", *args, "--json", out, "--no-rerun", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    [run] = read_json(out)["runs"]
    return {k: run[k] for k in ("metrics", "specs", "laps", "completed", "passed")} | {
        "steps": run["timing"]["steps"], "sim_time_s": run["timing"]["sim_time_s"]}


def test_same_seed_in_two_processes_gives_identical_results_and_another_seed_differs(tmp_path):
    a = _metrics_of(tmp_path, "a", "--seed", "5")
    b = _metrics_of(tmp_path, "b", "--seed", "5")
    c = _metrics_of(tmp_path, "c", "--seed", "6")
    assert a == b  # exactly, every float
    assert a["metrics"] != c["metrics"]
    assert a["metrics"]["mapping_error_mean_mm"] != c["metrics"]["mapping_error_mean_mm"]


@pytest.mark.parametrize("bad", ["folder", "under a file"])
def test_unwritable_json_path_is_a_one_line_error_before_any_run(tmp_path, monkeypatch, capsys, bad):
    from hil import cli

    blocker = tmp_path / "blocker"
    if bad == "folder":
        blocker.mkdir()
        target = blocker
    else:
        blocker.write_text("a file, not a folder")
        target = blocker / "sub" / "r.json"
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", str(SHORT), "--json", str(target), "--no-rerun"]) == 2
    out = capsys.readouterr()
    assert out.err.startswith("hil: error: --json:") and len(out.err.strip().splitlines()) == 1
    assert "simulated" not in out.out  # refused before running


def test_with_track_reads_a_robotrace_point_file():
    from hil.api import with_track
    from hil.scenario_loader import load_scenario

    tsv = Path(__file__).parents[1] / "scenarios" / "tracks" / "robotrace" / "2020shorttrack.tsv"
    swapped, note = with_track(load_scenario(PLACED), tsv)
    assert swapped.track.length_m == pytest.approx(10.91, abs=0.01)
    assert swapped.track.start_pose() == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)  # the file's own start
    assert Path(swapped.scenario.track.file) == tsv.resolve()
    assert not swapped.track.closed and note.startswith(f"--track {tsv}: open course (its ends ")


def test_negative_seed_in_a_scenario_is_bad_input(tmp_path):
    scenario = _file(tmp_path / "neg.yaml", f"schema_version: 1\nname: neg\nextends: {SHORT}\nrun: {{seeds: [-1]}}\n")
    r = hil("run", scenario, "--no-rerun", cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr[-500:]


def _loop_csv(path: Path, repeat_first: bool, gap_deg: float = 2.0) -> float:
    """A circle of R = 400 mm from the origin, counter-clockwise, every 2°; returns its length (m)."""
    last = 360 if repeat_first else int(360 - gap_deg)
    rows = ["x_mm,y_mm"] + [f"{400 * math.sin(math.radians(k)):.3f},{400 - 400 * math.cos(math.radians(k)):.3f}"
                            for k in range(0, last + 1, 2)]
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return 2 * math.pi * 0.4


@pytest.mark.parametrize("repeat_first", [True, False], ids=["first point repeated", "open seam"])
def test_track_point_file_of_a_loop_is_found_closed_and_says_so(tmp_path, repeat_first):
    points = tmp_path / "loop.csv"
    length = _loop_csv(points, repeat_first)
    out = tmp_path / "r.json"
    r = hil("run", PLACED, "--track", points, "--json", out, "--no-rerun", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"--track {points}: closed course (its ends " in r.stdout
    [run] = read_json(out)["runs"]
    assert run["completed"] and run["laps"][0]["time_s"] == pytest.approx(length / 0.5, rel=0.1)
    assert run["laps"][0]["markers_total"] == 6  # 0, 0.5 … 2.5 m: the start line is the goal


def test_track_point_file_open_or_closed_as_told(tmp_path):
    points = tmp_path / "points.csv"
    _points_csv(points)
    r = hil("run", PLACED, "--track", points, "--no-rerun", cwd=tmp_path)
    assert f"--track {points}: open course (its ends " in r.stdout
    loop = tmp_path / "loop.csv"
    _loop_csv(loop, True)
    r = hil("run", PLACED, "--track", loop, "--open", "--no-rerun", "--json", tmp_path / "r.json", cwd=tmp_path)
    assert f"--track {loop}: open course (as --open says)" in r.stdout
    assert read_json(tmp_path / "r.json")["runs"][0]["laps"][0]["markers_total"] == 6  # 2.51 m open: 0 … 2.5
    bad = hil("run", PLACED, "--closed", "--no-rerun", cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr == "hil: error: --closed/--open: only with --track FILE\n"


def test_closure_needs_the_ends_together_and_the_direction_running_on():
    from hil.api import closure

    a = np.radians(np.arange(0, 360, 2.0))
    circle = np.column_stack([400 * np.sin(a), 400 - 400 * np.cos(a)])
    assert closure(circle)[0] and closure(np.vstack([circle, circle[:1]]))[0]
    assert not closure(circle[:-20])[0]                      # 40° short of the start: 280 mm apart
    closed, note = closure(np.array([[0, 0], [10, 0], [20, 0], [20, 40], [20, 80], [0, 5]], dtype=float))
    assert not closed and "turning 104.9°" in note              # ends 5 mm apart, but arriving across the start
    assert not closure(circle[:3])[0]                        # too few points to be a loop
