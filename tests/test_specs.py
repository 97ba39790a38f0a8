"""Specs on constructed traces where the answer is known."""

from pathlib import Path

import numpy as np
import pytest

from hil.evaluation import map_to_world, mapping_error_curve
from hil.specs import Verdict, corner_response, profile_violations


def test_clean_corner_passes():
    s = np.linspace(0, 0.6, 601)
    lateral = 0.010 * np.exp(-s / 0.05)  # one-sided decay, no overshoot
    r = corner_response(s, lateral, dead_band=0.002)
    assert r.sign_changes == 0
    assert r.overshoot_m == 0.0
    assert r.settling_m == pytest.approx(0.05 * np.log(5), abs=2e-3)  # 10 mm → 2 mm


def test_known_overshoot_and_oscillation():
    s = np.linspace(0, 0.6, 6001)
    lateral = 0.010 * np.exp(-s / 0.3) * np.cos(2 * np.pi * s / 0.2)  # period 0.2 m
    r = corner_response(s, lateral, dead_band=0.002)
    first_trough = 0.010 * np.exp(-0.1 / 0.3)
    assert r.overshoot_m == pytest.approx(np.max(-lateral), rel=1e-9)
    assert r.overshoot_m == pytest.approx(first_trough, rel=1e-2)
    assert r.sign_changes >= 4
    assert s[r.worst_index] == pytest.approx(0.1, abs=5e-3)


def test_dead_band_ignores_small_chatter():
    s = np.linspace(0, 0.6, 601)
    lateral = 0.001 * np.sin(2 * np.pi * s / 0.05)
    r = corner_response(s, lateral, dead_band=0.002)
    assert r.sign_changes == 0 and r.settling_m == 0.0


def test_mapping_error_of_a_shifted_map_is_the_shift():
    ref_s = np.linspace(0, 2.0, 201)
    ref_xy = np.column_stack((ref_s, np.zeros_like(ref_s)))
    map_s = np.linspace(0, 2.0, 57)
    shifted = np.column_stack((map_s, np.full_like(map_s, 0.007)))
    err = mapping_error_curve(shifted, map_s, ref_xy, ref_s)
    assert np.allclose(err, 0.007)


def test_mapping_error_uses_equal_line_length_not_nearest_point():
    ref_s = np.linspace(0, 2.0, 201)
    ref_xy = np.column_stack((ref_s, np.zeros_like(ref_s)))
    map_s = np.linspace(0, 1.0, 11)
    on_line_but_late = np.column_stack((map_s + 0.02, np.zeros_like(map_s)))  # time-parametrisation error
    err = mapping_error_curve(on_line_but_late, map_s, ref_xy, ref_s)
    assert np.allclose(err, 0.02)


def test_map_to_world_rotates_and_translates():
    xy = map_to_world(np.array([1.0]), np.array([0.0]), (2.0, 3.0, np.pi / 2))
    assert np.allclose(xy, [[2.0, 4.0]])


def test_profile_violations_hand_worked():
    # v = 1 m/s on K = 4 1/m with a_d = 5 → v²K/a = 0.8; accel from 0 to 1 m/s over 0.25 m → v dv/ds = 2 m/s²
    s = np.array([0.0, 0.25, 0.5])
    v = np.array([0.0, 1.0, 1.0])
    k = np.array([0.0, 0.0, 4.0])
    lateral, longitudinal, i = profile_violations(s, v, k, a_corner=5.0, a_long=4.0)
    assert lateral == pytest.approx(0.8)
    assert longitudinal == pytest.approx(0.5)
    assert i == 2


def test_verdict_reads_like_a_measurement():
    v = Verdict("right_angle_oscillation", "overshoot_mm", False, 4.1, 3.0, "mm", 2.35, 4.7)
    assert v.describe() == "right_angle_oscillation.overshoot_mm = 4.1 mm, limit ≤ 3 mm, FAIL at s = 2.35 m"
    laps = Verdict("lap_completed", "laps", True, 1.0, 1.0, "lap", comparator="eq")
    assert laps.describe() == "lap_completed.laps = 1 of 1 laps, limit = 1 lap, PASS"
    na = Verdict("right_angle_oscillation", "overshoot_mm", None, None, 15.0, "mm",
                 detail="the track has no right angle")
    assert na.describe() == "right_angle_oscillation.overshoot_mm: n/a — the track has no right angle"


def _with_firmware(loaded, **settings):
    """``loaded`` with some firmware settings changed."""
    from dataclasses import replace

    fw = loaded.scenario.firmware.model_copy(update=settings)
    return replace(loaded, scenario=loaded.scenario.model_copy(update={"firmware": fw}))


def test_an_unfinished_lap_is_located_where_it_stopped():
    """thesis/velocity-profile at l = 200 mm with the thesis's line PID (no curvature feed-forward):
    the mapping lap finishes, the fast lap leaves the line at the first arc; lap_completed points
    there, not at the mapping lap's end."""
    from hil.runner import execute, expand_runs
    from hil.scenario_loader import load_scenario
    from hil.specs import judge

    scenario = Path(__file__).resolve().parents[1] / "scenarios" / "thesis" / "velocity-profile.yaml"
    outcome = execute(expand_runs(_with_firmware(load_scenario(scenario), curvature_feedforward=False), "ref",
                                  [200.0])[0])
    assert [(lap.phase, lap.stop_reason) for lap in outcome.laps] == [("mapping", "lap_done"), ("fast", "off_line")]
    verdicts, _ = judge(outcome)
    stop = next(v for v in verdicts if v.name == "lap_completed")
    fast = outcome.trace.lap("fast")
    assert (stop.measurement, stop.value, stop.limit, stop.passed) == ("laps", 1.0, 2.0, False)
    assert stop.detail.startswith("the fast lap stopped: off line")
    assert "run.off_line_limit_mm = 60 mm" in stop.detail   # the runner's stop, not stays_on_line's 63.5 mm
    assert stop.where_s_m == pytest.approx(outcome.trace.progress_m[fast][-1])
    assert 0.5 < stop.where_s_m < 0.5 * outcome.track.length_m  # the first arc, not the lap's end
    assert stop.where_t_s == pytest.approx(outcome.laps[-1].t_end_s)


def test_a_lap_cut_short_fails_lap_time_and_has_no_lap_time_metric():
    """default.yaml at l = 50 mm with a fast-lap profile too bold for it (a_d 8, a_w 4 m/s²): the fast
    lap leaves the line at 4.1 m of 9.4 m in 5.2 s, under the 14 s limit; a lap cut short must not
    pass as a fast one, nor compare as faster."""
    from hil.runner import execute, expand_runs
    from hil.scenario_loader import load_scenario
    from hil.specs import judge

    scenario = Path(__file__).resolve().parents[1] / "scenarios" / "default.yaml"
    bold = _with_firmware(load_scenario(scenario), corner_accel_mps2=8.0, max_accel_mps2=4.0)
    outcome = execute(expand_runs(bold, "ref", [50.0], [1])[0])
    assert outcome.laps[-1].phase == "fast" and outcome.laps[-1].stop_reason == "off_line"
    verdicts, metrics = judge(outcome)
    lap_time = next(v for v in verdicts if v.name == "lap_time")
    assert not lap_time.passed and lap_time.value == pytest.approx(outcome.laps[-1].time_s)
    assert lap_time.value < lap_time.limit and lap_time.detail == "the lap did not finish"
    assert metrics["lap_time_s"] is None and metrics["mapping_time_s"] == pytest.approx(outcome.laps[0].time_s)
    stop = next(v for v in verdicts if v.name == "lap_completed")
    assert (stop.comparator, stop.value, stop.limit) == ("eq", 1.0, 2.0)
    assert stop.value_text() == "1 of 2 laps" and stop.detail.startswith("the fast lap stopped: off line, ")


def test_a_firmware_that_stops_itself_ends_the_lap_at_once(tmp_path):
    """run.mode fast alone: the reference firmware has no map, stays put and says so; the lap ends
    then (not at the 20 s time limit) and names the firmware's reason."""
    from hil.runner import FIRMWARE_STOP_CHECK_STEPS, execute, expand_runs
    from hil.scenario_loader import load_scenario
    from hil.specs import judge

    default = Path(__file__).resolve().parents[1] / "scenarios" / "default.yaml"
    (tmp_path / "fast.yaml").write_text(f"extends: {default}\nname: fast-only\nrun: {{mode: fast}}\n")
    outcome = execute(expand_runs(load_scenario(tmp_path / "fast.yaml"))[0])
    (lap,) = outcome.laps
    assert (lap.phase, lap.completed, lap.stop_reason) == ("fast", False, "firmware:no_map")
    assert lap.steps == FIRMWARE_STOP_CHECK_STEPS
    verdicts, metrics = judge(outcome)
    stop = next(v for v in verdicts if v.name == "lap_completed")
    assert stop.detail.startswith("the fast lap stopped: the firmware stopped the robot (no map)")
    # no mapping lap, no map, no profile: those specs are n/a, with the reason, and their metrics null with it
    na = {(v.name, v.detail) for v in verdicts if v.passed is None}
    assert ("mapping_error", "no mapping lap ran") in na and ("map_length_error", "no mapping lap ran") in na
    assert ("velocity_profile", "the firmware planned no fast-lap profile") in na
    assert metrics["mapping_error_mean_mm"] is None and metrics.notes["mapping_error_mean_mm"] == "no mapping lap ran"


# --------------------------------------------------------------------------- right-angle windows
def _track(segments, closed=False):
    from hil.scenario import TrackSpec
    from hil.track_build import build_track

    return build_track(TrackSpec(segments=segments, closed=closed), Path("."))


def test_a_right_angle_window_ends_where_the_curvature_changes():
    from hil.specs import right_angle_windows

    track = _track([{"straight": {"length_mm": 1000}}, {"corner": "right"}, {"straight": {"length_mm": 490}},
                    {"arc": {"radius_mm": 120, "angle_deg": 90}}, {"straight": {"length_mm": 300}},
                    {"corner": "left"}, {"straight": {"length_mm": 100}}, {"corner": "left"},
                    {"straight": {"length_mm": 800}}, {"arc": {"radius_mm": 2000, "angle_deg": 10}},
                    {"straight": {"length_mm": 200}}])
    windows = right_angle_windows(track, window_m=0.6, min_window_m=0.15)
    c1, c2, c3 = track.corners_s
    assert windows[0] == pytest.approx((c1, c1 + 0.490))  # the arc 490 mm after the corner ends it
    assert windows[1] == (pytest.approx(c2), None)        # a corner 100 mm later: too short to judge
    assert windows[2] == pytest.approx((c3, c3 + 0.6))    # 800 mm of straight: the whole window


def test_a_right_angle_window_may_run_over_the_start_line_of_a_closed_course():
    from hil.specs import right_angle_windows

    square = ([{"straight": {"length_mm": 500}}] + [{"corner": "left"}, {"straight": {"length_mm": 1000}}] * 3
              + [{"corner": "left"}, {"straight": {"length_mm": 500}}])
    windows = right_angle_windows(_track(square, closed=True), window_m=0.6, min_window_m=0.15)
    assert [e - c for c, e in windows] == pytest.approx([0.6] * 4)
    c, e = windows[-1]
    assert c == pytest.approx(3.5) and e == pytest.approx(4.1)  # over the start line, into the first straight


def test_right_angle_oscillation_measures_the_corner_not_the_arc_after_it(tmp_path):
    """A right angle followed by an R = 120 mm arc 490 mm later: the verdict is the corner's response
    over those 490 mm; a 600 mm window would also measure the arc."""
    from hil.api import run_plan
    from hil.runner import expand_runs
    from hil.scenario_loader import load_scenario

    base = Path(__file__).resolve().parents[1] / "scenarios" / "base" / "thesis-robot.yaml"
    (tmp_path / "corner-arc.yaml").write_text(f"""
name: corner-then-arc
extends: {base}
track:
  segments:
    - straight: {{length_mm: 1000}}
    - corner: right
    - straight: {{length_mm: 490}}
    - arc: {{radius_mm: 120, angle_deg: 90}}
    - straight: {{length_mm: 1000}}
robot: {{offset_mm: 125}}
run: {{mode: mapping}}
specs:
  right_angle_oscillation: {{window_mm: 600}}
""")
    report = run_plan(expand_runs(load_scenario(tmp_path / "corner-arc.yaml"))[0])
    verdicts = {v.measurement: v for v in report.verdicts if v.name == "right_angle_oscillation"}
    ev = report.evaluation
    (corner,) = ev.corner_s
    spec = report.outcome.plan.loaded.scenario.specs.right_angle_oscillation

    def response(length):
        sel = (ev.lap_s >= corner) & (ev.lap_s <= corner + length)
        return corner_response(ev.lap_s[sel], ev.lap_lateral[sel], spec.dead_band_mm / 1e3)

    corner_only, with_arc = response(0.490), response(0.600)
    assert verdicts["settling_mm"].value == pytest.approx(1e3 * corner_only.settling_m)
    assert verdicts["overshoot_mm"].value == pytest.approx(1e3 * corner_only.overshoot_m)
    assert verdicts["settling_mm"].value < 490.0 and verdicts["settling_mm"].passed
    assert with_arc.settling_m > corner_only.settling_m + 0.05  # the arc would have been measured


def test_right_angle_oscillation_is_not_applicable_without_right_angles():
    from hil.api import run_plan
    from hil.runner import expand_runs
    from hil.scenario_loader import load_scenario

    scenario = Path(__file__).resolve().parents[1] / "scenarios" / "thesis" / "velocity-profile.yaml"
    loaded = load_scenario(scenario)
    assert not len(loaded.track.corners_s) and loaded.scenario.specs.right_angle_oscillation is not None
    report = run_plan(expand_runs(loaded, "ref", [125.0])[0])
    osc = [v for v in report.verdicts if v.name == "right_angle_oscillation"]
    assert len(osc) == 3 and all(v.passed is None and v.detail == "the track has no right angle" for v in osc)
    assert all(v.as_dict()["passed"] is None for v in osc) and report.passed
    assert "n/a" in osc[0].describe() and "PASS" not in osc[0].describe()
