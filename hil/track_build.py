"""The one adapter from a scenario's ``track`` section to the track model of ``device_models``.

``build_track(spec, base_dir)`` reads the point file (through :mod:`hil.safe_read`), turns the
:class:`~hil.scenario.TrackSpec` (mm, degrees) into a plain SI
:class:`~device_models.track_description.TrackDescription`, checks the rig's bounds
(:mod:`hil.limits`: the course's length before anything is built on it, the line's close pairs
before the queries' index is) and builds the :class:`~device_models.track.Track`. Every problem
is a :class:`~hil.errors.HilError` of one line naming the file or field: the model's
:class:`~device_models.errors.TrackError` messages are passed on as they are.
"""

from __future__ import annotations

import math
from pathlib import Path

from device_models.errors import TrackError
from device_models.track import CHUNK_M, CLOSE_PAIR_RADIUS_M, Track, close_pair_count
from device_models.track_description import (
    ArcSegment,
    CornerSegment,
    PointList,
    Pose,
    Segment,
    StraightSegment,
    TrackDescription,
)
from device_models.track_geometry import Centreline, centreline
from device_models.track_io import PointFile, parse_points
from hil import limits
from hil.errors import HilError
from hil.safe_read import MiB, Unreadable, read_text
from hil.scenario import Arc, Corner, StartPose, Straight, TrackSpec

MAX_BYTES = 16 * MiB  # the largest point file read (robotrace's longest course is 0.2 MiB)


def build_track(spec: TrackSpec, base_dir: Path) -> Track:
    """The :class:`Track` of ``spec``; a point file is relative to ``base_dir``. :class:`HilError` otherwise."""
    try:
        points = None if spec.segments is not None else read_points(Path(base_dir) / str(spec.file))
        description = describe(spec, points)
        line = centreline(description)
        _check_length(line)
        return _check_overlap(Track(line, description))
    except TrackError as err:
        raise HilError(str(err)) from None


def read_points(path: str | Path) -> PointFile:
    """Read a point file: a regular file (never a FIFO or device) of at most :data:`MAX_BYTES`, UTF-8.

    :class:`HilError` naming the file on any problem; no message quotes the file.
    """
    path = Path(path)
    try:
        text = read_text(path, MAX_BYTES)
    except Unreadable as err:
        reason = str(err)
        if reason == "no such file":
            raise HilError(f"{path}: no such track file") from None
        if err.line is not None:  # "not UTF-8 text (byte 0xff)"
            why = reason.replace(" text (", ": ").rstrip(")")
            raise HilError(f"{path}:{err.line}: not a text point file ({why})") from None
        raise HilError(f"{path}: cannot read the track file: {reason}") from None
    try:
        return parse_points(text, path)
    except TrackError as err:
        raise HilError(str(err)) from None


def describe(spec: TrackSpec, points: PointFile | None = None) -> TrackDescription:
    """The SI description of ``spec``; ``points`` are its point file's, read (None for inline segments)."""
    closed, width_m, spacing_m = spec.closed, spec.line_width_mm / 1000.0, spec.marker_spacing_mm / 1000.0
    if spec.segments is not None:
        return TrackDescription(segments=tuple(_segment(seg) for seg in spec.segments), start=_pose(spec.start),
                                closed=closed, line_width_m=width_m, marker_spacing_m=spacing_m)
    if points is None:
        raise ValueError("describe: a point-file track needs its points (read_points)")
    listed = PointList(xy_m=points.xy_mm / 1000.0, source=str(points.path), meta=points.meta,
                       line_width_m=None if points.line_width_mm is None else points.line_width_mm / 1000.0)
    # a point file stays where its points are unless the scenario gives a start pose
    start = _pose(spec.start) if "start" in spec.model_fields_set else None
    return TrackDescription(points=listed, start=start, closed=closed, line_width_m=width_m,
                            marker_spacing_m=spacing_m)


def _segment(seg: Straight | Arc | Corner) -> Segment:
    if isinstance(seg, Straight):
        return StraightSegment(seg.straight.length_mm / 1000.0)
    if isinstance(seg, Arc):
        return ArcSegment(seg.arc.radius_mm / 1000.0, math.radians(seg.arc.angle_deg))
    return CornerSegment(1 if seg.corner == "left" else -1)


def _pose(start: StartPose) -> Pose:
    return Pose(start.x_mm / 1000.0, start.y_mm / 1000.0, math.radians(start.heading_deg))


def _check_length(line: Centreline) -> None:
    """A course of (near) no length, or longer than the limit, is no course (before anything is built on it)."""
    length_mm = 1e3 * float(line.s[-1])
    if not length_mm <= limits.MAX_COURSE_MM:
        raise HilError(f"the course is {length_mm / 1e6:.3g} km long; the limit is {limits.MAX_COURSE_MM / 1e6:g} km")
    if length_mm < limits.MIN_COURSE_MM:
        raise HilError(f"the course is {length_mm:.3g} mm long: a lap needs at least {limits.MIN_COURSE_MM:g} mm "
                       f"of line")


def _check_overlap(track: Track) -> Track:
    """A line that lies over itself again and again (hairpins on hairpins) would make the queries'
    index take minutes and gigabytes: its pieces' close pairs are counted (no pair is made) and bounded."""
    pairs = close_pair_count(track)
    if pairs > limits.MAX_CLOSE_PAIRS:
        raise HilError(f"the line runs over itself too often: {limits.count_text(pairs)} pairs of its "
                       f"{CHUNK_M * 1e3:g} mm pieces are within {CLOSE_PAIR_RADIUS_M * 1e3:g} mm of each other; "
                       f"the limit is {limits.count_text(limits.MAX_CLOSE_PAIRS)} (a course without such knots has "
                       f"about 50 per piece)")
    return track
