"""Building a track's centreline: vertices, arc length, heading and curvature (SI units inside).

:func:`centreline` turns a :class:`~device_models.track_description.TrackDescription` into a
:class:`Centreline`. Inline segments give straights, arcs sampled so that no chord deviates
more than :data:`SAGITTA_M` from the true arc (the arc length ``s`` is the exact one), and
zero-radius corners (the heading jumps by exactly ±90° at one vertex). A point list gives the
vertices directly; its curvature comes from chords (:func:`_chord_curvature`). A closed track
repeats its first vertex at the end (``xy[-1] == xy[0]``, ``s[-1] == length``). Problems of
the description raise :class:`~device_models.errors.TrackError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from device_models.errors import TrackError
from device_models.track_description import ArcSegment, Pose, StraightSegment, TrackDescription
from device_models.track_io import DUPLICATE_MM

SAGITTA_M = 0.04e-3  # chord-to-arc deviation of sampled arcs (< 0.05 mm)
CURVATURE_HALF_WINDOW_M = 0.025  # point files: curvature from chords of 25 mm (a 50 mm window)
CORNER_TURN_RAD = math.radians(45.0)  # point files: one vertex turning more is a zero-radius corner
CLOSE_TOL_M = 0.5e-3  # a closed segment course must end this near its start
CLOSE_HEADING_TOL_RAD = math.radians(0.5)


@dataclass
class Centreline:
    """Vertices with arc length, unwrapped heading (leaving / reaching each vertex) and curvature."""

    xy: np.ndarray
    s: np.ndarray
    heading: np.ndarray  # tangent leaving the vertex (after the turn at a corner)
    heading_in: np.ndarray  # tangent reaching the vertex (before the turn at a corner)
    curvature: np.ndarray
    corners: np.ndarray  # vertex indices of zero-radius corners
    corner_turns: np.ndarray  # +1 left, -1 right

    @property
    def length_m(self) -> float:
        return float(self.s[-1])


def centreline(description: TrackDescription) -> Centreline:
    """The centreline of ``description`` (:class:`TrackError` if its segments do not make one)."""
    if description.segments is not None:
        return _segment_centreline(description)
    assert description.points is not None  # the description has one or the other
    xy = description.points.xy_m
    if description.start is not None:
        xy = _place(xy, description.start)
    return _point_centreline(xy, description.closed)


def _place(xy: np.ndarray, start: Pose) -> np.ndarray:
    """Move a point list rigidly so that its first point and first direction match ``start``."""
    d = xy[1] - xy[0]
    rot = start.heading_rad - math.atan2(d[1], d[0])
    c, s = math.cos(rot), math.sin(rot)
    local = xy - xy[0]
    return np.column_stack([c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1]]) + \
        np.array([start.x_m, start.y_m])


class _SegmentBuilder:
    """Walks the inline segments from the start pose, appending vertices."""

    def __init__(self, x: float, y: float, heading: float) -> None:
        self.x, self.y, self.th, self.s = x, y, heading, 0.0
        self.xy, self.ss, self.heading, self.heading_in, self.curvature = [(x, y)], [0.0], [heading], [heading], [0.0]
        self.corners: list[int] = []
        self.turns: list[int] = []
        self.last_corner = False

    def add(self, x: float, y: float, ds: float, heading: float, curvature: float) -> None:
        self.x, self.y, self.th = x, y, heading
        self.s += ds
        self.xy.append((x, y))
        self.ss.append(self.s)
        self.heading.append(heading)
        self.heading_in.append(heading)
        self.curvature.append(curvature)

    def straight(self, length: float) -> None:
        self.curvature[-1] = 0.0  # a vertex carries the curvature of the segment leaving it
        self.add(self.x + length * math.cos(self.th), self.y + length * math.sin(self.th), length, self.th, 0.0)
        self.last_corner = False

    def arc(self, radius: float, angle: float) -> None:
        side = math.copysign(1.0, angle)
        n = max(1, math.ceil(abs(angle) / (2.0 * math.acos(max(-1.0, 1.0 - SAGITTA_M / radius)))))
        cx, cy = self.x - side * radius * math.sin(self.th), self.y + side * radius * math.cos(self.th)
        th0, k = self.th, side / radius
        self.curvature[-1] = k
        for i in range(1, n + 1):
            th = th0 + angle * i / n
            self.add(cx + side * radius * math.sin(th), cy - side * radius * math.cos(th),
                     radius * abs(angle) / n, th, k)
        self.last_corner = False

    def corner(self, turn: int, where: str) -> None:
        if len(self.xy) == 1:
            raise TrackError(f"{where}: a course cannot start with a corner")
        if self.last_corner:
            raise TrackError(f"{where}: two corners in a row (a corner needs a segment on each side)")
        self.th += turn * math.pi / 2.0
        self.heading[-1] = self.th
        self.corners.append(len(self.xy) - 1)
        self.turns.append(turn)
        self.last_corner = True

    def close(self) -> None:
        """Snap the end onto the start; the end heading must continue into the start heading."""
        gap = math.hypot(self.x - self.xy[0][0], self.y - self.xy[0][1])
        if gap > CLOSE_TOL_M:
            raise TrackError(f"track.segments: the course is closed but its end is {gap * 1000:.1f} mm from its start "
                           f"(turns sum to {math.degrees(self.th - self.heading[0]):.1f}°)")
        mismatch = wrap(self.th - self.heading[0])
        if abs(mismatch) > CLOSE_HEADING_TOL_RAD:
            raise TrackError(f"track.segments: the course is closed but its end heading differs from the start "
                           f"heading by {math.degrees(mismatch):.1f}°")
        self.xy[-1] = self.xy[0]
        self.curvature[-1] = self.curvature[0]

    def polyline(self) -> Centreline:
        return Centreline(np.array(self.xy), np.array(self.ss), np.array(self.heading), np.array(self.heading_in),
                         np.array(self.curvature), np.array(self.corners, dtype=int),
                         np.array(self.turns, dtype=float))


def _segment_centreline(description: TrackDescription) -> Centreline:
    start = description.start or Pose()
    segments = description.segments or ()
    b = _SegmentBuilder(start.x_m, start.y_m, start.heading_rad)
    for i, seg in enumerate(segments):
        if isinstance(seg, StraightSegment):
            b.straight(seg.length_m)
        elif isinstance(seg, ArcSegment):
            b.arc(seg.radius_m, seg.angle_rad)
        else:
            b.corner(seg.turn, f"track.segments[{i}]")
    if b.last_corner and not description.closed:
        raise TrackError(f"track.segments[{len(segments) - 1}]: an open course cannot end with a corner")
    if description.closed:
        b.close()
    return b.polyline()


def _point_centreline(xy: np.ndarray, closed: bool) -> Centreline:
    """Heading and curvature of a point file's vertices (thesis eqs 3.2–3.5)."""
    if closed:
        if math.hypot(*(xy[-1] - xy[0])) < DUPLICATE_MM / 1000.0:
            xy = xy[:-1]
        xy = np.vstack([xy, xy[:1]])
    d = np.diff(xy, axis=0)
    ds = np.hypot(d[:, 0], d[:, 1])  # eq 3.5: Δs
    s = np.concatenate([[0.0], np.cumsum(ds)])  # s_i = s_{i-1} + Δs
    alpha = np.arctan2(d[:, 1], d[:, 0])  # eqs 3.2–3.3, with atan2
    turn = np.zeros(len(xy))  # Δα at each vertex (eq 3.4), wrapped into (−π, π]
    turn[1:-1] = wrap(np.diff(alpha))
    if closed:
        turn[0] = turn[-1] = wrap(alpha[0] - alpha[-1])
    sharp = np.abs(turn) > CORNER_TURN_RAD
    piece_dir = alpha[0] + np.concatenate([[0.0], np.cumsum(turn[1:-1])])  # unwrapped direction of each piece
    heading_in = np.concatenate([[piece_dir[0] - turn[0]], piece_dir])
    heading = np.concatenate([piece_dir, [piece_dir[-1] + turn[-1]]])
    heading[~sharp] -= turn[~sharp] / 2.0  # a vertex's tangent bisects its two pieces
    heading_in[~sharp] += turn[~sharp] / 2.0
    corners = np.flatnonzero(sharp[:-1] if closed else sharp)  # a closing corner is reported once, at vertex 0
    curvature = _chord_curvature(xy, s, closed, s[corners])
    return Centreline(xy, s, heading, heading_in, curvature, corners, np.sign(turn[corners]))


def _chord_curvature(xy: np.ndarray, s: np.ndarray, closed: bool, corner_s: np.ndarray) -> np.ndarray:
    """Curvature at each vertex: eqs 3.2–3.5 on the two chords joining vertices about h apart.

    For vertex i the chords run from the vertex nearest s_i − h to vertex i and on to
    the vertex nearest s_i + h (h = :data:`CURVATURE_HALF_WINDOW_M`); K = Δα / Δs with
    Δα the turn between the chords and Δs half the arc length spanned. Three points
    of a circle give exactly 1/R, so the curvature is exact inside an arc longer than
    2h and averaged over 2h elsewhere; a point noise σ gives a curvature noise of about
    2σ/h². The window stops at the ends of an open course and at corners (a corner
    vertex gets the curvature of the side leaving it).
    """
    n, length = len(s), s[-1]
    lo, hi = s - CURVATURE_HALF_WINDOW_M, s + CURVATURE_HALF_WINDOW_M
    if not closed:
        lo, hi = np.maximum(lo, 0.0), np.minimum(hi, length)
    if len(corner_s):
        cs = np.concatenate([corner_s - length, corner_s, corner_s + length]) if closed else corner_s
        i = np.searchsorted(cs, s, side="right")
        lo = np.maximum(lo, np.where(i > 0, cs[np.maximum(i - 1, 0)], -np.inf))
        hi = np.minimum(hi, np.where(i < len(cs), cs[np.minimum(i, len(cs) - 1)], np.inf))
    if closed:  # three laps of vertices, so that the windows need no wrapping
        ext_s = np.concatenate([s[:-1] - length, s[:-1], s[:-1] + length])
        ext_xy = np.vstack([xy[:-1], xy[:-1], xy[:-1]])
        own = np.arange(n) + n - 1
    else:
        ext_s, ext_xy, own = s, xy, np.arange(n)
    ia, ic = _nearest_index(ext_s, lo), _nearest_index(ext_s, hi)
    ib = np.where((lo < s) & (s < hi), own, _nearest_index(ext_s, (lo + hi) / 2.0))
    a, b, c = ext_xy[ia], ext_xy[ib], ext_xy[ic]
    turn = wrap(np.arctan2(c[:, 1] - b[:, 1], c[:, 0] - b[:, 0]) - np.arctan2(b[:, 1] - a[:, 1], b[:, 0] - a[:, 0]))
    ok = (ia < ib) & (ib < ic)
    return np.where(ok, turn / np.where(ok, (ext_s[ic] - ext_s[ia]) / 2.0, 1.0), 0.0)


def _nearest_index(s: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Index of the value of the sorted ``s`` nearest each ``q``."""
    j = np.clip(np.searchsorted(s, q), 1, len(s) - 1)
    return np.where(q - s[j - 1] <= s[j] - q, j - 1, j)


def wrap(angle):
    """Angle(s) wrapped into (−π, π]."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi) if isinstance(angle, np.ndarray) else \
        math.pi - (math.pi - angle) % (2.0 * math.pi)
