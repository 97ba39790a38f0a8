"""One Rerun recording (``.rrd``) per run, written from the finished outcome.

Everything is sent in columns (``send_columns``) after the run, never from the
control loop. Coordinates are SI in the world frame; the map view flips the
y axis once (a static transform on ``world``) because Rerun's 2D views draw
y downwards. Timelines: ``sim_time`` (duration, s), ``step`` (sequence) and
``arc_length_mm`` (sequence, mm along the line) for the curves against arc length.
Lengths in the plots are in mm; speeds in m/s.

Entity paths:
- ``world/track/centreline`` (the reference line, drawn at the tape's width),
  ``world/track/markers`` (a dot on the line) and ``world/track/marker_labels`` (their arc lengths,
  set off the line outwards), ``world/legend`` (a dot and a name per colour, under the track),
  ``world/map/mapped_line`` (firmware map, world frame), ``world/path/wheel_axis`` and
  ``world/path/sensor_bar`` (one strip per lap, one colour family each), ``world/failures`` (a red
  dot where a lap stopped or a failed spec points to), ``world/robot`` (pose, every
  ``POSE_DECIMATION`` steps) with ``outline``, ``wheel_axis`` and ``sensors`` (coloured by their
  ADC reading) in the body frame;
- ``plots/line`` (firmware h and the truth in the same sign, mm) with ``plots/line/bar_ends`` (± the
  bar's half width), ``plots/speed/v_mps``, ``plots/speed/v_planned_mps`` (fast lap),
  ``plots/wheel_speed`` (left/right estimated/target), ``plots/pwm`` (left/right, %), ``plots/adc`` (one
  instance per sensor): one row per step, one named series per instance; ``plots/line/failure`` and
  ``plots/speed/failure`` (a red cross at each failure's time) and ``events`` (a text log line each);
- ``plots/mapping`` (mapping and shape error, mm; also on ``sim_time`` at the time each point was
  mapped), ``plots/mapping_bound`` (actual error of each measured map sample and its eq. 3.24
  bound ξ_l, mm; ``hil.mapping_bound``) and ``plots/profile/{v_planned_mps,v_measured_mps}``: both
  against ``arc_length_mm`` and against ``sim_time`` (the plan at the fast lap's progress);
- ``verdicts``: the PASS/FAIL headline, what failed and where, the verdict table with failures first.

The blueprint hides the plot legends (they covered small plots' data): each view's title names its
series by colour. The time panel is collapsed to its play bar; on a failing run it selects the second
before the first failure.
"""

from __future__ import annotations

import os
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from device_models.frames import ADC_MAX, DUTY_MAX

APP_ID = "lf-hil"
POSE_DECIMATION = 10
MAP_ORIGIN = "world"

# one colour family per path, a lighter and a darker shade per lap; none of them grey or orange
TRACK_COLOR = (150, 150, 150)
MAP_COLOR = (255, 140, 0)
LAP_COLORS = {"mapping": (70, 150, 255), "fast": (170, 90, 255)}      # wheel axis: blue / violet
BAR_COLORS = {"mapping": (40, 210, 110), "fast": (215, 225, 40)}      # sensor bar: green / yellow
OUTLINE_COLOR = (255, 220, 0)
FAIL_COLOR = (255, 40, 40)
TRUTH_COLOR, FW_COLOR = (80, 160, 255), (255, 140, 0)
PATH_RADIUS = rr.components.Radius.ui_points(1.5)  # paths stay visible at any zoom
MARKER_LABEL_OFFSET = 0.06                           # marker labels this far off the line, × the track's span
LEGEND = (("centreline (tape width)", TRACK_COLOR), ("firmware map", MAP_COLOR),
          ("wheel axis, mapping lap", LAP_COLORS["mapping"]), ("wheel axis, fast lap", LAP_COLORS["fast"]),
          ("sensor bar, mapping lap", BAR_COLORS["mapping"]), ("sensor bar, fast lap", BAR_COLORS["fast"]),
          ("✗ where a lap stopped or a spec failed", FAIL_COLOR))


def write_recording(outcome, evaluation, verdicts, path: Path) -> Path:
    """Write the run's ``.rrd`` to ``path`` and return the path.

    ``evaluation`` may be ``None`` (nothing to evaluate); the file appears only
    once complete (written beside it as ``.part``, then renamed).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    part = path.with_name(path.name + ".part")
    rec = rr.RecordingStream(APP_ID, recording_id=recording_id(outcome.plan))
    try:  # Ctrl-C anywhere in here, the final flush and rename included, leaves no .part behind
        fails = failures(outcome, verdicts)
        half = getattr(evaluation, "bar_half_width_m", None)
        rec.save(part, default_blueprint=blueprint(fails, None if half is None else 1e3 * half))
        _log_run(rec, outcome, evaluation, verdicts, fails)
        rec.flush()
        rec.disconnect()
        os.replace(part, path)
    except BaseException:
        try:
            rec.disconnect()
        finally:
            part.unlink(missing_ok=True)
        raise
    return path


def _log_run(rec, outcome, evaluation, verdicts, fails) -> None:
    trace, plan = outcome.trace, outcome.plan
    rec.send_recording_name(plan.label)
    _log_track(rec, outcome.track)
    _log_paths(rec, trace, plan.offset_mm / 1e3)
    _log_robot(rec, trace, plan.loaded.scenario.robot, plan.offset_mm / 1e3)
    _log_signals(rec, trace)
    if evaluation is not None:
        _log_map(rec, trace, evaluation)
        _log_bound(rec, trace, evaluation)
        _log_profile(rec, trace, evaluation)
    _log_failures(rec, trace, fails)
    if evaluation is not None and len(trace):
        _log_bar_ends(rec, trace, evaluation.bar_half_width_m)
    rec.log("verdicts", rr.TextDocument(verdict_markdown(outcome, evaluation, verdicts),
                                        media_type=rr.MediaType.MARKDOWN), static=True)


def recording_id(plan) -> str:
    """Deterministic id: the same plan gives the same recording, different plans never mix."""
    return str(uuid.uuid5(uuid.NAMESPACE_URL, f"{APP_ID}:{plan.label}"))


def blueprint(fails: list[Failure] | None = None, bar_half_mm: float | None = None) -> rrb.Blueprint:
    """Map over verdicts | signals against time | curves against arc length; a collapsed time panel.

    Legends are hidden (they covered the data of small plots): each view's title names its series
    by colour. On a failing run the time panel selects the last second before the first failure.
    """
    def ts(name: str, origin: str, **kw) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(name=name, origin=origin, plot_legend=rrb.PlotLegend(visible=False), **kw)

    line_axis = None if bar_half_mm is None else rrb.ScalarAxis(range=(-bar_half_mm - 5.0, bar_half_mm + 5.0))
    times = [f.t_s for f in fails or [] if f.t_s is not None]
    selection = None
    if times:
        t = min(times)
        selection = rrb.components.AbsoluteTimeRange(min=int(max(t - 1.0, 0.0) * 1e9), max=int(t * 1e9))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(name="Map (world frame, y up) · legend below the track", origin="/",
                                  contents=f"/{MAP_ORIGIN}/**"),
                rrb.TextDocumentView(name="Verdicts (failures first)", origin="verdicts"),
                row_shares=[1, 1],
            ),
            rrb.Vertical(
                ts("Line position, mm: orange h, blue truth, grey bar ends", "plots/line",
                   axis_y=line_axis),
                ts("Speed, m/s · blue measured · orange planned", "plots/speed"),
                ts("Wheel speed, m/s · green left · violet right · pale target", "plots/wheel_speed"),
                ts("PWM duty, % · green left · violet right", "plots/pwm"),
                row_shares=[4, 2, 2, 2],  # the line plot tall enough for a tick every 10 mm
            ),
            rrb.Vertical(
                ts("Mapping error, mm · orange equal length · blue shape", "plots/mapping"),
                ts("Map error vs bound ξ_l (3.24), mm · orange error · red bound", "plots/mapping_bound"),
                ts("Velocity profile, m/s · orange planned · blue measured", "plots/profile"),
                ts("ADC counts · sensor 0 blue … last sensor red", "plots/adc"),
            ),
            column_shares=[4, 3, 3],
        ),
        rrb.TimePanel(timeline="sim_time", state="collapsed", time_selection=selection),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )


@dataclass(frozen=True)
class Failure:
    """Where a lap stopped or a failed spec points to: text, time, line arc length, world position."""

    label: str  # short, for the map
    text: str   # what and where, for the verdicts and the events log
    t_s: float | None
    s_m: float | None
    xy: tuple[float, float] | None


def failures(outcome, verdicts) -> list[Failure]:
    """Every lap that did not finish (at its robot's last bar position) and every failed spec with a
    place (at the bar at its time, else on the line at its arc length); ``lap_completed`` is the lap's."""
    trace, track = outcome.trace, outcome.track
    offset_m = outcome.plan.offset_mm / 1e3
    out = []
    for lap in outcome.laps:
        idx = np.flatnonzero(trace.lap(lap.phase)) if len(trace) else np.zeros(0, int)
        if lap.completed or idx.size == 0:
            continue
        k = int(idx[-1])
        s = float(trace.progress_m[k])
        out.append(Failure(f"✘ {lap.phase} lap: {lap.stop_reason.replace('_', ' ')}",
                           f"{lap.phase} lap stopped: {lap.stop_reason.replace('_', ' ')} at s = {s:.2f} m, "
                           f"t = {lap.t_end_s:.2f} s", float(lap.t_end_s), s, _bar_xy(trace, k, offset_m)))
    for v in verdicts:
        if not v.failed or v.name == "lap_completed" or (v.where_s_m is None and v.where_t_s is None):
            continue
        xy = None
        if v.where_t_s is not None and len(trace):
            k = int(np.clip(np.searchsorted(trace.truth["t_s"], v.where_t_s), 0, len(trace) - 1))
            xy = _bar_xy(trace, k, offset_m)
        elif v.where_s_m is not None and len(track.s):
            xy = (float(np.interp(v.where_s_m, track.s, track.xy[:, 0])),
                  float(np.interp(v.where_s_m, track.s, track.xy[:, 1])))
        where = ", ".join(w for w in (_opt(v.where_s_m, ".2f", "s = {} m"), _opt(v.where_t_s, ".2f", "t = {} s")) if w)
        out.append(Failure(f"✘ {v.name}", f"{v.name}.{v.measurement} = {v.value_text()} ({v.limit_text()}) at {where}",
                           v.where_t_s, v.where_s_m, xy))
    return out


def _bar_xy(trace, k: int, offset_m: float) -> tuple[float, float]:
    th = trace.truth["theta"][k]
    return (float(trace.truth["x"][k] + offset_m * np.cos(th)), float(trace.truth["y"][k] + offset_m * np.sin(th)))


# --------------------------------------------------------------------------- helpers
def _step_indexes(trace, sel=slice(None)) -> list[rr.TimeColumn]:
    return [rr.TimeColumn("sim_time", duration=trace.truth["t_s"][sel]),
            rr.TimeColumn("step", sequence=trace.step[sel])]


def _arc_index(s_m: np.ndarray) -> rr.TimeColumn:
    return rr.TimeColumn("arc_length_mm", sequence=np.round(np.asarray(s_m) * 1e3).astype(np.int64))


def _series(rec, path: str, indexes, values, name: str, color) -> None:
    """One scalar series, one row per index value."""
    _plot(rec, path, indexes, np.asarray(values, float)[:, None], [name], [color])


def _plot(rec, path: str, indexes, values: np.ndarray, names, colors) -> None:
    """``values`` (rows, series): one row per index value, one instance (named series) per column."""
    rows, width = values.shape
    scalars = rr.Scalars.columns(scalars=np.asarray(values, float).reshape(-1))
    rec.log(path, rr.SeriesLines(names=names, colors=colors), static=True)
    rr.send_columns(path, indexes=indexes, recording=rec,
                    columns=scalars if width == 1 else scalars.partition(np.full(rows, width)))


def _steps_at(trace, phase: str, t_s: np.ndarray) -> np.ndarray:
    """Step numbers of the times ``t_s`` within one lap (the latest step not after each time)."""
    idx = np.flatnonzero(trace.lap(phase))
    if idx.size == 0:
        return np.zeros(len(t_s), dtype=np.int64)
    k = np.searchsorted(trace.truth["t_s"][idx], t_s, side="right") - 1
    return trace.step[idx[np.clip(k, 0, idx.size - 1)]]


# --------------------------------------------------------------------------- world
def _log_track(rec, track) -> None:
    """The centreline at tape width, a dot per marker with its label beside the line (outwards), the legend."""
    rec.log(MAP_ORIGIN, rr.Transform3D(mat3x3=np.diag([1.0, -1.0, 1.0])), static=True)  # y up on screen
    rec.log("world/track/centreline", rr.LineStrips2D([track.xy], radii=track.line_width_m / 2.0,
                                                      colors=TRACK_COLOR, draw_order=10.0), static=True)
    xy = np.asarray(track.xy, float)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    span = float(max(hi - lo)) or 1.0
    markers_s = np.asarray(track.markers_s, float)
    if markers_s.size:
        at, outward = _outward(track, markers_s)
        rec.log("world/track/markers", rr.Points2D(at, radii=rr.components.Radius.ui_points(2.5),
                                                   colors=(255, 255, 255), draw_order=11.0), static=True)
        rec.log("world/track/marker_labels", rr.Points2D(
            at + MARKER_LABEL_OFFSET * span * outward, radii=rr.components.Radius.ui_points(0.5),
            colors=(170, 170, 170), labels=[f"{s:g} m" for s in markers_s], show_labels=True, draw_order=12.0),
            static=True)
    _log_legend(rec, lo, hi, span)


def _outward(track, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points of the centreline at arc lengths ``s`` and unit normals there pointing away from its middle."""
    xy = np.asarray(track.xy, float)
    at = np.column_stack((np.interp(s, track.s, xy[:, 0]), np.interp(s, track.s, xy[:, 1])))
    d = np.gradient(xy, axis=0)
    tangent = np.column_stack((np.interp(s, track.s, d[:, 0]), np.interp(s, track.s, d[:, 1])))
    normal = np.column_stack((-tangent[:, 1], tangent[:, 0]))
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
    side = np.sign(np.sum(normal * (at - xy.mean(axis=0)), axis=1))
    return at, normal * np.where(side == 0, 1.0, side)[:, None]


def _log_legend(rec, lo: np.ndarray, hi: np.ndarray, span: float) -> None:
    """Coloured dots with their names in two columns under the track: what each colour on the map is."""
    n = len(LEGEND)
    col, row = np.arange(n) % 2, np.arange(n) // 2
    x = lo[0] + (hi[0] - lo[0]) * np.where(col == 0, 0.2, 0.7)
    y = lo[1] - 0.12 * span - 0.07 * span * row
    rec.log("world/legend", rr.Points2D(np.column_stack((x, y)), radii=rr.components.Radius.ui_points(6.0),
                                        colors=[c for _, c in LEGEND], labels=[t for t, _ in LEGEND],
                                        show_labels=True, draw_order=70.0), static=True)
    # an invisible point a row lower: the view's fit (to points, not labels) keeps the last labels inside
    rec.log("world/legend/fit", rr.Points2D([(x[0], y[-1] - 0.07 * span)], radii=0.0, colors=(0, 0, 0, 0)),
            static=True)


def _log_paths(rec, trace, offset_m: float) -> None:
    """True wheel-axis and sensor-bar paths, one strip per driven lap, each named."""
    x, y, th = trace.truth["x"], trace.truth["y"], trace.truth["theta"]
    masks = {p: trace.lap(p) for p in ("mapping", "fast") if trace.lap(p).any()}
    if not masks:
        return
    axis = [np.column_stack((x[m], y[m])) for m in masks.values()]
    bar = [a + offset_m * np.column_stack((np.cos(th[m]), np.sin(th[m]))) for a, m in zip(axis, masks.values())]
    rec.log("world/path/wheel_axis", rr.LineStrips2D(axis, radii=PATH_RADIUS, draw_order=20.0,
                                                     colors=[LAP_COLORS[p] for p in masks],
                                                     labels=[f"wheel axis, {p} lap" for p in masks],
                                                     show_labels=False), static=True)
    rec.log("world/path/sensor_bar", rr.LineStrips2D(bar, radii=PATH_RADIUS, draw_order=21.0,
                                                     colors=[BAR_COLORS[p] for p in masks],
                                                     labels=[f"sensor bar, {p} lap" for p in masks],
                                                     show_labels=False), static=True)


def _log_robot(rec, trace, robot, offset_m: float) -> None:
    """Body-frame outline and sensors (static) under a decimated pose column."""
    n_sensors = robot.sensor_count
    rear, length, width = robot.rear_overhang_mm / 1e3, robot.length_mm / 1e3, robot.width_mm / 1e3
    sensor_y = (np.arange(n_sensors) - (n_sensors - 1) / 2.0) * robot.sensor_pitch_mm / 1e3  # index 0 rightmost
    half_base = robot.wheel_base_mm / 2e3
    rec.log("world/robot/outline", rr.Boxes2D(mins=[(-rear, -width / 2.0)], sizes=[(length, width)],
                                              colors=OUTLINE_COLOR, draw_order=40.0), static=True)
    rec.log("world/robot/wheel_axis", rr.LineStrips2D([[(0.0, -half_base), (0.0, half_base)]],
                                                      colors=OUTLINE_COLOR, draw_order=40.0), static=True)
    rec.log("world/robot/sensors", rr.Points2D(np.column_stack((np.full(n_sensors, offset_m), sensor_y)),
                                               radii=0.004, draw_order=50.0), static=True)
    sel = slice(None, None, POSE_DECIMATION)
    th = trace.truth["theta"][sel]
    if th.size == 0:
        return
    zeros = np.zeros_like(th)
    indexes = _step_indexes(trace, sel)
    rr.send_columns("world/robot", indexes=indexes, columns=rr.Transform3D.columns(
        translation=np.column_stack((trace.truth["x"][sel], trace.truth["y"][sel], zeros)),
        quaternion=np.column_stack((zeros, zeros, np.sin(th / 2.0), np.cos(th / 2.0)))), recording=rec)
    rr.send_columns("world/robot/sensors", indexes=indexes, recording=rec,
                    columns=rr.Points2D.columns(colors=_adc_colors(trace.adc[sel])).partition(
                        np.full(th.size, trace.adc.shape[1])))


def _adc_colors(adc: np.ndarray) -> np.ndarray:
    """Pale (background) to saturated red (dark line) per reading, RGB (n·k, 3)."""
    level = np.clip(adc.reshape(-1) / ADC_MAX, 0.0, 1.0)
    other = (255 * (1.0 - level)).astype(np.uint8)
    return np.column_stack((np.full_like(other, 255), other, other))


# --------------------------------------------------------------------------- time series
def _log_signals(rec, trace) -> None:
    """One entity per plot, one instance per series: the time columns are shared by its series."""
    if len(trace) == 0:
        return
    idx = _step_indexes(trace)
    tel, truth, cmd = trace.telemetry, trace.truth, trace.command
    _plot(rec, "plots/line", idx, 1e3 * np.column_stack((tel["h_m"], -truth["bar_lateral_m"])),
          ["h (firmware), mm", "truth: line left of the bar centre (−bar lateral deviation), mm"],
          [FW_COLOR, TRUTH_COLOR])
    _series(rec, "plots/speed/v_mps", idx, truth["v"], "v measured (truth)", TRUTH_COLOR)
    _plot(rec, "plots/wheel_speed", idx,
          np.column_stack([tel[f"v_{kind}_{side}_mps"] for side in ("left", "right") for kind in ("est", "target")]),
          ["left estimated", "left target", "right estimated", "right target"],
          [(60, 200, 120), (150, 240, 180), (200, 80, 255), (230, 170, 255)])
    _plot(rec, "plots/pwm", idx, 100.0 / DUTY_MAX * np.column_stack((cmd["duty_left"], cmd["duty_right"])),
          ["left duty", "right duty"], [(60, 200, 120), (200, 80, 255)])
    k = trace.adc.shape[1]
    hue = np.linspace(0.0, 1.0, k)
    _plot(rec, "plots/adc", idx, trace.adc, [f"sensor {i}" for i in range(k)],
          np.column_stack((255 * hue, np.full(k, 90), 255 * (1 - hue))).astype(np.uint8))


# --------------------------------------------------------------------------- map and profile
def _log_map(rec, trace, ev) -> None:
    if ev.map_xy is None or len(ev.map_xy) == 0:
        return
    rec.log("world/map/mapped_line", rr.LineStrips2D([ev.map_xy], radii=PATH_RADIUS, colors=MAP_COLOR,
                                                     draw_order=30.0), static=True)
    indexes = [_arc_index(ev.map_s), rr.TimeColumn("sim_time", duration=ev.map_t),
               rr.TimeColumn("step", sequence=_steps_at(trace, "mapping", ev.map_t))]
    _plot(rec, "plots/mapping", indexes, 1e3 * np.column_stack((ev.mapping_error, ev.shape_error)),
          ["mapping error (equal line length)", "shape error (nearest point)"], [MAP_COLOR, (80, 160, 255)])


def _log_bound(rec, trace, ev) -> None:
    """Each measured map sample's actual error beside its bound ξ_l (eq. 3.24), along the lap."""
    b = getattr(ev, "bound", None)
    if b is None or not b.judged.any():
        return
    j = b.judged
    indexes = [_arc_index(b.s[j]), rr.TimeColumn("sim_time", duration=b.t[j]),
               rr.TimeColumn("step", sequence=_steps_at(trace, "mapping", b.t[j]))]
    _plot(rec, "plots/mapping_bound", indexes, 1e3 * np.column_stack((b.error_m[j], b.bound_m[j])),
          ["actual error (map point vs true line point under the bar), mm", "bound ξ_l (eq. 3.24), mm"],
          [MAP_COLOR, (200, 80, 80)])


def _log_profile(rec, trace, ev) -> None:
    """Planned profile beside the measured speed, both on every timeline.

    The measured fast lap (else the mapping lap) is on ``sim_time``, ``step`` and ``arc_length_mm``; the
    plan on ``arc_length_mm`` at its own samples and on ``sim_time``/``step`` at the fast lap's progress,
    so the panel shows both curves whichever timeline is active.
    """
    lap = "fast" if trace.lap("fast").any() else "mapping"
    sel = trace.lap(lap)
    if sel.any():
        _series(rec, "plots/profile/v_measured_mps", [_arc_index(trace.progress_m[sel]), *_step_indexes(trace, sel)],
                trace.truth["v"][sel], f"v measured ({lap} lap)", TRUTH_COLOR)
    if ev.profile is None:
        return
    s, v = ev.profile["s"], ev.profile["v"]
    _series(rec, "plots/profile/v_planned_mps", [_arc_index(s)], v, "v planned", MAP_COLOR)
    fast = trace.lap("fast")
    if fast.any():
        planned = np.interp(trace.progress_m[fast], s, v)
        _series(rec, "plots/profile/v_planned_mps", _step_indexes(trace, fast), planned, "v planned", MAP_COLOR)
        _series(rec, "plots/speed/v_planned_mps", _step_indexes(trace, fast), planned, "v planned at progress",
                MAP_COLOR)


def _log_bar_ends(rec, trace, half_m: float | None) -> None:
    """The bar's ends (± half its width, mm) across the line plot: how near the line came to leaving it."""
    if half_m is None:
        return
    ends = [0, len(trace) - 1]
    _plot(rec, "plots/line/bar_ends", _step_indexes(trace, ends), np.full((2, 2), 1e3 * half_m) * [1.0, -1.0],
          ["bar end (left)", "bar end (right)"], [(120, 120, 120), (120, 120, 120)])


def _log_failures(rec, trace, fails: list[Failure]) -> None:
    """A red dot with its text on the map, an error line in ``events`` and a red cross on the line and
    speed plots at each failure's time."""
    placed = [f for f in fails if f.xy is not None]
    if placed:
        xy = np.array([f.xy for f in placed], float)
        rec.log("world/failures", rr.Points2D(xy, radii=rr.components.Radius.ui_points(7.0), colors=FAIL_COLOR,
                                              labels=[f.label for f in placed], show_labels=True, draw_order=80.0),
                static=True)
    timed = [f for f in fails if f.t_s is not None]
    if not timed or len(trace) == 0:
        return
    t = np.array([f.t_s for f in timed])
    k = np.clip(np.searchsorted(trace.truth["t_s"], t), 0, len(trace) - 1)
    idx = [rr.TimeColumn("sim_time", duration=t), rr.TimeColumn("step", sequence=trace.step[k])]
    rr.send_columns("events", indexes=idx, recording=rec,
                    columns=rr.TextLog.columns(text=[f.text for f in timed], level=["ERROR"] * len(timed)))
    for path, values in (("plots/line/failure", -1e3 * trace.truth["bar_lateral_m"][k]),
                         ("plots/speed/failure", trace.truth["v"][k])):
        rec.log(path, rr.SeriesPoints(names="✗ failure", colors=FAIL_COLOR, markers="cross", marker_sizes=8.0),
                static=True)
        rr.send_columns(path, indexes=idx, recording=rec, columns=rr.Scalars.columns(scalars=values))


# --------------------------------------------------------------------------- verdicts
def verdict_markdown(outcome, evaluation, verdicts) -> str:
    """The run's PASS/FAIL headline, what failed and where, the verdict table (failures first), the laps,
    the metrics and the map's legend, as markdown."""
    ident = outcome.identity
    failed = [v for v in verdicts if v.failed]
    judged = [v for v in verdicts if v.applicable]
    laps_failed = [lap for lap in outcome.laps if not lap.completed]
    ok = not failed and not laps_failed and outcome.completed
    head = (f"# ✔ PASS — {len(judged)} of {len(judged)} specs passed" if ok else
            f"# ✘ FAIL — {len(failed)} of {len(judged)} specs failed"
            + (", run not completed" if not outcome.completed else ""))
    lines = [head, "",
             f"{outcome.plan.label} · firmware {ident.name} {ident.version} ({ident.build_id}) · "
             f"{'completed' if outcome.completed else 'NOT completed'}"
             f"{' (interrupted)' if outcome.interrupted else ''} · wall {outcome.wall_time_s:.2f} s", ""]
    for f in failures(outcome, verdicts):
        lines.append(f"- **✘ {f.text}**")
    for v in failed:
        if v.detail:
            lines.append(f"- {v.name}: {v.detail}")
    order = sorted(judged, key=lambda v: 0 if v.failed else 1)  # n/a: one line per spec below the table
    lines += ["", "| result | spec | value | limit | s (m) | t (s) |", "|---|---|---:|---:|---:|---:|"]
    lines += [f"| {'**✘ FAIL**' if v.failed else v.result} | {v.name}.{v.measurement} | "
              f"{v.value_text() if v.applicable else ''} | {v.limit_text()} | {_opt(v.where_s_m, '.2f')} | "
              f"{_opt(v.where_t_s, '.2f')} |" for v in order]
    not_applicable: dict[str, list] = {}
    for v in verdicts:
        if not v.applicable:
            not_applicable.setdefault(v.name, []).append(v)
    lines += ["", *[f"- n/a: {name} ({', '.join(v.measurement for v in vs)})"
                    + (f" — {vs[0].detail}" if vs[0].detail else "") for name, vs in not_applicable.items()]]
    lines += ["", "Laps:", ""]
    lines += [f"- {lap.phase}: {lap.stop_reason}, {lap.time_s:.3f} s, {lap.steps} steps, "
              f"{lap.markers_passed} of {lap.markers_total} markers" + (f" — {lap.detail}" if lap.detail else "")
              for lap in outcome.laps]
    if evaluation is not None:
        metrics = evaluation.metrics()
        lines += ["", "| metric | value |", "|---|---:|"]
        lines += [f"| {k} | {_opt(m) if m is not None else metrics.notes.get(k, '')} |" for k, m in metrics.items()]
    lines += ["", "Map: " + ", ".join(f"{name}" for name, _ in LEGEND[:-1]) + " (legend at the map's right); "
              "red dots: where a lap stopped or a spec failed; sensors redden over the line.",
              "Curves against arc length: switch the timeline to `arc_length_mm` (sequence, mm along the line)."]
    return "\n".join(lines)


def _opt(x, spec: str = ".4g", template: str = "{}") -> str:
    return "" if x is None else template.format(format(x, spec))
