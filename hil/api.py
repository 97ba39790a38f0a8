"""One call from a scenario run to its verdicts, result record and recording.

Used by ``hil run``, the pytest plugin and the demo, so that all three judge and
record a run in exactly the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from hil import safe_read
from hil.errors import HilError
from hil.evaluation import RunEvaluation, evaluate
from hil.results import run_record
from hil.runner import RunOutcome, RunPlan, execute
from hil.scenario import TrackSpec
from hil.scenario_loader import LoadedScenario, load_scenario
from hil.specs import Verdict, judge
from hil.track_build import build_track, read_points

POINT_FILE_SUFFIXES = (".tsv", ".csv", ".txt")
CLOSE_GAP_MM = 10.0       # a point file whose ends are nearer than this (or 3 point spacings) ...
CLOSE_HEADING_DEG = 30.0  # ... and whose direction at the end runs on into the start is a loop


@dataclass
class RunReport:
    outcome: RunOutcome
    verdicts: list[Verdict]
    metrics: dict
    record: dict
    recording: Path | None
    evaluation: RunEvaluation

    @property
    def passed(self) -> bool:
        return self.record["passed"]

    @property
    def failures(self) -> list[Verdict]:
        return [v for v in self.verdicts if v.failed]

    @property
    def not_applicable(self) -> list[Verdict]:
        return [v for v in self.verdicts if not v.applicable]


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a run. The runner ends the run early and returns; :func:`run_plan`
    then raises this, with the judged ``report`` of what ran, so that every caller (a batch,
    the demo, a pytest session) stops as Ctrl-C means instead of going on to the next run.
    """

    def __init__(self, report: RunReport) -> None:
        super().__init__(report.outcome.plan.label)
        self.report = report

    def __reduce__(self):  # from a process-pool worker: a plain KeyboardInterrupt, the trace stays behind
        return KeyboardInterrupt, self.args


def run_plan(plan: RunPlan, recording: Path | None = None) -> RunReport:
    """Execute one plan, judge it, and write its ``.rrd`` when a path is given.

    Raises :class:`RunInterrupted` (a ``KeyboardInterrupt``) when Ctrl-C ended the run,
    before writing the recording.
    """
    outcome = execute(plan)
    evaluation = evaluate(outcome)
    verdicts, metrics = judge(outcome, evaluation)
    report = RunReport(outcome, verdicts, metrics, run_record(outcome, verdicts, metrics, None), None, evaluation)
    if outcome.interrupted:
        raise RunInterrupted(report)
    if recording is not None:
        record_run(report, recording)
    return report


def record_run(report: RunReport, path: Path) -> Path:
    """Write the ``.rrd`` of a judged run and note its path in the report and its record.

    Separate from :func:`run_plan` so that a caller can keep a run's record before
    the (slower) recording is written, e.g. when Ctrl-C lands during the write.
    """
    from hil.extras import require

    require("rerun", "rerun", "the run's Rerun recording", "--no-rerun")
    from hil.recording import write_recording

    path = write_recording(report.outcome, report.evaluation, report.verdicts, Path(path))
    report.recording = path
    report.record["recording"] = str(path)
    return path


def closure(xy_mm: np.ndarray) -> tuple[bool, str]:
    """Whether a point file's course is a loop: its ends meet (within :data:`CLOSE_GAP_MM` or three point
    spacings) and its direction at the end runs on into the start (within :data:`CLOSE_HEADING_DEG`)."""
    if len(xy_mm) < 4:
        return False, "open course (fewer than four points)"
    steps = np.hypot(*np.diff(xy_mm, axis=0).T)
    gap = float(np.hypot(*(xy_mm[-1] - xy_mm[0])))
    tolerance = max(CLOSE_GAP_MM, 3.0 * float(np.median(steps)))
    if gap > tolerance:
        return False, f"open course (its ends are {gap:.0f} mm apart, more than {tolerance:.0f} mm)"
    (ax, ay), (bx, by) = xy_mm[-1] - xy_mm[-2], xy_mm[1] - xy_mm[0]  # the last piece, the first
    turn = abs(math.degrees(math.atan2(ax * by - ay * bx, ax * bx + ay * by)))
    ends = f"its ends {gap:.1f} mm apart, the direction turning {turn:.1f}° from end to start"
    if turn > CLOSE_HEADING_DEG:
        return False, f"open course ({ends}, more than {CLOSE_HEADING_DEG:g}°; give --closed for a loop)"
    return True, f"closed course ({ends}; give --open for an open one)"


def with_track(loaded: LoadedScenario, track_file: Path, closed: bool | None = None) -> tuple[LoadedScenario, str]:
    """Replace the scenario's track by a point file or by the track of another scenario file.

    The start pose follows the new track's start. A point file is a closed course when
    ``closed`` says so, or (``None``) when :func:`closure` finds it one; the note says which.
    """
    track_file = Path(track_file)
    why = safe_read.problem(track_file)
    if why:
        raise HilError(f"--track: '{safe_read.visible(str(track_file))}': {why}")
    if track_file.suffix.lower() in (".yaml", ".yml"):
        if closed is not None:
            raise HilError("--closed/--open: only for a point file (a scenario's track says itself)")
        other = load_scenario(track_file)
        spec, track = other.scenario.track, other.track
        note = f"the track of {track_file} ({'closed' if track.closed else 'open'} course)"
    elif track_file.suffix.lower() in POINT_FILE_SUFFIXES:
        old = loaded.scenario.track
        if closed is None:
            closed, note = closure(read_points(track_file).xy_mm)
        else:
            note = f"{'closed' if closed else 'open'} course (as --{'closed' if closed else 'open'} says)"
        spec = TrackSpec(file=str(track_file.resolve()), closed=closed, line_width_mm=old.line_width_mm,
                         line_color=old.line_color, background_color=old.background_color,
                         marker_spacing_mm=old.marker_spacing_mm)
        try:
            track = build_track(spec, track_file.parent)
        except HilError as err:
            message = str(err)
            if not message.startswith(track_file.name):  # read errors name the file already; bounds do not
                message = f"{safe_read.visible(str(track_file))}: {message}"
            raise HilError(f"--track: {message}") from None
    else:
        raise HilError(f"--track: '{track_file}' is neither a scenario (.yaml) nor a point file (.tsv/.csv)")
    loaded = replace(loaded, scenario=loaded.scenario.model_copy(update={"track": spec}), track=track)
    return loaded, f"--track {track_file}: {note}"
