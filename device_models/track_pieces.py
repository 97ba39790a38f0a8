"""The centreline's straight pieces for the queries (the numpy side) and the whole-run projection.

:class:`QueryPieces` merges collinear vertices (:data:`COLLINEAR_TOL_M`), cuts long straights
(:data:`MAX_PIECE_M`) and keeps per piece its frame, bisector slopes, neighbours and sides; a
dense resampling (:data:`SAMPLE_SPACING_M`) under a k-d tree serves :meth:`QueryPieces.project`,
and chunks of at most :data:`CHUNK_M` the close-pair searches of the index and of the overlap
bound. ``scipy.spatial`` is imported only when a tree is first needed, not with the module.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree

from device_models.track_geometry import wrap

COLLINEAR_TOL_M = 1e-6  # vertices this close to a straight piece are merged for the queries
SAMPLE_SPACING_M = 0.005  # dense resampling for Track.project
MAX_PIECE_M = 0.05  # longer straight pieces are cut, so that a crossing spoils few of them
CHUNK_M = 0.04  # pieces cut into chunks of at most this for the index precomputation


class QueryPieces:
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
        owner, f0, _ = parts(self.length, SAMPLE_SPACING_M)  # samples: every part's start and each piece's end
        self.sample_piece = np.concatenate([owner, np.arange(n)])
        self.samples = np.vstack([self.a[owner] + f0[:, None] * d[owner], self.b])
        self.chunk_piece, f0, f1 = parts(self.length, CHUNK_M)
        self.chunk0 = self.a[self.chunk_piece] + f0[:, None] * d[self.chunk_piece]
        self.chunk1 = self.a[self.chunk_piece] + f1[:, None] * d[self.chunk_piece]

    @cached_property
    def tree(self) -> cKDTree:
        """A k-d tree of the dense resampling (``samples``; each sample's piece in ``sample_piece``)."""
        return cKDTree(self.samples)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lateral, s) of each of the (M, 2) ``points``: see :meth:`~device_models.track.Track.project`."""
        lateral, s = np.empty(len(points)), np.empty(len(points))
        rows, k, n = np.arange(len(points)), 8, len(self.samples)
        while len(rows):
            k = min(k, n)
            d, idx = self.tree.query(points[rows], k=k)
            d, idx = d.reshape(len(rows), k), idx.reshape(len(rows), k)
            done = (d[:, -1] > d[:, 0] + SAMPLE_SPACING_M) | (k == n)  # every sample that can matter was found
            lateral[rows[done]], s[rows[done]] = self.nearest_of(points[rows[done]], self.sample_piece[idx[done]])
            rows, k = rows[~done], 2 * k
        return lateral, s

    def close_pair_count(self, radius: float) -> int:
        """How many pairs of chunks (either order, each with itself) have their midpoints within ``radius``.

        Counted, not listed: the count bounds the work of :meth:`pairs` before any pair is made.
        """
        mid = (self.chunk0 + self.chunk1) / 2.0
        return int(cKDTree(mid).count_neighbors(cKDTree(mid), radius))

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
        code = unique_ints(pieces[:, 0] * n + pieces[:, 1])
        ij = np.column_stack([code // n, code % n])
        gap = ij[:, 1] - ij[:, 0]
        ij = ij[(gap > 1) & ~(self.closed & (gap == n - 1))]
        return np.concatenate([ij[:, 0], ij[:, 1]]), np.concatenate([ij[:, 1], ij[:, 0]])

    def crossings(self) -> list[tuple[float, float, float, float]]:
        """(x, y, s_a, s_b) of every point where two pieces that are not neighbours cross or touch."""
        j, i = self.pairs(0.0)
        j, i = j[j < i], i[j < i]
        ql, qr = self.local(j, self.a[i]), self.local(j, self.b[i])
        hit, t = crossing(ql, qr, self.length[j])
        j, i, t = j[hit], i[hit], t[hit]
        point = self.a[j] + t[:, None] * self.u[j]
        s_j = self.s0[j] + t * self.s_per_m[j]
        s_i = self.s0[i] + np.clip(self.local(i, point)[:, 0], 0.0, self.length[i]) * self.s_per_m[i]
        found: dict[tuple[float, float], tuple[float, float, float, float]] = {}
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
        d = point_segment_distance(p, np.broadcast_to(xy[a], p.shape), np.broadcast_to(xy[b], p.shape))
        m = int(np.argmax(d))
        if d[m] > COLLINEAR_TOL_M:
            keep[a + 1 + m] = True
            stack += [(a, a + 1 + m), (a + 1 + m, b)]
    return np.flatnonzero(keep)


def _subdivide(xy: np.ndarray, s: np.ndarray, longest: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (and their s) with pieces longer than ``longest`` cut into equal parts."""
    d = np.diff(xy, axis=0)
    piece, frac, _ = parts(np.hypot(d[:, 0], d[:, 1]), longest)
    return (np.vstack([xy[piece] + frac[:, None] * d[piece], xy[-1:]]),
            np.append(s[piece] + frac * np.diff(s)[piece], s[-1]))


def parts(length: np.ndarray, longest: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each piece cut into equal parts no longer than ``longest``: (piece, start fraction, end fraction) per part."""
    count = np.maximum(1, np.ceil(length / longest)).astype(int)
    piece = np.repeat(np.arange(len(count)), count)
    k = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    return piece, k / count[piece], (k + 1) / count[piece]


def unique_ints(a: np.ndarray) -> np.ndarray:
    """Sorted distinct values of an integer array."""
    a = np.sort(a)
    return a[np.r_[True, a[1:] != a[:-1]]] if len(a) else a


def crossing(q0: np.ndarray, q1: np.ndarray, length: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Whether segments q0→q1 (in a piece's frame) cross or touch that piece [0, length] × {0}; where (t)."""
    b0, b1 = q0[:, 1], q1[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = q0[:, 0] + (q1[:, 0] - q0[:, 0]) * b0 / (b0 - b1)
    crosses = (b0 * b1 <= 0.0) & (b0 != b1) & (t >= 0.0) & (t <= length)
    collinear = (b0 == 0.0) & (b1 == 0.0) & (np.maximum(q0[:, 0], q1[:, 0]) >= 0.0) & \
        (np.minimum(q0[:, 0], q1[:, 0]) <= length)
    return crosses | collinear, np.where(crosses, t, np.clip(q0[:, 0], 0.0, length))


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p to segments a→b (row-wise)."""
    d, r = b - a, p - a
    t = np.clip(dot(r, d) / np.maximum(dot(d, d), 1e-300), 0.0, 1.0)
    return np.hypot(r[:, 0] - t * d[:, 0], r[:, 1] - t * d[:, 1])


def dot(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    return p[:, 0] * q[:, 0] + p[:, 1] * q[:, 1]


def cross(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    return p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]
