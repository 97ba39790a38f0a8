"""The Rerun recording of a run, written from constructed outcomes and read back."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from collections import Counter
from dataclasses import fields
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from rerun.chunk import RrdReader

from hil.evaluation import RunEvaluation
from hil.recording import POSE_DECIMATION, recording_id, write_recording
from hil.scenario import Scenario
from hil.specs import Verdict
from hil.trace import COMMAND_FIELDS, FRAME_FIELDS, PHASES, TELEMETRY_FIELDS, TRUTH_FIELDS, Trace

RADIUS_M = 0.6
CALIBRATION_STEPS = 200


def synthetic_outcome(mapping_steps: int = 1500, fast_steps: int = 800, *, seed: int = 1,
                      interrupted: bool = False):
    """A run on a circle: calibration, a mapping lap and a fast lap, with a noisy firmware map.

    ``interrupted`` keeps only the calibration and drops the laps and the map.
    """
    scenario = Scenario.model_validate({
        "name": "synthetic_circle",
        "track": {"segments": [{"arc": {"radius_mm": 1e3 * RADIUS_M, "angle_deg": 360}}], "closed": True},
    })
    rng = np.random.default_rng(seed)
    length = 2 * math.pi * RADIUS_M
    a = np.linspace(0.0, 2 * math.pi, 721)
    track = SimpleNamespace(xy=_on_circle(a, 0.0), s=RADIUS_M * a, length_m=length, closed=True,
                            line_width_m=0.019, markers_s=np.arange(0.5, length, 0.5), corners_s=np.zeros(0))
    if interrupted:
        mapping_steps = fast_steps = 0
    phases = [("calibrate", CALIBRATION_STEPS, 0.0), ("mapping", mapping_steps, length), ("fast", fast_steps, length)]
    trace = _trace([(p, n, d) for p, n, d in phases if n], rng)
    laps = [] if interrupted else [
        SimpleNamespace(phase=p, completed=True, stop_reason="lap_done", time_s=n / 1e3, steps=n, t_end_s=0.0,
                        markers_passed=len(track.markers_s), markers_total=len(track.markers_s), detail="")
        for p, n, _ in phases[1:]]
    plan = SimpleNamespace(loaded=SimpleNamespace(scenario=scenario), offset_mm=125.0, seed=seed, target="ref",
                           label=f"synthetic_circle[l=125mm,seed={seed},ref]")
    outcome = SimpleNamespace(plan=plan, track=track, trace=trace, laps=laps, start_pose=(0.0, 0.0, 0.0),
                              identity=SimpleNamespace(name="ref", version="0.0", build_id="test"), wall_time_s=0.5,
                              interrupted=interrupted, completed=not interrupted)
    return outcome, _evaluation(trace, track, with_map=not interrupted, rng=rng)


def _on_circle(a: np.ndarray, lateral: np.ndarray | float) -> np.ndarray:
    r = RADIUS_M - lateral  # + lateral = to the left = towards the centre on a left turn
    return np.column_stack((r * np.sin(a), RADIUS_M - r * np.cos(a)))


def _trace(phases, rng) -> Trace:
    phase = np.concatenate([np.full(n, PHASES.index(p), np.int8) for p, n, _ in phases])
    progress = np.concatenate([np.linspace(0.0, dist, n) for _, n, dist in phases])
    n = phase.size
    t = np.arange(n) / 1e3
    a = progress / RADIUS_M
    lateral = 0.004 * np.sin(2 * np.pi * progress / 0.7)
    bar = _on_circle(a, lateral)
    theta = a + 0.02 * np.cos(2 * np.pi * progress / 0.7)
    axis = bar - 0.125 * np.column_stack((np.cos(theta), np.sin(theta)))
    v = np.concatenate([np.full(n, dist / max(n, 1) * 1e3) for _, n, dist in phases])
    sensor_lateral = lateral[:, None] + (np.arange(10) - 4.5) * 0.012
    adc = (600 + 3000 * np.exp(-(sensor_lateral / 0.012) ** 2) + rng.normal(0, 8, (n, 10))).clip(0, 4095)
    truth = dict.fromkeys(TRUTH_FIELDS, np.zeros(n)) | {
        "t_s": t, "x": axis[:, 0], "y": axis[:, 1], "theta": theta, "v": v, "omega": v / RADIUS_M,
        "bar_lateral_m": lateral, "s_m": progress}
    telemetry = dict.fromkeys(TELEMETRY_FIELDS, np.zeros(n)) | {
        "h_m": -lateral + rng.normal(0, 5e-4, n), "v_est_left_mps": 0.9 * v, "v_est_right_mps": 1.1 * v,
        "v_target_left_mps": 0.9 * v, "v_target_right_mps": 1.1 * v}
    command = dict.fromkeys(COMMAND_FIELDS, np.zeros(n)) | {"duty_left": 3000 * v, "duty_right": 3300 * v}
    return Trace(step=np.arange(n), phase=phase, truth=truth, frame=dict.fromkeys(FRAME_FIELDS, np.zeros(n)),
                 progress_m=progress, adc=adc.astype(np.uint16), sensor_lateral_m=sensor_lateral,
                 gyro=np.zeros((n, 3), np.int16), command=command, telemetry=telemetry)


def _evaluation(trace: Trace, track, with_map: bool, rng) -> RunEvaluation:
    sel = trace.lap("mapping")
    map_xy = map_s = map_t = err = None
    profile = None
    if with_map:
        step = np.flatnonzero(sel)[::20]
        map_s = trace.progress_m[step] * 1.01
        map_t = trace.truth["t_s"][step]
        map_xy = _on_circle(map_s / RADIUS_M, rng.normal(0, 0.003, step.size))
        err = np.hypot(*(map_xy - _on_circle(map_s / RADIUS_M, 0.0)).T)
        s = np.linspace(0.0, track.length_m, 200)
        profile = {"s": s, "v": 1.0 + 0.2 * np.cos(s), "k": np.full(s.size, 1 / RADIUS_M)}
    values = dict(
        lap_s=trace.progress_m[sel], lap_t=trace.truth["t_s"][sel], lap_lateral=trace.truth["bar_lateral_m"][sel],
        corner_s=np.zeros(0), progress_m=float(trace.progress_m[sel][-1]) if sel.any() else 0.0,
        max_lateral_m=0.004, max_lateral_s=0.175, max_lateral_t=0.5, bar_half_width_m=0.0635,
        outline_half_width_m=0.105, lap_time_s=0.8, mapping_time_s=1.5 if with_map else None,
        map_xy=map_xy, map_s=map_s, map_t=map_t, mapping_error=err, shape_error=None if err is None else 0.5 * err,
        map_length_error_pct=1.0 if with_map else None, profile=profile,
        max_lateral_accel_mps2=1.7, max_lateral_accel_s=0.3, notes={})
    # fields the recording does not read stay None
    return RunEvaluation(**{f.name: values.get(f.name) for f in fields(RunEvaluation)})


VERDICTS = [Verdict("mapping_error", "mean_mm", True, 2.1, 50.0, "mm"),
            Verdict("stays_on_line", "max_lateral_mm", False, 71.0, 63.5, "mm", 0.175, 0.5),
            Verdict("right_angle_oscillation", "settling_mm", None, None, 500.0, "mm",
                    detail="the track has no right angle")]


def _chunks(path: Path):
    return RrdReader(path).stream().to_chunks()


def _rows(chunks) -> Counter:
    rows = Counter()
    for c in chunks:
        if not c.is_static:
            rows[c.entity_path] += c.num_rows
    return rows


def test_recording_holds_every_stream_with_one_row_per_step(tmp_path):
    outcome, ev = synthetic_outcome()
    n = len(outcome.trace)
    path = write_recording(outcome, ev, VERDICTS, tmp_path / "deep" / "run.rrd")
    assert path == tmp_path / "deep" / "run.rrd" and path.exists()
    assert not list(path.parent.glob("*.part"))
    chunks = _chunks(path)
    rows = _rows(chunks)
    for entity in ("/plots/line", "/plots/speed/v_mps", "/plots/wheel_speed", "/plots/pwm", "/plots/adc"):
        assert rows[entity] == n, entity
    assert rows["/world/robot"] == math.ceil(n / POSE_DECIMATION)
    assert rows["/world/robot/sensors"] == math.ceil(n / POSE_DECIMATION)
    assert rows["/plots/mapping"] == ev.map_s.size
    fast = np.count_nonzero(outcome.trace.lap("fast"))
    assert rows["/plots/profile/v_planned_mps"] == ev.profile["s"].size + fast  # the plan, and at progress
    assert rows["/plots/speed/v_planned_mps"] == fast
    static = {c.entity_path for c in chunks if c.is_static}
    assert {"/world", "/world/track/centreline", "/world/track/markers", "/world/map/mapped_line",
            "/world/path/wheel_axis", "/world/path/sensor_bar", "/world/robot/outline", "/verdicts"} <= static
    timelines = {name for c in chunks for name in c.timeline_names}
    assert {"sim_time", "step", "arc_length_mm"} <= timelines
    by_entity = {c.entity_path: c for c in chunks if not c.is_static}
    assert set(by_entity["/plots/adc"].timeline_names) == {"sim_time", "step"}


def test_scalar_values_and_times_round_trip(tmp_path):
    outcome, ev = synthetic_outcome(300, 200)
    path = write_recording(outcome, ev, VERDICTS, tmp_path / "run.rrd")
    chunk = next(c for c in _chunks(path) if c.entity_path == "/plots/line" and not c.is_static)
    batch = chunk.to_record_batch()
    names = batch.schema.names
    scalars = batch.column(next(i for i, name in enumerate(names) if name.endswith("Scalars:scalars")))
    values = np.array(scalars.to_pylist())
    assert values.shape == (len(outcome.trace), 2)
    assert np.allclose(values[:, 0], 1e3 * outcome.trace.telemetry["h_m"])  # mm, one sign for both
    assert np.allclose(values[:, 1], -1e3 * outcome.trace.truth["bar_lateral_m"])
    assert np.array_equal(batch.column(names.index("step")).to_numpy(), outcome.trace.step)
    sim_time = batch.column(names.index("sim_time")).cast("int64").to_numpy()
    assert np.allclose(sim_time * 1e-9, outcome.trace.truth["t_s"])


def test_file_has_one_recording_with_a_deterministic_id_and_a_blueprint(tmp_path):
    a, ev_a = synthetic_outcome(200, 100, seed=1)
    b, ev_b = synthetic_outcome(200, 100, seed=2)
    pa = write_recording(a, ev_a, VERDICTS, tmp_path / "a.rrd")
    pb = write_recording(b, ev_b, VERDICTS, tmp_path / "b.rrd")
    for path, outcome in ((pa, a), (pb, b)):
        reader = RrdReader(path)
        [entry] = reader.recordings()
        assert entry.application_id == "lf-hil"
        assert entry.recording_id == recording_id(outcome.plan)
        assert reader.blueprints()
        assert "plots" in reader.store().summary()  # the footer (chunk manifest) was written
    assert recording_id(a.plan) != recording_id(b.plan)
    assert recording_id(a.plan) == recording_id(synthetic_outcome(10, 10, seed=1)[0].plan)


def test_interrupted_run_without_laps_or_map(tmp_path):
    outcome, ev = synthetic_outcome(interrupted=True)
    path = write_recording(outcome, ev, [], tmp_path / "interrupted.rrd")
    chunks = _chunks(path)
    entities = {c.entity_path for c in chunks}
    assert _rows(chunks)["/plots/line"] == CALIBRATION_STEPS
    assert not {"/world/map/mapped_line", "/plots/mapping", "/world/path/wheel_axis"} & entities
    assert "/verdicts" in entities


def test_empty_trace_without_evaluation(tmp_path):
    outcome, _ = synthetic_outcome(interrupted=True)
    outcome.trace = _empty_trace()
    path = write_recording(outcome, None, [], tmp_path / "empty.rrd")
    assert {"/world/track/centreline", "/verdicts"} <= {c.entity_path for c in _chunks(path)}


def _empty_trace() -> Trace:
    z = np.zeros(0)
    return Trace(step=np.arange(0), phase=np.zeros(0, np.int8), truth=dict.fromkeys(TRUTH_FIELDS, z),
                 frame=dict.fromkeys(FRAME_FIELDS, z), progress_m=z, adc=np.zeros((0, 10), np.uint16),
                 sensor_lateral_m=np.zeros((0, 10)), gyro=np.zeros((0, 3), np.int16),
                 command=dict.fromkeys(COMMAND_FIELDS, z), telemetry=dict.fromkeys(TELEMETRY_FIELDS, z))


def test_verdict_table_is_in_the_text_document(tmp_path):
    outcome, ev = synthetic_outcome(200, 100)
    path = write_recording(outcome, ev, VERDICTS, tmp_path / "run.rrd")
    chunk = next(c for c in _chunks(path) if c.entity_path == "/verdicts")
    text = str(chunk.to_record_batch().to_pylist())
    assert "stays_on_line" in text and "**✘ FAIL**" in text and "mapping_error_mean_mm" in text
    assert "- n/a: right_angle_oscillation (settling_mm) — the track has no right angle" in text
    assert "| right_angle_oscillation" not in text  # n/a is a line under the table, not a row


def _rerun_cli() -> str | None:
    return shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")


@pytest.mark.skipif(_rerun_cli() is None, reason="rerun CLI not installed")
def test_rrd_verify_accepts_the_file(tmp_path):
    outcome, ev = synthetic_outcome(300, 200)
    path = write_recording(outcome, ev, VERDICTS, tmp_path / "run.rrd")
    result = subprocess.run([_rerun_cli(), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr


def test_real_short_run_end_to_end(tmp_path):
    runner = pytest.importorskip("hil.runner", reason="the runner's parts are not all in yet",
                                 exc_type=ImportError)
    import yaml

    from hil.evaluation import evaluate
    from hil.scenario_loader import load_scenario
    from hil.specs import judge

    scenario_file = tmp_path / "short.yaml"
    scenario_file.write_text(yaml.safe_dump({
        "schema_version": 1,
        "name": "short_recording_e2e",
        "track": {"segments": [{"straight": {"length_mm": 600}}, {"arc": {"radius_mm": 300, "angle_deg": 90}},
                               {"straight": {"length_mm": 400}}]},
        "run": {"mode": "both", "time_limit_s": 10},
        "specs": {"mapping_error": {}, "stays_on_line": {}},
    }))
    outcome = runner.execute(runner.RunPlan(load_scenario(scenario_file), 125.0, 1))
    verdicts, _ = judge(outcome)
    path = write_recording(outcome, evaluate(outcome), verdicts, tmp_path / "e2e.rrd")
    rows = _rows(_chunks(path))
    assert rows["/plots/adc"] == rows["/plots/line"] == len(outcome.trace) > 0
    assert rows["/world/robot"] == math.ceil(len(outcome.trace) / POSE_DECIMATION)


# --------------------------------------------------------------------------- what a person sees (issue 19)
def _failing(outcome):
    """The synthetic run with its fast lap stopped off the line at its last step."""
    fast = outcome.laps[1]
    fast.completed, fast.stop_reason = False, "off_line"
    fast.t_end_s = float(outcome.trace.truth["t_s"][-1])
    stop = Verdict("lap_completed", "laps", False, 1.0, 2.0, "lap", 3.5, fast.t_end_s, comparator="eq",
                   detail="the fast lap stopped: off line")
    return outcome, [*VERDICTS, stop]


def _text(chunks, entity: str) -> str:
    return str(next(c for c in chunks if c.entity_path == entity).to_record_batch().to_pylist())


def _blueprint(path: Path) -> dict[str, dict[str, str]]:
    """Blueprint entity → {component: its values as text} (times as raw integers)."""
    reader = RrdReader(path)
    [entry] = reader.blueprints()
    out: dict[str, dict[str, str]] = {}
    for c in reader.stream(store=entry).to_chunks():
        batch = c.to_record_batch()
        out.setdefault(c.entity_path, {}).update(
            {n: str(batch.column(i).to_pylist()) for i, n in enumerate(batch.schema.names) if ":" in n})
    return out


def test_verdicts_are_headed_by_pass_or_fail_with_the_failures_first(tmp_path):
    outcome, ev = synthetic_outcome(200, 100)
    passed = [v for v in VERDICTS if not v.failed]
    text = _text(_chunks(write_recording(outcome, ev, passed, tmp_path / "pass.rrd")), "/verdicts")
    assert "# ✔ PASS — 1 of 1 specs passed" in text and "FAIL" not in text
    outcome, verdicts = _failing(outcome)
    text = _text(_chunks(write_recording(outcome, ev, verdicts, tmp_path / "fail.rrd")), "/verdicts")
    assert "# ✘ FAIL — 2 of 3 specs failed" in text
    assert "**✘ fast lap stopped: off line at s = " in text
    rows = [line for line in text.split("\\n") if line.startswith("| ")][1:]  # the verdict table, header dropped
    results = [row.split("|")[1].strip() for row in rows if row.split("|")[1].strip() in ("**✘ FAIL**", "PASS", "n/a")]
    assert results == ["**✘ FAIL**", "**✘ FAIL**", "PASS"]  # failures first, n/a under the table


def test_a_failing_run_marks_where_its_lap_stopped_on_the_map_and_the_timeline(tmp_path):
    outcome, ev = synthetic_outcome(300, 200)
    chunks = _chunks(write_recording(outcome, ev, VERDICTS, tmp_path / "pass.rrd"))
    entities = {c.entity_path for c in chunks}
    # the stays_on_line failure of VERDICTS points to s = 0.175 m, t = 0.5 s
    assert {"/world/failures", "/events", "/plots/line/failure"} <= entities
    outcome, ev = synthetic_outcome(300, 200)
    passed = [v for v in VERDICTS if not v.failed]
    assert not {"/world/failures", "/events"} & {c.entity_path for c in _chunks(
        write_recording(outcome, ev, passed, tmp_path / "clean.rrd"))}

    outcome, verdicts = _failing(outcome)
    path = write_recording(outcome, ev, verdicts, tmp_path / "fail.rrd")
    chunks = _chunks(path)
    assert "fast lap: off line" in _text(chunks, "/world/failures")
    events = next(c for c in chunks if c.entity_path == "/events")
    assert {"sim_time", "step"} <= set(events.timeline_names) and events.num_rows == 2  # the lap, the spec
    assert "ERROR" in str(events.to_record_batch().to_pylist())
    rows = _rows(chunks)
    assert rows["/plots/line/failure"] == rows["/plots/speed/failure"] == 2
    time_panel = _blueprint(path)["/time_panel"]
    assert "'max': 500000000" in time_panel["TimePanelBlueprint:time_selection"]  # up to the first failure, 0.5 s


def test_planned_profile_is_on_the_measured_speeds_timeline(tmp_path):
    outcome, ev = synthetic_outcome(300, 200)
    chunks = _chunks(write_recording(outcome, ev, VERDICTS, tmp_path / "run.rrd"))
    planned = [set(c.timeline_names) for c in chunks if c.entity_path == "/plots/profile/v_planned_mps"
               and not c.is_static]
    measured = next(set(c.timeline_names) for c in chunks if c.entity_path == "/plots/profile/v_measured_mps"
                    and not c.is_static)
    assert measured == {"sim_time", "step", "arc_length_mm"}
    assert {"arc_length_mm"} in planned and {"sim_time", "step"} in planned  # both curves on either timeline


def test_lengths_are_plotted_in_mm_and_the_legends_do_not_cover_the_plots(tmp_path):
    outcome, ev = synthetic_outcome(300, 200)
    path = write_recording(outcome, ev, VERDICTS, tmp_path / "run.rrd")
    chunk = next(c for c in _chunks(path) if c.entity_path == "/plots/mapping" and not c.is_static)
    batch = chunk.to_record_batch()
    scalars = np.array(batch.column(next(i for i, n in enumerate(batch.schema.names)
                                         if n.endswith("Scalars:scalars"))).to_pylist())
    assert np.allclose(scalars[:, 0], 1e3 * ev.mapping_error)
    bp = _blueprint(path)
    views = {e: f for e, f in bp.items() if "TimeSeries" in f.get("ViewBlueprint:class_identifier", "")}
    assert len(views) == 8
    for entity, fields_ in views.items():
        assert bp[f"{entity}/PlotLegend"]["PlotLegend:visible"] == "[[False]]", fields_  # names in the title
    names = {f["ViewBlueprint:display_name"] for f in views.values()}
    assert any("Line position, mm" in n for n in names) and any("Mapping error, mm" in n for n in names)
    line = next(e for e, f in views.items() if "Line position" in f["ViewBlueprint:display_name"])
    assert bp[f"{line}/ScalarAxis"]["ScalarAxis:range"] == "[[[-68.5, 68.5]]]"  # the bar's ends ± 5 mm
    assert bp["/time_panel"]["TimePanelBlueprint:state"] == "[[2]]"  # collapsed: the play bar only
    legend = _text(_chunks(path), "/world/legend")
    for name in ("centreline", "firmware map", "wheel axis, mapping lap", "sensor bar, fast lap"):
        assert name in legend
