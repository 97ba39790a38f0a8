"""Track geometry: the centreline, its arc length, heading and curvature, and fast queries.

``make_track(description)`` turns a :class:`~device_models.track_description.TrackDescription`
(SI units: metres, radians, 1/m) into a :class:`Track`; the rig builds its description from a
scenario, checks its own limits and reads point files in ``hil.track_build``. The centreline
itself is built in :mod:`device_models.track_geometry`.

The centreline is a polyline ``xy`` (N, 2) with arc length ``s`` (N,). A closed track repeats
its first vertex at the end (``xy[-1] == xy[0]``, ``s[-1] == length_m``).

Queries: :meth:`Track.cursor` gives a :class:`TrackCursor`, a pure-Python object for
the control loop (a piece hint plus a precomputed spatial grid; see its docstring);
:meth:`Track.project` is the vectorised form for whole-run post-processing. Both
measure the true distance to the polyline: round joins on the outer side of a
vertex, distance to the end point beyond the ends of an open course. A positive
lateral distance is to the left of the line's direction of travel.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from functools import cached_property
from math import atan2, floor, hypot

import numpy as np
from scipy.spatial import cKDTree

from device_models.track_description import PointList, TrackDescription
from device_models.track_geometry import SAGITTA_M, Centreline, centreline, wrap

__all__ = ["CHUNK_M", "CLOSE_PAIR_RADIUS_M", "REACH_M", "SAGITTA_M", "Track", "TrackCursor", "close_pair_count",
           "make_track"]

COLLINEAR_TOL_M = 1e-6  # vertices this close to a straight piece are merged for the queries
SAMPLE_SPACING_M = 0.005  # dense resampling for Track.project
MAX_PIECE_M = 0.05  # longer straight pieces are cut, so that a crossing spoils few of them
CHUNK_M = 0.04  # pieces cut into chunks of at most this for the index precomputation
CELL_M = 0.02  # cursor grid cell
REACH_M = 0.12  # default cursor reach: farther points get lateral = inf
_KEY = 1 << 22  # grid key = ix * _KEY + iy
_WALK = 3  # pieces a cursor walks from its hint before asking the grid
CLOSE_PAIR_RADIUS_M = 2.0 * REACH_M + CHUNK_M  # chunks this near each other can share a cursor grid cell


def make_track(description: TrackDescription) -> Track:
    """The :class:`Track` of ``description`` (:class:`~device_models.errors.TrackError` if it makes none).

    No bounds are checked here: a caller building from untrusted input checks the centreline's
    length before the track is made (:func:`~device_models.track_geometry.centreline`, then
    :class:`Track`) and :func:`close_pair_count` before any query, as ``hil.track_build`` does.
    """
    return Track(centreline(description), description)


def close_pair_count(track: Track) -> int:
    """How many pairs of the track's :data:`CHUNK_M` chunks lie within :data:`CLOSE_PAIR_RADIUS_M`.

    A line that lies over itself again and again (hairpins on hairpins) would make the queries'
    index take minutes and gigabytes; this count (no pair is made) bounds that work beforehand.
    """
    pc = track._pieces
    mid = (pc.chunk0 + pc.chunk1) / 2.0
    return int(cKDTree(mid).count_neighbors(cKDTree(mid), CLOSE_PAIR_RADIUS_M))


class Track:
    """A track's centreline (SI units). Built by :func:`make_track`.

    Attributes: ``xy`` (N, 2) vertices, ``s`` (N,) arc length, ``heading`` (N,)
    unwrapped tangent direction at each vertex (the one leaving it at a corner),
    ``curvature`` (N,) 1/m, positive to the left (segments: exactly 1/R on arcs,
    0 on straights, each vertex the curvature of the segment leaving it; point
    files: see :func:`~device_models.track_geometry._chord_curvature`), ``length_m``, ``closed``,
    ``line_width_m`` (the description's), ``file_line_width_m`` (what a point file said, or None),
    ``markers_s`` (every marker spacing from s = 0), ``corners_s`` and ``corner_turns``
    (arc length and turn sign, +1 left / −1 right, of the zero-radius right angles;
    in a point file, any vertex turning more than 45°), ``source`` (the point file's
    path, or ``"segments"``), ``meta`` (a point file's ``# key value`` comments).
    """

    def __init__(self, line: Centreline, description: TrackDescription) -> None:
        points: PointList | None = description.points
        closed, marker_spacing_m = description.closed, description.marker_spacing_m
        self.xy, self.s, self.heading, self.curvature = line.xy, line.s, line.heading, line.curvature
        self._heading_in = line.heading_in
        self._corner_idx = line.corners
        self.length_m = float(line.s[-1])
        self.closed = closed
        self.line_width_m = description.line_width_m
        self.source = "segments" if points is None else points.source
        self.file_line_width_m = None if points is None else points.line_width_m
        self.meta = {} if points is None else dict(points.meta)
        corners_s = np.where(line.corners == len(line.s) - 1, 0.0, line.s[line.corners])  # closing corner at 0
        order = np.argsort(corners_s, kind="stable")
        self.corners_s, self.corner_turns = corners_s[order], line.corner_turns[order]
        n = int(math.floor(self.length_m / marker_spacing_m + 1e-9))
        self.markers_s = np.arange(n + 1) * marker_spacing_m
        if closed and n > 0 and abs(self.markers_s[-1] - self.length_m) < 1e-9:
            self.markers_s = self.markers_s[:-1]
        self._indexes: dict[float, _Index] = {}

    def min_radius_m(self) -> float:
        """Smallest radius of curvature, 1/max|curvature| (zero-radius corners excluded; inf if none)."""
        k = float(np.max(np.abs(self.curvature)))
        return math.inf if k == 0.0 else 1.0 / k

    def start_pose(self) -> tuple[float, float, float]:
        """(x, y, θ) of the first point, θ in (−π, π]."""
        return float(self.xy[0, 0]), float(self.xy[0, 1]), float(wrap(float(self.heading[0])))

    def pose_at(self, s):
        """(x, y, θ) at arc length ``s`` (scalar or array): on the polyline, θ interpolated, in (−π, π].

        ``s`` is clipped to [0, length_m] on an open course and wrapped on a closed one.
        """
        q = np.asarray(s, dtype=float)
        q = np.mod(q, self.length_m) if self.closed else np.clip(q, 0.0, self.length_m)
        j = np.clip(np.searchsorted(self.s, q, side="right") - 1, 0, len(self.s) - 2)
        u = (q - self.s[j]) / (self.s[j + 1] - self.s[j])
        x = self.xy[j, 0] + u * (self.xy[j + 1, 0] - self.xy[j, 0])
        y = self.xy[j, 1] + u * (self.xy[j + 1, 1] - self.xy[j, 1])
        th = wrap(np.asarray(self.heading[j] + u * (self._heading_in[j + 1] - self.heading[j])))
        if q.ndim == 0:
            return float(x), float(y), float(th)
        return x, y, th

    def cursor(self, reach_m: float = REACH_M) -> TrackCursor:
        """A new :class:`TrackCursor` (one per robot); points farther than ``reach_m`` get lateral = inf."""
        if reach_m not in self._indexes:
            self._indexes[reach_m] = _Index(self._pieces, reach_m)
        return TrackCursor(self._indexes[reach_m])

    def project(self, points) -> tuple[np.ndarray, np.ndarray]:
        """(lateral, s) of each of the (M, 2) ``points``: signed distance to the nearest line piece, arc length there.

        Candidates come from a k-d tree over a dense resampling of the centreline and are
        refined to the exact point-to-segment distance; no reach limit.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        pc = self._pieces
        lateral, s = np.empty(len(p)), np.empty(len(p))
        rows, k, n = np.arange(len(p)), 8, len(pc.samples)
        while len(rows):
            k = min(k, n)
            d, idx = pc.tree.query(p[rows], k=k)
            d, idx = d.reshape(len(rows), k), idx.reshape(len(rows), k)
            done = (d[:, -1] > d[:, 0] + SAMPLE_SPACING_M) | (k == n)  # every sample that can matter was found
            lateral[rows[done]], s[rows[done]] = pc.nearest_of(p[rows[done]], pc.sample_piece[idx[done]])
            rows, k = rows[~done], 2 * k
        return lateral, s

    def crossings(self) -> list[tuple[float, float, float, float]]:
        """Where the centreline crosses itself: (x, y, s_a, s_b) with s_a < s_b."""
        return self._pieces.crossings()

    @cached_property
    def _pieces(self) -> _Pieces:
        return _Pieces(self.xy, self.s, self.closed, self._corner_idx)


# --------------------------------------------------------------------------- query pieces (numpy side)
class _Pieces:
    """The polyline's straight pieces for the queries: collinear vertices merged, plus a dense resampling."""

    def __init__(self, xy: np.ndarray, s: np.ndarray, closed: bool, corners: np.ndarray) -> None:
        keep = _simplify(xy, np.unique(np.concatenate([[0, len(xy) - 1], corners])))
        vertex, vertex_s = _subdivide(xy[keep], s[keep], MAX_PIECE_M)
        self.closed = closed
        self.a, self.b = vertex[:-1], vertex[1:]
        d = self.b - self.a
        self.length = np.hypot(d[:, 0], d[:, 1])
        self.u = d / self.length[:, None]
        self.s0 = vertex_s[:-1]
        self.s_per_m = (vertex_s[1:] - self.s0) / self.length
        direction = np.arctan2(d[:, 1], d[:, 0])
        start_turn = np.zeros(len(self.length))  # turn at each piece's start vertex
        start_turn[1:] = wrap(np.diff(direction))
        if closed:
            start_turn[0] = wrap(direction[0] - direction[-1])
        self.end_turn = np.append(start_turn[1:], start_turn[0] if closed else 0.0)
        self.tan_start = np.tan(np.clip(start_turn, -3.14159, 3.14159) / 2.0)  # bisector slope, tan(β/2)
        self.tan_end = np.append(self.tan_start[1:], self.tan_start[0] if closed else 0.0)
        n = len(self.length)
        self.next = np.append(np.arange(1, n), 0 if closed else -1)
        self.prev = np.append(n - 1 if closed else -1, np.arange(n - 1))
        # a point nearest to a vertex is outside its turn (0: no turn there, the piece's side counts)
        self.side_end = np.where(self.next >= 0, -np.sign(self.end_turn), 0.0)
        self.side_start = np.where(self.prev >= 0, self.side_end[self.prev], 0.0)
        owner, f0, _ = _parts(self.length, SAMPLE_SPACING_M)  # samples: every part's start and each piece's end
        self.sample_piece = np.concatenate([owner, np.arange(n)])
        self.samples = np.vstack([self.a[owner] + f0[:, None] * d[owner], self.b])
        self.tree = cKDTree(self.samples)
        self.chunk_piece, f0, f1 = _parts(self.length, CHUNK_M)
        self.chunk0 = self.a[self.chunk_piece] + f0[:, None] * d[self.chunk_piece]
        self.chunk1 = self.a[self.chunk_piece] + f1[:, None] * d[self.chunk_piece]

    def __len__(self) -> int:
        return len(self.length)

    def local(self, j: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Points ``q`` (M, 2) in the frames of pieces ``j``: (t along, h to the left)."""
        r = q - self.a[j]
        u = self.u[j]
        return np.column_stack([r[:, 0] * u[:, 0] + r[:, 1] * u[:, 1], u[:, 0] * r[:, 1] - u[:, 1] * r[:, 0]])

    def nearest_of(self, p: np.ndarray, cand: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lateral, s) of points ``p`` (M, 2) to the nearest of their candidate pieces ``cand`` (M, k)."""
        r = p[:, None, :] - self.a[cand]
        u = self.u[cand]
        along = r[..., 0] * u[..., 0] + r[..., 1] * u[..., 1]
        t = np.clip(along, 0.0, self.length[cand])
        dist = np.hypot(r[..., 0] - t * u[..., 0], r[..., 1] - t * u[..., 1])
        best = np.argmin(dist, axis=1)
        rows = np.arange(len(p))
        j, r, along, t, dist = cand[rows, best], r[rows, best], along[rows, best], t[rows, best], dist[rows, best]
        side = np.where(along <= 0.0, self.side_start[j], np.where(along >= self.length[j], self.side_end[j], 0.0))
        h = self.u[j, 0] * r[:, 1] - self.u[j, 1] * r[:, 0]
        return np.where(side != 0.0, side * dist, np.copysign(dist, h)), self.s0[j] + t * self.s_per_m[j]

    def pairs(self, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """Pieces (j, i), both orders, that are not neighbours and come within about ``radius``."""
        mid = cKDTree((self.chunk0 + self.chunk1) / 2.0)
        pieces = np.sort(self.chunk_piece[mid.query_pairs(radius + CHUNK_M, output_type="ndarray")], axis=1)
        n = len(self)
        code = _unique_ints(pieces[:, 0] * n + pieces[:, 1])
        ij = np.column_stack([code // n, code % n])
        gap = ij[:, 1] - ij[:, 0]
        ij = ij[(gap > 1) & ~(self.closed & (gap == n - 1))]
        return np.concatenate([ij[:, 0], ij[:, 1]]), np.concatenate([ij[:, 1], ij[:, 0]])

    def crossings(self) -> list[tuple[float, float, float, float]]:
        """(x, y, s_a, s_b) of every point where two pieces that are not neighbours cross or touch."""
        j, i = self.pairs(0.0)
        j, i = j[j < i], i[j < i]
        ql, qr = self.local(j, self.a[i]), self.local(j, self.b[i])
        hit, t = _crossing(ql, qr, self.length[j])
        j, i, t = j[hit], i[hit], t[hit]
        point = self.a[j] + t[:, None] * self.u[j]
        s_j = self.s0[j] + t * self.s_per_m[j]
        s_i = self.s0[i] + np.clip(self.local(i, point)[:, 0], 0.0, self.length[i]) * self.s_per_m[i]
        found = {}
        for (x, y), sa, sb in zip(point.tolist(), s_j.tolist(), s_i.tolist()):
            sa, sb = min(sa, sb), max(sa, sb)
            found.setdefault((round(x, 7), round(y, 7)), (x, y, sa, sb))
        return sorted(found.values(), key=lambda c: c[2])


def _simplify(xy: np.ndarray, hard: np.ndarray) -> np.ndarray:
    """Indices of the vertices kept when collinear runs are merged (Douglas–Peucker, :data:`COLLINEAR_TOL_M`)."""
    keep = np.zeros(len(xy), dtype=bool)
    keep[hard] = True
    stack = list(zip(hard[:-1].tolist(), hard[1:].tolist()))
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        p = xy[a + 1:b]
        d = _point_segment(p, np.broadcast_to(xy[a], p.shape), np.broadcast_to(xy[b], p.shape))
        m = int(np.argmax(d))
        if d[m] > COLLINEAR_TOL_M:
            keep[a + 1 + m] = True
            stack += [(a, a + 1 + m), (a + 1 + m, b)]
    return np.flatnonzero(keep)


def _subdivide(xy: np.ndarray, s: np.ndarray, longest: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (and their s) with pieces longer than ``longest`` cut into equal parts."""
    d = np.diff(xy, axis=0)
    piece, frac, _ = _parts(np.hypot(d[:, 0], d[:, 1]), longest)
    return (np.vstack([xy[piece] + frac[:, None] * d[piece], xy[-1:]]),
            np.append(s[piece] + frac * np.diff(s)[piece], s[-1]))


def _parts(length: np.ndarray, longest: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each piece cut into equal parts no longer than ``longest``: (piece, start fraction, end fraction) per part."""
    count = np.maximum(1, np.ceil(length / longest)).astype(int)
    piece = np.repeat(np.arange(len(count)), count)
    k = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    return piece, k / count[piece], (k + 1) / count[piece]


def _unique_ints(a: np.ndarray) -> np.ndarray:
    """Sorted distinct values of an integer array."""
    a = np.sort(a)
    return a[np.r_[True, a[1:] != a[:-1]]] if len(a) else a


def _crossing(q0: np.ndarray, q1: np.ndarray, length: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Whether segments q0→q1 (in a piece's frame) cross or touch that piece [0, length] × {0}; where (t)."""
    b0, b1 = q0[:, 1], q1[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = q0[:, 0] + (q1[:, 0] - q0[:, 0]) * b0 / (b0 - b1)
    crosses = (b0 * b1 <= 0.0) & (b0 != b1) & (t >= 0.0) & (t <= length)
    collinear = (b0 == 0.0) & (b1 == 0.0) & (np.maximum(q0[:, 0], q1[:, 0]) >= 0.0) & \
        (np.minimum(q0[:, 0], q1[:, 0]) <= length)
    return crosses | collinear, np.where(crosses, t, np.clip(q0[:, 0], 0.0, length))


def _clearances(pc: _Pieces, cap: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """How far from each piece, left and right, and from each end vertex it is certainly the nearest.

    Strips: a point at lateral h inside a piece's strip is nearer to another piece i
    only if i enters the disc of radius |h| centred on it, which touches the piece's
    line. The two neighbours are left out: the bisector test of the cursor handles
    them. A lower bound first, in closed form: with i in the piece's frame and the
    whole strip [0, L] folded into the parallelogram P = i ⊖ [0, L] × {0}, i enters
    a disc first at h = min over P of (a² + b²) / 2b (the circle through the origin
    tangent to the t axis), on one of P's edges. Where that bound is below the cap,
    it is refined on the strip trimmed by the bisectors (:func:`_trimmed_clearance`).

    Vertices: a point at distance d from a vertex v, in the wedge outside the turn
    where v is the nearest point of its two pieces, has its disc of radius d inside the
    discs of the two strips at v (radius d) and the sector of radius 2d of that wedge;
    so d is safe up to the strips' clearances on that side and half the distance from
    v to any other piece inside the wedge. All values are capped at ``cap``.
    """
    n = len(pc)
    left, right = np.full(n, cap), np.full(n, cap)
    cone = np.full(n, np.inf)  # per piece: distance from its end vertex to other pieces within its wedge
    j, i = pc.pairs(2.0 * cap)
    if len(j):
        q0, q1 = pc.local(j, pc.a[i]), pc.local(j, pc.b[i])
        touching, _ = _crossing(q0, q1, pc.length[j])
        mirror = np.array([1.0, -1.0])
        for out, sign in ((left, 1.0), (right, -1.0)):
            qa, qb = (q0, q1) if sign > 0 else (q0 * mirror, q1 * mirror)
            w = _disc_clearance(qa, qb, pc.length[j])
            tan0, tan1 = sign * pc.tan_start[j], sign * pc.tan_end[j]
            near = (w < cap) & ~touching & ((tan0 > 0.0) | (tan1 > 0.0))  # only a bisector can trim the strip
            w[near] = _trimmed_clearance(qa[near], qb[near], pc.length[j][near], tan0[near], tan1[near], cap)
            np.minimum.at(out, j, np.where(touching, 0.0, w))
        for v in (np.where(pc.next[j] >= 0, j, -1), pc.prev[j]):  # the vertices at j's end and at j's start
            ok = v >= 0
            np.minimum.at(cone, v[ok], _cone_distance(pc, v[ok], i[ok]))
    return left, right, _vertex_clearances(pc, left, right, cone, cap)


def _trimmed_clearance(q0: np.ndarray, q1: np.ndarray, length: np.ndarray, tan0: np.ndarray, tan1: np.ndarray,
                       cap: float) -> np.ndarray:
    """Lowest h at which segments q0→q1 enter a disc B((t, h), h) centred in the trimmed strip.

    The strip is {0 ≤ t ≤ L, h·tan0 ≤ t ≤ L − h·tan1} on the side h > 0. φ(h) = distance
    from the segment to the strip's slice at height h, minus h, is convex (a partial
    minimum of a convex function over a convex set) with φ(0) ≥ 0: golden-section
    search finds its minimum, bisection its first root (the bound returned errs low).
    """
    t0, t1 = np.maximum(tan0, 0.0), np.maximum(tan1, 0.0)
    with np.errstate(divide="ignore"):
        top = np.minimum(cap, length / (t0 + t1))

    def phi(h):
        zero = np.zeros_like(h)
        return _segments_distance(np.column_stack([h * t0, h]), np.column_stack([length - h * t1, h + zero]),
                                  q0, q1) - h

    lo, hi = np.zeros_like(top), top.copy()
    for _ in range(32):  # golden section on a convex function: 0.618^32 ≈ 2e-7 of the range
        m1, m2 = hi - 0.618034 * (hi - lo), lo + 0.618034 * (hi - lo)
        left = phi(m1) < phi(m2)
        lo, hi = np.where(left, lo, m1), np.where(left, m2, hi)
    enters = phi(hi) < 0.0
    a, b = np.zeros_like(top), hi
    for _ in range(32):  # the first root: φ ≥ 0 on [0, a], φ(b) < 0
        mid = (a + b) / 2.0
        inside = phi(mid) < 0.0
        a, b = np.where(inside, a, mid), np.where(inside, mid, b)
    return np.where(enters, a, cap)


def _segments_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Distance between segments p0→p1 and q0→q1 (row-wise)."""
    crossing = (_cross(p1 - p0, q0 - p0) * _cross(p1 - p0, q1 - p0) < 0.0) & \
        (_cross(q1 - q0, p0 - q0) * _cross(q1 - q0, p1 - q0) < 0.0)
    ends = np.minimum.reduce([_point_segment(p0, q0, q1), _point_segment(p1, q0, q1),
                              _point_segment(q0, p0, p1), _point_segment(q1, p0, p1)])
    return np.where(crossing, 0.0, ends)


def _point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p to segments a→b (row-wise)."""
    d, r = b - a, p - a
    t = np.clip(_dot(r, d) / np.maximum(_dot(d, d), 1e-300), 0.0, 1.0)
    return np.hypot(r[:, 0] - t * d[:, 0], r[:, 1] - t * d[:, 1])


def _dot(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    return p[:, 0] * q[:, 0] + p[:, 1] * q[:, 1]


def _cross(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    return p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]


def _vertex_clearances(pc: _Pieces, left: np.ndarray, right: np.ndarray, cone: np.ndarray, cap: float) -> np.ndarray:
    """Clearance of the outer wedge at each piece's end vertex (0 where there is none)."""
    k = np.maximum(pc.next, 0)
    outer_left = pc.end_turn < 0.0  # a right turn has its wedge on the left
    sigma = np.where(outer_left, 1.0, -1.0)
    strips = np.where(outer_left, np.minimum(left, left[k]), np.minimum(right, right[k]))
    with np.errstate(divide="ignore", invalid="ignore"):  # the strip discs at v must pass the far bisectors
        before = np.where(sigma * pc.tan_start > 0.0, pc.length / (sigma * pc.tan_start), np.inf)
        after = np.where(sigma * pc.tan_end[k] > 0.0, pc.length[k] / (sigma * pc.tan_end[k]), np.inf)
    clear = np.minimum.reduce([strips, before, after, cone / 2.0, np.full(len(k), cap)])
    return np.where((pc.next >= 0) & (pc.end_turn != 0.0), clear, 0.0)


def _cone_distance(pc: _Pieces, v: np.ndarray, i: np.ndarray) -> np.ndarray:
    """Distance from the end vertex of pieces ``v`` to the part of pieces ``i`` inside its outer wedge."""
    k = pc.next[v]
    apex, u1, u2 = pc.b[v], pc.u[v], pc.u[k]
    r0, d = pc.a[i] - apex, pc.b[i] - pc.a[i]
    lo, hi = np.zeros(len(v)), np.ones(len(v))
    empty = np.zeros(len(v), dtype=bool)
    for alpha, gamma in ((_dot(r0, u1), _dot(d, u1)), (-_dot(r0, u2), -_dot(d, u2))):  # alpha + u·gamma >= 0
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = -alpha / gamma
        lo = np.where(gamma > 0.0, np.maximum(lo, bound), lo)
        hi = np.where(gamma < 0.0, np.minimum(hi, bound), hi)
        empty |= (gamma == 0.0) & (alpha < 0.0)
    u = np.clip(-_dot(r0, d) / np.maximum(_dot(d, d), 1e-300), lo, hi)
    return np.where(empty | (lo > hi), np.inf, np.hypot(r0[:, 0] + u * d[:, 0], r0[:, 1] + u * d[:, 1]))


def _disc_clearance(q0: np.ndarray, q1: np.ndarray, length: np.ndarray) -> np.ndarray:
    """min of (a² + b²) / 2b, b > 0, over the parallelogram (q0→q1) ⊖ [0, L] × {0}: see :func:`_clearances`."""
    shift = np.column_stack([length, np.zeros_like(length)])
    corners = [q0, q1, q1 - shift, q0 - shift]
    return np.minimum.reduce([_edge_clearance(corners[k], corners[(k + 1) % 4]) for k in range(4)])


def _edge_clearance(p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """min over the edge p0→p1 of (a² + b²) / 2b for b > 0: at an end, or where a circle is tangent."""
    def g(p):
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(p[:, 1] > 0.0, (p[:, 0] ** 2 + p[:, 1] ** 2) / (2.0 * p[:, 1]), np.inf)

    best = np.minimum(g(p0), g(p1))
    d = p1 - p0
    n = np.hypot(d[:, 0], d[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        dx, dy = d[:, 0] / n, d[:, 1] / n
        nx, ny = -dy, dx
        m = nx * p0[:, 0] + ny * p0[:, 1]
        for denom in (ny - 1.0, ny + 1.0):  # circle centre (0, c): its distance to the line is ±c
            c = m / denom
            delta = ny * c - m
            u = (-delta * nx - p0[:, 0]) * dx + (c - delta * ny - p0[:, 1]) * dy
            ok = (n > 0.0) & np.isfinite(c) & (c > 0.0) & (u >= 0.0) & (u <= n)
            best = np.where(ok, np.minimum(best, c), best)
    return best


def _lines(records: list[tuple], nxt: list[int]) -> list[tuple]:
    """Per piece, the *line* it belongs to: the run of consecutive collinear pieces with its clearances.

    Straights are cut into pieces of at most :data:`MAX_PIECE_M` (so that a crossing spoils
    the clearance of few of them); a run of such pieces that join without a turn, with
    equal clearances and arc length per metre, certifies a point exactly as its pieces
    together do, and its region is convex too: one fast test for a bar across a cut. A
    line record is a piece record (start, direction, length and end slopes of the run,
    index of its first piece) with four more fields: the start of each piece along it, and
    ``t_lo, t_hi, −w_right``: between the clearances and for ``t_lo ≤ t ≤ t_hi`` the bisector
    tests hold (a cheaper test first).
    """
    lines: list[tuple] = []
    n = len(records)
    j = 0
    while j < n:
        first = records[j]
        ax, ay, ux, uy, _, ta, _, wl, wr, s0, sk, _ = first
        k = j
        while k + 1 < n and nxt[k] == k + 1 and abs(records[k][6]) < 1e-12:
            _, _, _, _, _, _, _, wl2, wr2, _, sk2, _ = records[k + 1]
            if wl2 != wl or wr2 != wr or abs(sk2 - sk) > 1e-12 * sk:
                break
            k += 1
        if k == j:
            length, tb, starts = first[4], first[6], [0.0]
        else:
            last = records[k]
            bx, by = last[0] + last[2] * last[4], last[1] + last[3] * last[4]
            starts = [(r[0] - ax) * ux + (r[1] - ay) * uy for r in records[j:k + 1]]
            starts[0] = 0.0
            length, tb = (bx - ax) * ux + (by - ay) * uy, last[6]
        w = max(wl, wr)  # within the clearances, the bisector tests hold for t in [t_lo, t_hi]
        t_lo, t_hi = max(0.0, w * abs(ta)), min(length, length - w * abs(tb))
        line = (ax, ay, ux, uy, length, ta, tb, wl, wr, s0, sk, j, starts, t_lo, t_hi, -wr)
        lines += [line] * (k + 1 - j)
        j = k + 1
    return lines


def _arc_runs(pc: _Pieces, records: list[tuple], vertices: list[tuple | None]) -> list[tuple | None]:
    """Per piece, the polar lookup of the sampled arc it belongs to, or None.

    The chords of an arc sampled at equal angles form a regular polygon: the bisectors
    at its inner vertices all pass through the arc's centre C, so the chord whose
    bisector wedge holds a point is ``⌊(polar angle about C − a0)/δ⌋`` chords from the
    run's first one (a0 the polar angle of its start), δ being the chords' common central
    angle. A run is a string of
    three or more consecutive pieces whose end bisectors meet at one centre (to 1e-10
    of the radius), with equal lengths and central angles (to 1e-10): the arcs of
    segment courses (all but their first and last chord, whose outer bisector is not
    radial); point files rarely have one. The lookup is the tuple
    ``(cx, cy, cos μ, sin μ, ±1/δ, count/2, count, chords, L, w_left, w_right, s_per_m, first, verts,
    v_clear, side, before, after)``, in the frame about C turned to the run's middle direction μ
    (where the run's polar angles do not wrap): a point at ``d`` in that frame lies in chord
    ``⌊atan2(d_y, d_x)·(±1/δ) + count/2⌋``, the sign following the turn so that chords count
    along the course; ``chords[m] = (ux, uy, K, T, s0)`` gives chord m's frame (``t = d·u + T``
    along it, ``h = u × d + K`` to its left), ``verts[m] = (vx, vy, s)`` the vertex starting
    chord m (``verts[count]`` ends the run). L, the strip and vertex clearances (the run's
    smallest), the arc length per chord metre and the lateral sign outside the turn are the
    run's; ``before`` and ``after`` the records of the pieces on either side, the arc's end
    chords: these get the run's lookup too (the cursor then tests them as ordinary pieces).
    """
    n = len(pc)
    runs: list[tuple | None] = [None] * n
    ta, tb = pc.tan_start, pc.tan_end
    ok = (ta * tb > 0.0) & (np.abs(ta + tb) > 1e-12)
    with np.errstate(divide="ignore", invalid="ignore"):
        hc = np.where(ok, pc.length / (ta + tb), 0.0)  # the bisectors meet at (t, h) = (hc·ta, hc), piece frame
    centre = pc.a + (hc * ta)[:, None] * pc.u + hc[:, None] * np.column_stack([-pc.u[:, 1], pc.u[:, 0]])
    same = ok[:-1] & ok[1:] & (np.sign(ta[:-1]) == np.sign(ta[1:])) & \
        (np.hypot(*(centre[1:] - centre[:-1]).T) <= 1e-10 * np.abs(hc[:-1]))
    j = 0
    while j < n:
        k = j
        while k < n - 1 and same[k]:
            k += 1
        before, after = int(pc.prev[j]), int(pc.next[k])
        if k - j >= 2 and before >= 0 and after >= 0:  # pieces j..k
            run = _arc_run(records, vertices, j, k + 1, before, after, centre[j:k + 1].mean(axis=0).tolist(),
                           1.0 if ta[j] > 0.0 else -1.0)
            if run is not None:
                runs[j:k + 1] = [run] * (k + 1 - j)
                for e in (before, after):  # the arc's end chords: their own tests, but the arc's lookup
                    if runs[e] is None and abs(records[e][4] - run[8]) <= 1e-10 * run[8]:
                        runs[e] = run
        j = k + 1
    return runs


def _arc_run(records: list[tuple], vertices: list[tuple | None], first: int, stop: int, before: int, after: int,
             centre: list[float], sign: float) -> tuple | None:
    """The lookup of :func:`_arc_runs` for the chords ``first..stop-1`` about ``centre`` (None if irregular)."""
    cx, cy = centre
    chords = records[first:stop]
    ends = [vertices[before]] + vertices[first:stop]  # the vertex records at each chord's start, and the last end
    if any(v is None for v in ends):
        return None
    steps, rows = [], []
    for ax, ay, ux, uy, length, _, _, _, _, s0, _, _ in chords:
        bx, by = ax + ux * length, ay + uy * length
        ra, rb = (ax - cx, ay - cy), (bx - cx, by - cy)
        steps.append(abs(math.atan2(ra[0] * rb[1] - ra[1] * rb[0], ra[0] * rb[0] + ra[1] * rb[1])))
        rows.append((ux, uy, (cy - ay) * ux - (cx - ax) * uy, (cx - ax) * ux + (cy - ay) * uy, s0))
    delta = sum(steps) / len(steps)
    lengths = [c[4] for c in chords]
    if max(steps) - min(steps) > 1e-10 * delta or max(lengths) - min(lengths) > 1e-10 * lengths[0] or \
            delta * len(steps) >= 2.0 * math.pi:
        return None
    mid = math.atan2(chords[0][1] - cy, chords[0][0] - cx) + sign * delta * len(chords) / 2.0
    cm, sm = math.cos(mid), math.sin(mid)  # the frame about C turned to the run's middle: no wrap of its angles
    rows = [(ux * cm + uy * sm, uy * cm - ux * sm, kh, kt, s0) for ux, uy, kh, kt, s0 in rows]
    verts = [((v[0] - cx) * cm + (v[1] - cy) * sm, (v[1] - cy) * cm - (v[0] - cx) * sm, v[7]) for v in ends]
    return (cx, cy, cm, sm, sign / delta, len(chords) / 2.0, len(chords), rows, min(lengths),
            min(c[7] for c in chords), min(c[8] for c in chords), min(c[10] for c in chords), first, verts,
            min(v[6] for v in ends), -sign, records[before], records[after])


# --------------------------------------------------------------------------- the cursor (pure Python)
class _Index:
    """Per reach: the piece records of the cursor and the spatial grid of candidate pieces.

    A piece record is a tuple ``(ax, ay, ux, uy, L, tan0, tan1, w_left, w_right, s0,
    s_per_m, j)``: start point, unit direction, length, bisector slopes at both ends,
    clearances (see :func:`_clearances`), arc length at the start, index. The grid maps
    each cell (:data:`CELL_M`) within reach of the line to every piece that can be the
    nearest for some point of the cell: those within d0 + cell·√2 of its centre, d0
    being the centre's distance to the line.
    """

    def __init__(self, pc: _Pieces, reach: float) -> None:
        self.reach = reach
        left, right, vertex = _clearances(pc, reach)
        cols = (pc.a[:, 0], pc.a[:, 1], pc.u[:, 0], pc.u[:, 1], pc.length, pc.tan_start, pc.tan_end, left, right,
                pc.s0, pc.s_per_m)
        self.records = [r + (j,) for j, r in enumerate(zip(*(c.tolist() for c in cols)))]
        k = np.maximum(pc.next, 0)
        cols = (pc.b[:, 0], pc.b[:, 1], pc.u[:, 0], pc.u[:, 1], pc.u[k, 0], pc.u[k, 1], vertex, pc.s0[k],
                pc.side_end)
        self.vertices = [r if nxt >= 0 else None for r, nxt in zip(zip(*(c.tolist() for c in cols)), pc.next)]
        self.side_start, self.side_end = pc.side_start.tolist(), pc.side_end.tolist()
        self.next, self.prev = pc.next.tolist(), pc.prev.tolist()
        self.closed = pc.closed
        lo = np.minimum(pc.a.min(axis=0), pc.b.min(axis=0)) - reach - 3.0 * CELL_M
        hi = np.maximum(pc.a.max(axis=0), pc.b.max(axis=0)) + reach + 3.0 * CELL_M
        self.x0, self.y0, self.x1, self.y1 = float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])
        self.ox, self.oy = self.x0 - CELL_M, self.y0 - CELL_M  # every cell index is >= 1
        self.grid = self._grid(pc)
        self.arcs = _arc_runs(pc, self.records, self.vertices)
        self.lines = _lines(self.records, self.next)

    def _grid(self, pc: _Pieces) -> dict[int, tuple]:
        reach = self.reach
        piece, c0, c1 = pc.chunk_piece, pc.chunk0, pc.chunk1  # the cells around each chunk's bounding box
        origin = np.array([self.ox, self.oy])
        lo = np.floor((np.minimum(c0, c1) - reach - CELL_M - origin) / CELL_M).astype(np.int64)
        hi = np.floor((np.maximum(c0, c1) + reach + CELL_M - origin) / CELL_M).astype(np.int64)
        size = hi - lo + 1
        count = size[:, 0] * size[:, 1]
        owner = np.repeat(np.arange(len(piece)), count)
        off = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
        ix = lo[owner, 0] + off // size[owner, 1]
        iy = lo[owner, 1] + off % size[owner, 1]
        n = len(pc)
        pair = _unique_ints((ix * _KEY + iy) * n + piece[owner])
        key, j = pair // n, pair % n
        centre = origin + (np.column_stack([key // _KEY, key % _KEY]) + 0.5) * CELL_M
        lat, _ = pc.nearest_of(centre, j[:, None])
        dist = np.abs(lat)
        starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
        d0 = np.repeat(np.minimum.reduceat(dist, starts), np.diff(np.r_[starts, len(key)]))
        ok = (d0 <= reach + CELL_M / math.sqrt(2.0)) & (dist <= d0 + CELL_M * math.sqrt(2.0))
        return self._cells(key[ok], j[ok])

    def _cells(self, key: np.ndarray, j: np.ndarray) -> dict[int, tuple]:
        """key → tuple of piece records; equal candidate sets share one tuple."""
        grid: dict[int, tuple] = {}
        shared: dict[tuple, tuple] = {}
        bounds = np.flatnonzero(np.r_[True, key[1:] != key[:-1], True])
        js = j.tolist()
        for a, b, k in zip(bounds[:-1].tolist(), bounds[1:].tolist(), key[bounds[:-1]].tolist()):
            ids = tuple(js[a:b])
            if ids not in shared:
                shared[ids] = tuple(self.records[i] for i in ids)
            grid[k] = shared[ids]
        return grid

    def locate(self, x: float, y: float, piece: tuple, t: float) -> tuple[float, float, tuple]:
        """(lateral, s, piece) when ``piece`` failed the fast test: walk to the vertex or piece next to it.

        Up to :data:`_WALK` steps forward or backward along the course, each testing the
        vertex passed (its outer wedge, within its clearance) and then the next piece;
        the grid's candidates (:meth:`exact`) when that finds nothing.
        """
        for _ in range(_WALK):
            ax, ay, ux, uy, length, ta, tb, wl, wr, s0, sk, j = piece
            h = ux * (y - ay) - uy * (x - ax)
            if h * ta <= t <= length - h * tb and 0.0 <= t <= length:
                break  # in the strip but beyond its clearance: walking will not help
            if t > 0.5 * length:
                k, v = self.next[j], self.vertices[j]
            else:
                k = self.prev[j]
                v = self.vertices[k] if k >= 0 else None
            if v is None:
                break
            vx, vy, u1x, u1y, u2x, u2y, clear, sv, side = v
            dx, dy = x - vx, y - vy
            if dx * u1x + dy * u1y >= 0.0 >= dx * u2x + dy * u2y:  # in the vertex's wedge
                d = math.hypot(dx, dy)
                if d > clear:
                    break
                return side * d, sv, piece
            piece = self.records[k]
            ax, ay, ux, uy, length, ta, tb, wl, wr, s0, sk, j = piece
            dx, dy = x - ax, y - ay
            t = ux * dx + uy * dy
            h = ux * dy - uy * dx
            if 0.0 <= t <= length and h * ta <= t <= length - h * tb and -wr <= h <= wl:
                return h, s0 + t * sk, piece
        return self.exact(x, y, piece)

    def exact(self, x: float, y: float, hint: tuple) -> tuple[float, float, tuple]:
        """(lateral, s, piece) of the nearest of the cell's candidates; (inf, nan, hint) beyond reach."""
        if not (self.x0 <= x <= self.x1 and self.y0 <= y <= self.y1):
            return math.inf, math.nan, hint
        cands = self.grid.get(int((x - self.ox) / CELL_M) * _KEY + int((y - self.oy) / CELL_M))
        if cands is None:
            return math.inf, math.nan, hint
        best, lateral, s, found = math.inf, math.inf, math.nan, hint
        for piece in cands:
            d, lat, ps = self.measure(piece, x, y)
            if d < best:
                best, lateral, s, found = d, lat, ps, piece
        return (lateral, s, found) if best <= self.reach else (math.inf, math.nan, found)

    def measure(self, piece: tuple, x: float, y: float) -> tuple[float, float, float]:
        """(distance, lateral, s) from (x, y) to a piece; at an end vertex the side is outside its turn."""
        ax, ay, ux, uy, length, _, _, _, _, s0, sk, j = piece
        dx, dy = x - ax, y - ay
        t = ux * dx + uy * dy
        h = ux * dy - uy * dx
        if t <= 0.0:
            d, t, side = math.hypot(dx, dy), 0.0, self.side_start[j]
        elif t >= length:
            d, t, side = math.hypot(dx - ux * length, dy - uy * length), length, self.side_end[j]
        else:
            d, side = abs(h), 0.0
        return d, side * d if side else math.copysign(d, h), s0 + t * sk

    def pieces(self, x: float, y: float, reach: float) -> list[tuple[float, float]]:
        near: dict[int, tuple[float, float, float]] = {}
        for ix in range(int((x - reach - self.ox) / CELL_M), int((x + reach - self.ox) / CELL_M) + 1):
            for iy in range(int((y - reach - self.oy) / CELL_M), int((y + reach - self.oy) / CELL_M) + 1):
                for piece in self.grid.get(ix * _KEY + iy, ()):
                    if piece[11] not in near:
                        near[piece[11]] = self.measure(piece, x, y)
        runs = self._runs(sorted(j for j, v in near.items() if v[0] <= reach))
        best = [min((near[j] for j in run), key=lambda v: v[0]) for run in runs]
        return [(lat, s) for _, lat, s in sorted(best)]

    def _runs(self, js: list[int]) -> list[list[int]]:
        """Consecutive piece indices grouped (wrapping around on a closed track)."""
        runs: list[list[int]] = []
        for j in js:
            if runs and j == runs[-1][-1] + 1:
                runs[-1].append(j)
            else:
                runs.append([j])
        if self.closed and len(runs) > 1 and runs[0][0] == 0 and runs[-1][-1] == len(self.records) - 1:
            runs[0] = runs.pop() + runs[0]
        return runs


class TrackCursor:
    """Fast nearest-line queries for one robot, in pure Python floats.

    Each query first tries the piece of the previous query (the *hint*): a point is
    taken as nearest to that piece without looking further when it lies in the
    piece's strip, on the piece's side of the angle bisectors at both end vertices,
    and within the piece's clearance (see :func:`_clearances`). Otherwise the cursor
    walks along the course (:meth:`_Index.locate`: the vertex passed, whose round join
    holds the points outside its turn, then the next piece), and last asks the grid
    cell's candidates. Results are exact either way: the true distance to the
    polyline. ``nearest_many`` takes its points in order, each starting from the piece
    of the one before, and keeps its own hint (the piece of its first point) apart
    from ``nearest``'s, so a bar query and a bar-centre query do not disturb each other.
    ``nearest_bar`` is the per-step query of a sensor bar (its centre and its collinear
    sensors at once), with a hint of its own: the World's.
    """

    __slots__ = ("_index", "_hint", "_hint_many", "_hint_bar", "_arcs", "_records", "_lines", "_locate", "_next",
                 "_prev", "reach_m")

    def __init__(self, index: _Index) -> None:
        self._index = index
        self._hint = self._hint_many = index.records[0]
        self._hint_bar = index.lines[0]
        self._arcs, self._records, self._lines, self._locate = index.arcs, index.records, index.lines, index.locate
        self._next, self._prev = index.next, index.prev
        self.reach_m = index.reach

    def nearest(self, x: float, y: float) -> tuple[float, float]:
        """(lateral_m, s_m) of the nearest line point; (inf, nan) beyond reach."""
        ax, ay, ux, uy, length, ta, tb, wl, wr, s0, sk, _ = self._hint
        dx = x - ax
        dy = y - ay
        t = ux * dx + uy * dy
        h = ux * dy - uy * dx
        if 0.0 <= t <= length and h * ta <= t <= length - h * tb and -wr <= h <= wl:
            return h, s0 + t * sk
        lateral, s, self._hint = self._index.locate(x, y, self._hint, t)
        return lateral, s

    def nearest_many(self, xs, ys, out_lateral: list, out_s: list) -> None:
        """:meth:`nearest` of each point (xs[k], ys[k]), written to out_lateral[k], out_s[k]."""
        locate = self._index.locate
        piece = self._hint_many
        ax, ay, ux, uy, length, ta, tb, wl, wr, s0, sk, _ = piece
        for k in range(len(xs)):
            x = xs[k]
            y = ys[k]
            dx = x - ax
            dy = y - ay
            t = ux * dx + uy * dy
            h = ux * dy - uy * dx
            if 0.0 <= t <= length and h * ta <= t <= length - h * tb and -wr <= h <= wl:
                out_lateral[k] = h
                out_s[k] = s0 + t * sk
            else:
                out_lateral[k], out_s[k], piece = locate(x, y, piece, t)
                ax, ay, ux, uy, length, ta, tb, wl, wr, s0, sk, _ = piece
                if k == 0:
                    self._hint_many = piece

    def nearest_bar(self, xb: float, yb: float, cos_th: float, sin_th: float, offsets,
                    out_lateral: list, out_s: list, near_m: float = 0.0) -> tuple[float, float, int, int]:
        """The sensor-bar query: :meth:`nearest` of the bar centre and of each sensor.

        The sensors lie on the bar's line, sensor k at ``offsets[k]`` (ascending, + = left)
        along the left normal ``(−sin θ, cos θ)`` of the heading from the centre
        ``(xb, yb)``; their (lateral_m, s_m) go to ``out_lateral[k]``, ``out_s[k]``. Returns
        the centre's ``(lateral_m, s_m)`` and a range ``first, stop`` of sensors holding
        every sensor nearer than ``near_m`` to the line (a superset: all of them unless
        it comes for free).

        The fast test of a piece (see :meth:`nearest`) accepts a convex region of the
        plane, a strip trimmed by two bisectors and two clearances, and so does that of a
        *line*, a run of collinear pieces with equal clearances (:attr:`_Index.lines`).
        So when the hint line passes it for the two end sensors it holds the whole bar:
        then every sensor is one multiply-add from the centre's coordinates along the line.
        Otherwise the sensors are taken in order: on a sampled arc each by the polar angle
        of its chord (:func:`_arc_runs`), elsewhere each from the piece of the one before,
        then :meth:`_Index.locate`. The same answers as :meth:`nearest` point by point,
        to rounding.
        """
        line = self._hint_bar
        arcs = self._arcs
        arc = arcs[line[11]]
        if arc is None:
            ax, ay, ux, uy, length, ta, tb, wl, wr, s0, sk, j, starts, t_lo, t_hi, nwr = line
            dx = xb - ax
            dy = yb - ay
            tc = ux * dx + uy * dy  # the centre in the line's frame, and the rates per metre of offset
            hc = ux * dy - uy * dx
            gt = uy * cos_th - ux * sin_th
            gh = ux * cos_th + uy * sin_th
            o = offsets[0]
            t0 = t = tc + o * gt
            h = hc + o * gh
            if nwr <= h <= wl and (t_lo <= t <= t_hi or 0.0 <= t <= length and h * ta <= t <= length - h * tb):
                o = offsets[-1]
                t = tc + o * gt
                h = hc + o * gh
                if nwr <= h <= wl and (t_lo <= t <= t_hi or 0.0 <= t <= length and h * ta <= t <= length - h * tb):
                    sc = s0 + tc * sk
                    gs = gt * sk
                    for k, o in enumerate(offsets):
                        out_lateral[k] = hc + o * gh
                        out_s[k] = sc + o * gs
                    if gh > 0.0:  # |hc + o·gh| < near_m for o in (lo, hi)
                        lo = (-near_m - hc) / gh
                        hi = (near_m - hc) / gh
                    elif gh < 0.0:
                        lo = (near_m - hc) / gh
                        hi = (-near_m - hc) / gh
                    else:
                        return hc, sc, 0, k + 1
                    return hc, sc, bisect_left(offsets, lo - 1e-9), bisect_right(offsets, hi + 1e-9)
            i = bisect_right(starts, t0)  # the line's piece along sensor 0
            piece = self._records[j + i - 1 if i else j]
            arc = arcs[piece[11]]
        else:
            piece = self._records[line[11]]
        # Sensor by sensor. On a sampled arc each sensor's chord comes from its polar angle; on a
        # line each sensor is tested against the line of the one before, and a line that holds the
        # last sensor too holds all those between (convexity). The rest: the piece a sensor's
        # coordinates point to, then Index.locate.
        records, lines, locate, nxt, prv = self._records, self._lines, self._locate, self._next, self._prev
        n = len(offsets)
        o_last = offsets[-1]
        if arc is None:
            ax, ay, ux, uy, length, ta, tb, wl, wr, s0, sk, j, starts, t_lo, t_hi, nwr = lines[piece[11]]
            dx = xb - ax
            dy = yb - ay
            tc = ux * dx + uy * dy
            hc = ux * dy - uy * dx
            gt = uy * cos_th - ux * sin_th
            gh = ux * cos_th + uy * sin_th
        else:
            cx, cy, cm, sm, per_rad, half, count, chords, length, wl, wr, sk, first, verts, v_clear, side, \
                before, after = arc
            nwr = -wr
            dx = xb - cx  # the bar centre and direction in the arc's frame
            dy = yb - cy
            dxb = dx * cm + dy * sm
            dyb = dy * cm - dx * sm
            sp = sin_th * cm - cos_th * sm
            cp = cos_th * cm + sin_th * sm
        for k, o in enumerate(offsets):
            if arc is not None:
                dx = dxb - o * sp
                dy = dyb + o * cp
                m = floor(atan2(dy, dx) * per_rad + half)
                if 0 <= m < count:
                    ux, uy, kh, kt, s0 = chords[m]
                    t = dx * ux + dy * uy + kt
                    if 0.0 <= t <= length:  # in the chord's wedge by construction
                        h = ux * dy - uy * dx + kh
                        if nwr <= h <= wl:
                            out_lateral[k] = h
                            out_s[k] = s0 + t * sk
                            continue
                    else:  # beyond the chord's end, so outside the turn: the vertex's round join
                        vx, vy, sv = verts[m + 1] if t > 0.0 else verts[m]
                        h = hypot(dx - vx, dy - vy)
                        if h <= v_clear:
                            out_lateral[k] = side * h
                            out_s[k] = sv
                            continue
                    piece = records[first + m]  # beyond the clearance: walk from the chord
                else:  # past an end of the inner chords: from the arc's end chord there
                    piece = after if m >= count else before
                x = xb - o * sin_th
                y = yb + o * cos_th
            else:
                t = tc + o * gt
                h = hc + o * gh
                if nwr <= h <= wl and (t_lo <= t <= t_hi or 0.0 <= t <= length and h * ta <= t <= length - h * tb):
                    out_lateral[k] = h
                    out_s[k] = s0 + t * sk
                    if k == 0:
                        self._hint_bar = lines[j]
                    continue
                x = xb - o * sin_th
                y = yb + o * cos_th
                if t > length:  # the piece there: past the line's end, along it, before its start
                    i = j + len(starts) - 1
                    i = nxt[i] if nxt[i] >= 0 else i
                elif t >= 0.0:
                    i = j + bisect_right(starts, t) - 1
                else:
                    i = prv[j] if prv[j] >= 0 else j
                piece = records[i]
                a = arcs[piece[11]]
                if a is not None:  # onto a sampled arc: the chord of the polar angle
                    dx = x - a[0]
                    dy = y - a[1]
                    m = floor(atan2(dy * a[2] - dx * a[3], dx * a[2] + dy * a[3]) * a[4] + a[5])
                    if 0 <= m < a[6]:
                        piece = records[a[12] + m]
            px, py, ux, uy, pl, pta, ptb, pwl, pwr, ps0, psk, pj = piece
            dx = x - px
            dy = y - py
            t = ux * dx + uy * dy
            h = ux * dy - uy * dx
            if 0.0 <= t <= pl and h * pta <= t <= pl - h * ptb and -pwr <= h <= pwl:
                out_lateral[k] = h
                out_s[k] = ps0 + t * psk
            else:
                out_lateral[k], out_s[k], piece = locate(x, y, piece, t)
                pj = piece[11]
            if k == 0:
                self._hint_bar = lines[pj]
            arc = arcs[pj]
            if arc is not None:
                cx, cy, cm, sm, per_rad, half, count, chords, length, wl, wr, sk, first, verts, v_clear, side, \
                    before, after = arc
                nwr = -wr
                dx = xb - cx
                dy = yb - cy
                dxb = dx * cm + dy * sm
                dyb = dy * cm - dx * sm
                sp = sin_th * cm - cos_th * sm
                cp = cos_th * cm + sin_th * sm
                continue
            ax, ay, ux, uy, length, ta, tb, wl, wr, s0, sk, j, starts, t_lo, t_hi, nwr = lines[pj]
            dx = xb - ax
            dy = yb - ay
            tc = ux * dx + uy * dy
            hc = ux * dy - uy * dx
            gt = uy * cos_th - ux * sin_th
            gh = ux * cos_th + uy * sin_th
            if k + 1 == n:
                break
            o = offsets[k + 1]  # does this line hold the next sensor and the last, so all between?
            t = tc + o * gt
            h = hc + o * gh
            if nwr <= h <= wl and (t_lo <= t <= t_hi or 0.0 <= t <= length and h * ta <= t <= length - h * tb):
                t = tc + o_last * gt
                h = hc + o_last * gh
                if nwr <= h <= wl and (t_lo <= t <= t_hi or 0.0 <= t <= length and h * ta <= t <= length - h * tb):
                    sc = s0 + tc * sk
                    gs = gt * sk
                    for rest in range(k + 1, n):
                        o = offsets[rest]
                        out_lateral[rest] = hc + o * gh
                        out_s[rest] = sc + o * gs
                    break
        if arc is not None:  # the centre on the arc too?
            m = floor(atan2(dyb, dxb) * per_rad + half)
            if 0 <= m < count:
                ux, uy, kh, kt, s0 = chords[m]
                t = dxb * ux + dyb * uy + kt
                if 0.0 <= t <= length:
                    h = ux * dyb - uy * dxb + kh
                    if nwr <= h <= wl:
                        return h, s0 + t * sk, 0, n
        lateral, s = self.nearest(xb, yb)
        return lateral, s, 0, n

    def pieces(self, x: float, y: float, reach_m: float) -> list[tuple[float, float]]:
        """(lateral_m, s_m) of each distinct line piece within ``reach_m``, nearest first.

        A distinct piece is a run of consecutive polyline pieces within reach (the two
        branches of a self-crossing are two); its entry is its point nearest (x, y).
        ``reach_m`` may not exceed the cursor's reach.
        """
        if reach_m > self.reach_m:
            raise ValueError(f"reach {reach_m} m exceeds the cursor's reach {self.reach_m} m")
        return self._index.pieces(x, y, reach_m)
