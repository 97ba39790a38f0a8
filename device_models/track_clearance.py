"""Clearances of the query pieces: how far from each piece and vertex it is certainly the nearest.

The cursor's fast test (:mod:`device_models.track_cursor`) takes a point as nearest to its hint
piece when it lies in the piece's strip, between the bisectors at both ends and within the
piece's clearance on that side; :func:`clearances` computes those bounds (strips in closed form,
refined on the trimmed strip; outer wedges at the vertices), so that no other piece of the
polyline can be nearer. All are capped at the cursor's reach.
"""

from __future__ import annotations

import numpy as np

from device_models.track_pieces import QueryPieces, cross, crossing, dot, point_segment_distance


def clearances(pc: QueryPieces, cap: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
        touching, _ = crossing(q0, q1, pc.length[j])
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
    crossing = (cross(p1 - p0, q0 - p0) * cross(p1 - p0, q1 - p0) < 0.0) & \
        (cross(q1 - q0, p0 - q0) * cross(q1 - q0, p1 - q0) < 0.0)
    ends = np.minimum.reduce([point_segment_distance(p0, q0, q1), point_segment_distance(p1, q0, q1),
                              point_segment_distance(q0, p0, p1), point_segment_distance(q1, p0, p1)])
    return np.where(crossing, 0.0, ends)


def _vertex_clearances(pc: QueryPieces, left: np.ndarray, right: np.ndarray, cone: np.ndarray,
                       cap: float) -> np.ndarray:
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


def _cone_distance(pc: QueryPieces, v: np.ndarray, i: np.ndarray) -> np.ndarray:
    """Distance from the end vertex of pieces ``v`` to the part of pieces ``i`` inside its outer wedge."""
    k = pc.next[v]
    apex, u1, u2 = pc.b[v], pc.u[v], pc.u[k]
    r0, d = pc.a[i] - apex, pc.b[i] - pc.a[i]
    lo, hi = np.zeros(len(v)), np.ones(len(v))
    empty = np.zeros(len(v), dtype=bool)
    for alpha, gamma in ((dot(r0, u1), dot(d, u1)), (-dot(r0, u2), -dot(d, u2))):  # alpha + u·gamma >= 0
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = -alpha / gamma
        lo = np.where(gamma > 0.0, np.maximum(lo, bound), lo)
        hi = np.where(gamma < 0.0, np.minimum(hi, bound), hi)
        empty |= (gamma == 0.0) & (alpha < 0.0)
    u = np.clip(-dot(r0, d) / np.maximum(dot(d, d), 1e-300), lo, hi)
    return np.where(empty | (lo > hi), np.inf, np.hypot(r0[:, 0] + u * d[:, 0], r0[:, 1] + u * d[:, 1]))


def _disc_clearance(q0: np.ndarray, q1: np.ndarray, length: np.ndarray) -> np.ndarray:
    """min of (a² + b²) / 2b, b > 0, over the parallelogram (q0→q1) ⊖ [0, L] × {0}: see :func:`clearances`."""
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
