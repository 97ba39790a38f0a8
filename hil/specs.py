"""Specs: judge a run from its trace (truth + what the firmware said), never its insides.

Each spec is one registered function with its parameter model (``hil/spec_registry.py``):
it measures, the registry compares against the limits and builds the ``Verdict``\\ s —
a measured value beside its limit and unit, pass/fail/n/a, and where the worst point is
(arc length and time), as OpenHTF measurements read. The measuring helpers are pure
functions of arrays, tested on constructed traces.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import model_validator

from hil.evaluation import Metrics, RunEvaluation, check_metrics, evaluate, timed_lap
from hil.field_range import ranged
from hil.model_base import Strict
from hil.spec_registry import (
    REGISTRY,
    Measured,
    Measurement,
    NotApplicable,
    Verdict,
    load_plugins,
    spec,
    spec_names,
    specs_model,
)
from hil.trace import PHASES

if TYPE_CHECKING:  # the runner imports the scenario, which imports this module
    from hil.runner import RunOutcome

__all__ = ["Verdict", "judge", "corner_response", "profile_violations", "right_angle_windows",
           "SPEC_NAMES", "specs_model"]

G = 9.81
PHASE_NAMES = {"calibrate": "calibration", "mapping": "mapping lap", "fast": "fast lap"}
CURVATURE_CHANGE_PER_M = 0.2  # |ΔK| above this (1/m; K of a 5 m radius) is a change of curvature
MM = Annotated[float, ranged(0, 1e6)]  # a distance limit: up to the longest course (hil/limits.py)
PCT = Annotated[float, ranged(0, 100)]


@dataclass(frozen=True)
class JudgedRun:
    """What a spec function sees: the run's outcome and its evaluation."""

    outcome: RunOutcome
    ev: RunEvaluation

    @property
    def scenario(self):
        return self.outcome.plan.loaded.scenario

    @property
    def track(self):
        return self.outcome.track


# --------------------------------------------------------------------------- right angles
@dataclass(frozen=True)
class CornerResponse:
    sign_changes: int
    overshoot_m: float
    settling_m: float
    worst_index: int


def corner_response(s: np.ndarray, lateral: np.ndarray, dead_band: float) -> CornerResponse:
    """Oscillation of the lateral deviation after a right angle.

    ``s`` is the arc length travelled since the corner, ``lateral`` the signed
    deviation of the sensor-bar centre from the line. Sign changes count only
    swings that leave the dead band on the other side; overshoot is the largest
    deviation opposite to the first excursion; settling is the arc length after
    which the deviation stays inside the dead band.
    """
    outside = np.abs(lateral) > dead_band
    signs = np.sign(lateral[outside])
    changes = int(np.count_nonzero(signs[1:] != signs[:-1])) if signs.size else 0
    overshoot, worst = 0.0, int(np.argmax(np.abs(lateral))) if lateral.size else 0
    if signs.size:
        opposite = np.sign(lateral) == -signs[0]
        if opposite.any():
            idx = np.flatnonzero(opposite)
            k = idx[np.argmax(np.abs(lateral[idx]))]
            overshoot, worst = float(abs(lateral[k])), int(k)
    last_out = np.flatnonzero(outside)
    settling = float(s[last_out[-1]] - s[0]) if last_out.size else 0.0
    return CornerResponse(changes, overshoot, settling, worst)


def right_angle_windows(track, window_m: float, min_window_m: float) -> list[tuple[float, float | None]]:
    """``(s_corner, s_end)`` of each right angle: its window runs from the corner to the next change
    of the track's curvature (an arc, a corner, an S-bend), at most ``window_m``; ``s_end`` is
    ``None`` when that leaves less than ``min_window_m`` (the response would be the next feature's).

    A change of curvature is a vertex whose curvature differs from the one leaving the corner
    by more than :data:`CURVATURE_CHANGE_PER_M`, or the next corner.
    """
    s, k, length = np.asarray(track.s), np.asarray(track.curvature), float(track.length_m)
    corners = np.asarray(track.corners_s, dtype=float)
    if track.closed:  # the course once more, so that a window may run over the start line
        s, k = np.concatenate([s, s[1:] + length]), np.concatenate([k, k[1:]])
        corners = np.concatenate([corners, corners + length])
    out = []
    for c in np.asarray(track.corners_s, dtype=float):
        j = min(int(np.searchsorted(s, c, side="right")) - 1, len(s) - 1)  # the corner's vertex
        after = np.flatnonzero((s > c + 1e-9) & (np.abs(k - k[j]) > CURVATURE_CHANGE_PER_M))
        change = s[after[0]] if after.size else np.inf
        later = corners[corners > c + 1e-9]
        if later.size:
            change = min(change, later[0])
        if not track.closed:
            change = min(change, length)
        end = min(c + window_m, change)
        out.append((float(c), float(end) if end - c >= min_window_m - 1e-9 else None))
    return out


class RightAngleOscillationSpec(Strict):
    dead_band_mm: MM = 2.0
    max_sign_changes: Annotated[int, ranged(0, 10_000, kind=int)] = 1
    max_overshoot_mm: MM = 15.0
    max_settling_mm: MM = 500.0
    window_mm: Annotated[float, ranged(1, 1e6, description="longest window after a right angle")] = 600.0
    min_window_mm: Annotated[float, ranged(1, 1e6, description="a shorter window (the next change of curvature "
                                                               "comes sooner) leaves the corner unjudged")] = 150.0

    @model_validator(mode="after")
    def _min_below_window(self) -> RightAngleOscillationSpec:
        if self.min_window_mm > self.window_mm:
            raise ValueError(f"min_window_mm ({self.min_window_mm:g}) exceeds window_mm ({self.window_mm:g})")
        return self


@spec("right_angle_oscillation", RightAngleOscillationSpec,
      Measurement("sign_changes", "", "le", "max_sign_changes", better="lower"),
      Measurement("overshoot_mm", "mm", "le", "max_overshoot_mm", better="lower"),
      Measurement("settling_mm", "mm", "le", "max_settling_mm", better="lower"),
      judges="lateral deviation after each right angle, up to the next change of curvature "
             "(at most `window_mm`; corners with less than `min_window_mm` are not judged)")
def right_angle_oscillation(run: JudgedRun, p: RightAngleOscillationSpec):
    ev = run.ev
    if not len(run.track.corners_s):
        return NotApplicable("the track has no right angle")
    windows = right_angle_windows(run.track, p.window_mm / 1e3, p.min_window_mm / 1e3)
    judged = [(c, end) for c, end in windows if end is not None]
    if not judged:
        return NotApplicable(f"no right angle has {p.min_window_mm:g} mm before the track's curvature changes")
    worst: dict[str, tuple[float, Any]] = {"sign_changes": (-1, None), "overshoot_mm": (-1.0, None),
                                           "settling_mm": (-1.0, None)}
    reached = 0
    for c, end in judged:
        sel = (ev.lap_s >= c) & (ev.lap_s <= end)
        if not sel.any():
            continue
        reached += 1
        r = corner_response(ev.lap_s[sel], ev.lap_lateral[sel], p.dead_band_mm / 1000.0)
        where = (c, ev.lap_t[sel][r.worst_index])
        for name, value in (("sign_changes", r.sign_changes), ("overshoot_mm", 1e3 * r.overshoot_m),
                            ("settling_mm", 1e3 * r.settling_m)):
            if value >= worst[name][0]:
                worst[name] = (value, where)
    if not reached:
        return NotApplicable("the lap reached no right angle")
    skipped = len(windows) - len(judged)
    detail = (f"{len(judged)} of {len(windows)} right angles judged, the others have less than "
              f"{p.min_window_mm:g} mm before the track's curvature changes") if skipped else ""
    return {name: Measured(value, where[0], where[1], detail=detail) for name, (value, where) in worst.items()}


# --------------------------------------------------------------------------- the map
class MappingErrorSpec(Strict):
    max_mean_mm: MM = 50.0
    max_max_mm: MM = 150.0


NO_MAP = "the firmware exported no map"


@spec("mapping_error", MappingErrorSpec,
      Measurement("mean_mm", "mm", "le", "max_mean_mm", better="lower"),
      Measurement("max_mm", "mm", "le", "max_max_mm", better="lower"),
      judges="mapped vs reference points of equal line length (thesis 5.2)")
def mapping_error(run: JudgedRun, p: MappingErrorSpec):
    ev = run.ev
    if ev.mapping_error is None:
        return NotApplicable(ev.notes.get("mapping_error_mean_mm", NO_MAP))
    err, map_s, map_t = ev.mapping_error, ev.map_s, ev.map_t
    assert map_s is not None and map_t is not None  # a map with its error has its points' s and t
    k = int(np.argmax(err))
    return {"mean_mm": Measured(1e3 * err.mean()), "max_mm": Measured(1e3 * err[k], map_s[k], map_t[k])}


class ShapeErrorSpec(Strict):
    max_mean_mm: MM = 10.0


@spec("shape_error", ShapeErrorSpec, Measurement("mean_mm", "mm", "le", "max_mean_mm", better="lower"),
      judges="mapped point to the nearest reference point")
def shape_error(run: JudgedRun, p: ShapeErrorSpec):
    if run.ev.shape_error is None:
        return NotApplicable(run.ev.notes.get("shape_error_mean_mm", NO_MAP))
    return {"mean_mm": Measured(1e3 * run.ev.shape_error.mean())}


class MapLengthErrorSpec(Strict):
    max_pct: PCT = 3.0


@spec("map_length_error", MapLengthErrorSpec, Measurement("pct", "%", "le", "max_pct", better="lower"),
      judges="mapped line length vs the true length of the part of the course the mapping lap covered in order")
def map_length_error(run: JudgedRun, p: MapLengthErrorSpec):
    ev = run.ev
    if ev.map_length_error_pct is None:
        return NotApplicable(ev.notes.get("map_length_error_pct", NO_MAP))
    return {"pct": Measured(ev.map_length_error_pct)}


# --------------------------------------------------------------------------- on the line
class StaysOnLineSpec(Strict):
    reference: Literal["sensor_bar", "outline"] = "sensor_bar"


@spec("stays_on_line", StaysOnLineSpec,
      Measurement("max_lateral_mm", "mm", "le", lambda p, run: 1e3 * run.ev.on_line_limit_m(p.reference),
                  better="lower", limit_doc="half the width of the `reference`"),
      judges="largest deviation of the bar centre from the line within that half width")
def stays_on_line(run: JudgedRun, p: StaysOnLineSpec):
    ev = run.ev
    if ev.beyond_reach_s is not None:
        return {"max_lateral_mm": Measured(1e3 * ev.max_lateral_m, ev.beyond_reach_s, ev.beyond_reach_t,
                                           detail=ev.notes["max_lateral_error_mm"], failed=True)}
    return {"max_lateral_mm": Measured(1e3 * ev.max_lateral_m, ev.max_lateral_s, ev.max_lateral_t)}


# --------------------------------------------------------------------------- velocity profile (4.1, 4.2)
def profile_violations(prof_s: np.ndarray, prof_v: np.ndarray, path_k: np.ndarray,
                       a_corner: float, a_long: float) -> tuple[float, float, int]:
    """Worst ratios of a planned profile to the 4.1 (v²|K| ≤ a_d) and 4.2 (|v dv/ds| ≤ a_w) limits."""
    lateral = prof_v ** 2 * np.abs(path_k) / a_corner
    dv = np.diff(prof_v ** 2) / (2.0 * np.maximum(np.diff(prof_s), 1e-9))  # v dv/ds
    longitudinal = np.abs(dv) / a_long if dv.size else np.zeros(1)
    i = int(np.argmax(lateral)) if lateral.size else 0
    return float(lateral.max(initial=0.0)), float(longitudinal.max(initial=0.0)), i


class VelocityProfileSpec(Strict):
    tolerance_pct: PCT = 10.0


def _profile_limit(p: VelocityProfileSpec, run) -> float:
    return 1.0 + p.tolerance_pct / 100.0


@spec("velocity_profile", VelocityProfileSpec,
      Measurement("corner_ratio", "", "le", _profile_limit, better="lower", limit_doc="1 + `tolerance_pct`/100"),
      Measurement("accel_ratio", "", "le", _profile_limit, better="lower", limit_doc="1 + `tolerance_pct`/100"),
      Measurement("friction_ratio", "", "le", 1.0, better="lower"),
      judges="the planned fast-lap profile against eq. 4.1 and 4.2, the fast lap's lateral acceleration "
             "against the tyres' grip")
def velocity_profile(run: JudgedRun, p: VelocityProfileSpec):
    ev, scenario = run.ev, run.scenario
    if ev.profile is None:
        return NotApplicable("the firmware planned no fast-lap profile" if run.outcome.lap("fast")
                             else "no fast lap ran, so no profile was planned")
    fw = scenario.firmware
    lat, lon, i = profile_violations(ev.profile["s"], ev.profile["v"], ev.profile["k"],
                                     fw.corner_accel_mps2, fw.max_accel_mps2)
    out: dict[str, Measured | NotApplicable] = {"corner_ratio": Measured(lat, ev.profile["s"][i]),
                                                "accel_ratio": Measured(lon)}
    if run.outcome.lap("fast"):
        friction = ev.max_lateral_accel_mps2 / (scenario.plant.tyre.mu_lateral * G)
        out["friction_ratio"] = Measured(friction, ev.max_lateral_accel_s)
    else:
        out["friction_ratio"] = NotApplicable("no fast lap ran")
    return out


# --------------------------------------------------------------------------- laps
class LapTimeSpec(Strict):
    max_s: Annotated[float, ranged(0, 36_000, lo_open=True)] = 60.0


@spec("lap_time", LapTimeSpec, Measurement("s", "s", "le", "max_s", better="lower"),
      judges="fast-lap time (the mapping lap's when no fast lap runs); fails when that lap did not finish")
def lap_time(run: JudgedRun, p: LapTimeSpec):
    if run.ev.lap_time_s is not None:
        return {"s": Measured(run.ev.lap_time_s)}
    timed = timed_lap(run.outcome)  # a lap cut short is not a fast one: the time until it stopped, failed
    return {"s": Measured(timed.time_s if timed else 0.0, detail="the lap did not finish", failed=True)}


def _planned_laps(p, run: JudgedRun) -> float:
    from hil.runner import PHASES as MODE_PHASES  # the runner imports the scenario, which imports this module

    return float(len(MODE_PHASES[run.scenario.run.mode]))


@spec("lap_completed", None, Measurement("laps", "lap", "eq", _planned_laps, limit_doc="the laps of `run.mode`"),
      judges="every lap of the run mode finished: markers passed in order, goal reached")
def lap_completed(run: JudgedRun, p: None):
    outcome = run.outcome
    done = sum(lap.completed for lap in outcome.laps)
    if outcome.completed:
        return {"laps": Measured(done)}
    last = outcome.laps[-1] if outcome.laps else None
    reason = last.stop_reason if last else "not started"
    detail = f"the {PHASE_NAMES[last.phase] if last else 'run'} stopped: {_stop_text(reason)}"
    if reason == "off_line":  # the runner's stop, not stays_on_line's limit (half the reference's width)
        detail += (f", the bar centre beyond run.off_line_limit_mm = {run.scenario.run.off_line_limit_mm:g} mm "
                   "of every line")
    if last is not None and last.detail:
        detail += f" ({last.detail})"
    if last is not None and last.phase in PHASES[1:]:
        detail += f", {last.markers_passed} of {last.markers_total} markers passed"
    return {"laps": Measured(done, _stop_progress_m(outcome, last), last.t_end_s if last else None, detail,
                             failed=True)}


STOP_TEXTS = {"wrong_way": "driving against the course", "course_order": "out of course order"}


def _stop_text(reason: str) -> str:
    kind, _, why = reason.partition(":")
    if kind == "firmware":
        return f"the firmware stopped the robot ({why.replace('_', ' ')})"
    return STOP_TEXTS.get(reason, reason.replace("_", " "))


def _stop_progress_m(outcome, last) -> float:
    """Bar progress (m) where the unfinished lap stopped; 0 before any driven step."""
    if last is None or last.phase not in PHASES:
        return 0.0
    progress = outcome.trace.progress_m[outcome.trace.lap(last.phase)]
    return float(progress[-1]) if progress.size else 0.0


# --------------------------------------------------------------------------- wire targets
@spec("target_link", None, Measurement("faults", "event", "le", 0.0, better="lower"),
      Measurement("errors", "event", "le", 0.0, better="lower"),
      judges="a wire target's link: no fault at all passes; a recovered fault or a lost link fails")
def target_link(run: JudgedRun, p: None):
    outcome = run.outcome
    if not (outcome.target_error or outcome.link_summary):
        return None  # an in-process target has no link
    events, count = outcome.link_events, outcome.link_summary.get("faults", len(outcome.link_events))
    if outcome.target_error:
        t_end = outcome.laps[-1].t_end_s if outcome.laps else None
        return {"errors": Measured(count + 1, None, t_end, outcome.target_error)}
    first = events[0] if events else None
    more = f" (and {count - 1} more)" if count > 1 else ""
    return {"faults": Measured(count, None, first.t_s if first else None, first.describe() + more if first else "")}


# --------------------------------------------------------------------------- judging a run
load_plugins()  # specs from other packages (entry-point group lf_hil.specs), before the schema is built
SPEC_NAMES = spec_names()


def judge(outcome, ev: RunEvaluation | None = None) -> tuple[list[Verdict], Metrics]:
    """Verdicts of every spec the scenario names (and of those judged on every run) and the run's metrics.

    ``ev`` is the run's evaluation when the caller already has it.
    """
    ev = ev or evaluate(outcome)
    run = JudgedRun(outcome, ev)
    specs = run.scenario.specs
    verdicts: list[Verdict] = []
    for definition in REGISTRY.values():
        params = None if definition.params is None else getattr(specs, definition.name, None)
        if definition.params is not None and params is None:
            continue  # not named by the scenario
        verdicts += definition.verdicts(run, params)
    raw = ev.raw_metrics()
    raw.update({f"link_{key}": value for key, value in outcome.link_summary.get("realtime", {}).items()})
    return verdicts, check_metrics(raw, ev.notes)
