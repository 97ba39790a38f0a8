"""What a track is made of, in SI units (metres, radians): the plain input of :func:`~device_models.track.make_track`.

A :class:`TrackDescription` gives the centreline either as inline ``segments`` (straights, arcs
and zero-radius corners walked from a start pose) or as a :class:`PointList` (the vertices of a
point file, already read), plus the closed flag, the line width and the marker spacing. It holds
no limits and no file names to open: the rig (``hil.track_build``) builds one from a scenario's
``track`` section, checks its own bounds and reads point files; anyone else may write one by hand.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from device_models.errors import TrackError


@dataclass(frozen=True)
class Pose:
    """A point and a direction in the world frame."""

    x_m: float = 0.0
    y_m: float = 0.0
    heading_rad: float = 0.0


@dataclass(frozen=True)
class StraightSegment:
    """A straight of ``length_m``."""

    length_m: float


@dataclass(frozen=True)
class ArcSegment:
    """An arc of ``radius_m`` turning by ``angle_rad`` (signed, + = left, counter-clockwise)."""

    radius_m: float
    angle_rad: float


@dataclass(frozen=True)
class CornerSegment:
    """A zero-radius right angle: the heading jumps by ``turn`` × 90° (+1 left, −1 right) at one vertex."""

    turn: int


Segment = StraightSegment | ArcSegment | CornerSegment


@dataclass(frozen=True)
class PointList:
    """The vertices of a centreline given point by point (a point file, read)."""

    xy_m: np.ndarray  # (N, 2), N >= 2, no consecutive duplicates
    source: str  # where the points come from (the file's path), for Track.source
    line_width_m: float | None = None  # what the source says of the line width, if anything
    meta: Mapping[str, str] = field(default_factory=dict)  # the source's own metadata


@dataclass(frozen=True)
class TrackDescription:
    """A track: its centreline (``segments`` or ``points``, exactly one) and the line's look.

    ``start`` is where inline segments begin (``None``: the origin, heading along +x); a point
    list is moved rigidly so that its first point and first direction match ``start`` when one
    is given, and left where it is when ``start`` is ``None``.
    """

    segments: tuple[Segment, ...] | None = None
    points: PointList | None = None
    closed: bool = False
    line_width_m: float = 0.019
    marker_spacing_m: float = 0.5
    start: Pose | None = None

    def __post_init__(self) -> None:
        if (self.segments is None) == (self.points is None):
            raise TrackError("a track description gives 'segments' or 'points', exactly one")
        if self.segments is not None and not self.segments:
            raise TrackError("a track description's 'segments' is empty")
