"""Track geometry: the centreline, its arc length, heading and curvature, and fast queries.

``make_track(description)`` turns a :class:`~device_models.track_description.TrackDescription`
(SI units: metres, radians, 1/m) into a :class:`Track`; the rig builds its description from a
scenario, checks its own limits and reads point files in ``hil.track_build``. The work is split
by job over these modules:

- :mod:`device_models.track_description`: the plain description (segments, point list, look);
- :mod:`device_models.track_geometry`: building the centreline (segments, point lists, curvature);
- :mod:`device_models.track_io`: parsing point files (CSV/TSV text);
- :mod:`device_models.track_pieces`: the straight pieces of the queries, the projection, crossings;
- :mod:`device_models.track_clearance`: how far each piece and vertex is certainly the nearest;
- :mod:`device_models.track_index`: the cursor's records, lines, arc lookups and grid;
- :mod:`device_models.track_cursor`: the per-step queries (:class:`TrackCursor`).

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

import hashlib
import math
from collections import OrderedDict
from functools import cached_property

import numpy as np

from device_models.track_cursor import TrackCursor
from device_models.track_description import PointList, TrackDescription
from device_models.track_geometry import SAGITTA_M, Centreline, centreline, wrap
from device_models.track_index import CELL_M, REACH_M, TrackIndex
from device_models.track_pieces import CHUNK_M, SAMPLE_SPACING_M, QueryPieces

__all__ = ["CELL_M", "CHUNK_M", "CLOSE_PAIR_RADIUS_M", "REACH_M", "SAGITTA_M", "SAMPLE_SPACING_M", "Track",
           "TrackCursor", "close_pair_count", "make_track"]

CLOSE_PAIR_RADIUS_M = 2.0 * REACH_M + CHUNK_M  # chunks this near each other can share a cursor grid cell
SHARED_GEOMETRIES = 4  # query structures kept per process for tracks of the same centreline (LRU)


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
    return track._pieces.close_pair_count(CLOSE_PAIR_RADIUS_M)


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
        indexes = self._shared[1]
        if reach_m not in indexes:
            indexes[reach_m] = TrackIndex(self._pieces, reach_m)
        return TrackCursor(indexes[reach_m])

    def project(self, points) -> tuple[np.ndarray, np.ndarray]:
        """(lateral, s) of each of the (M, 2) ``points``: signed distance to the nearest line piece, arc length there.

        Candidates come from a k-d tree over a dense resampling of the centreline (every
        :data:`SAMPLE_SPACING_M`) and are refined to the exact point-to-segment distance; no reach limit.
        """
        return self._pieces.project(np.asarray(points, dtype=float).reshape(-1, 2))

    def crossings(self) -> list[tuple[float, float, float, float]]:
        """Where the centreline crosses itself: (x, y, s_a, s_b) with s_a < s_b."""
        return self._pieces.crossings()

    @property
    def _pieces(self) -> QueryPieces:
        return self._shared[0]

    @cached_property
    def _shared(self) -> tuple[QueryPieces, dict[float, TrackIndex]]:
        """The query pieces and cursor indexes of this centreline, shared by every track of the process
        with the same one: building them takes ~0.3–1 s, and runs of a sweep, a budget or a test suite
        load the same course again and again (in a worker, from a pickle). They are read-only."""
        key = _geometry_key(self.xy, self.s, self.closed, self._corner_idx)
        shared = _SHARED.get(key)
        if shared is None:
            shared = _SHARED[key] = (QueryPieces(self.xy, self.s, self.closed, self._corner_idx), {})
            while len(_SHARED) > SHARED_GEOMETRIES:
                _SHARED.popitem(last=False)
        _SHARED.move_to_end(key)
        return shared

    def __getstate__(self) -> dict:
        """Pickled without the query structures: the receiving process builds or shares its own."""
        state = self.__dict__.copy()
        state.pop("_shared", None)
        return state


_SHARED: OrderedDict[bytes, tuple[QueryPieces, dict[float, TrackIndex]]] = OrderedDict()


def _geometry_key(xy: np.ndarray, s: np.ndarray, closed: bool, corners: np.ndarray) -> bytes:
    """A digest of everything the query structures are built from."""
    digest = hashlib.blake2b(digest_size=20)
    for array in (xy, s, corners):
        digest.update(np.ascontiguousarray(array).tobytes())
        digest.update(str(array.dtype).encode() + str(array.shape).encode())
    digest.update(b"closed" if closed else b"open")
    return digest.digest()
