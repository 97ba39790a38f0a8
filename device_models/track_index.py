"""The cursor's index: per-piece records, collinear lines, sampled-arc lookups and the spatial grid.

Per reach, :class:`TrackIndex` turns the :class:`~device_models.track_pieces.QueryPieces` and
their clearances (:mod:`device_models.track_clearance`) into plain Python records for the
pure-Python cursor (:mod:`device_models.track_cursor`): a piece record per piece, a vertex
record per joint, a line record per run of collinear pieces (:func:`_lines`), an arc lookup
per regular sampled arc (:func:`_arc_runs`), and a grid of candidate pieces per cell
(:data:`CELL_M`). The records are built by name (the ``NamedTuple``s of
:mod:`device_models.track_records`) and stored as plain tuples in their field order, which the
per-step loops unpack positionally.
"""

from __future__ import annotations

import math

import numpy as np

from device_models.track_clearance import clearances
from device_models.track_pieces import QueryPieces, unique_ints
from device_models.track_records import (
    ArcLookup,
    ArcTuple,
    ArcVertex,
    Chord,
    LineRecord,
    LineTuple,
    PieceRecord,
    PieceTuple,
    VertexRecord,
    VertexTuple,
    arc_tuple,
    shared_plain,
)

CELL_M = 0.02  # cursor grid cell
REACH_M = 0.12  # default cursor reach: farther points get lateral = inf
_KEY = 1 << 22  # grid key = ix * _KEY + iy
_WALK = 3  # pieces a cursor walks from its hint before asking the grid


def _lines(records: list[PieceRecord], nxt: list[int]) -> list[LineRecord]:
    """Per piece, the *line* it belongs to: the run of consecutive collinear pieces with its clearances.

    Straights are cut into pieces of at most :data:`~device_models.track_pieces.MAX_PIECE_M` (so that a crossing spoils
    the clearance of few of them); a run of such pieces that join without a turn, with
    equal clearances and arc length per metre, certifies a point exactly as its pieces
    together do, and its region is convex too: one fast test for a bar across a cut. A
    line record is a piece record (start, direction, length and end slopes of the run,
    index of its first piece) with four more fields: the start of each piece along it, and
    ``t_lo, t_hi, −w_right``: between the clearances and for ``t_lo ≤ t ≤ t_hi`` the bisector
    tests hold (a cheaper test first).
    """
    lines: list[LineRecord] = []
    n = len(records)
    j = 0
    while j < n:
        first = records[j]
        ax, ay, ux, uy, ta = first.ax, first.ay, first.ux, first.uy, first.tan_start
        wl, wr, s0, sk = first.clear_left, first.clear_right, first.s0, first.s_per_m
        k = j
        while k + 1 < n and nxt[k] == k + 1 and abs(records[k].tan_end) < 1e-12:
            nxt_piece = records[k + 1]
            if nxt_piece.clear_left != wl or nxt_piece.clear_right != wr or \
                    abs(nxt_piece.s_per_m - sk) > 1e-12 * sk:
                break
            k += 1
        if k == j:
            length, tb, starts = first.length, first.tan_end, [0.0]
        else:
            last = records[k]
            bx, by = last.ax + last.ux * last.length, last.ay + last.uy * last.length
            starts = [(r.ax - ax) * ux + (r.ay - ay) * uy for r in records[j:k + 1]]
            starts[0] = 0.0
            length, tb = (bx - ax) * ux + (by - ay) * uy, last.tan_end
        w = max(wl, wr)  # within the clearances, the bisector tests hold for t in [t_lo, t_hi]
        t_lo, t_hi = max(0.0, w * abs(ta)), min(length, length - w * abs(tb))
        line = LineRecord(ax, ay, ux, uy, length, ta, tb, wl, wr, s0, sk, j, starts, t_lo, t_hi, -wr)
        lines += [line] * (k + 1 - j)
        j = k + 1
    return lines


def _arc_runs(pc: QueryPieces, records: list[PieceRecord],
              vertices: list[VertexRecord | None]) -> list[ArcLookup | None]:
    """Per piece, the polar lookup of the sampled arc it belongs to, or None.

    The chords of an arc sampled at equal angles form a regular polygon: the bisectors
    at its inner vertices all pass through the arc's centre C, so the chord whose
    bisector wedge holds a point is ``⌊(polar angle about C − a0)/δ⌋`` chords from the
    run's first one (a0 the polar angle of its start), δ being the chords' common central
    angle. A run is a string of
    three or more consecutive pieces whose end bisectors meet at one centre (to 1e-10
    of the radius), with equal lengths and central angles (to 1e-10): the arcs of
    segment courses (all but their first and last chord, whose outer bisector is not
    radial); point files rarely have one. The lookup is an :class:`ArcLookup`, in the frame
    about C turned to the run's middle direction μ (``cos_mid``, ``sin_mid``; where the run's
    polar angles do not wrap): a point at ``d`` in that frame lies in chord
    ``⌊atan2(d_y, d_x)·per_rad + half_count⌋`` (``per_rad`` = ±1/δ, the sign following the
    turn so that chords count along the course); ``chords[m]`` (a :class:`Chord`) gives chord
    m's frame (``t = d·u + t_offset`` along it, ``h = u × d + h_offset`` to its left),
    ``verts[m]`` (an :class:`ArcVertex`) the vertex starting chord m (``verts[chord_count]`` ends the
    run). The chords' ``length``, the strip and vertex clearances (the run's
    smallest), the arc length per chord metre and the lateral sign outside the turn are the
    run's; ``before`` and ``after`` the records of the pieces on either side, the arc's end
    chords: these get the run's lookup too (the cursor then tests them as ordinary pieces).
    """
    n = len(pc)
    runs: list[ArcLookup | None] = [None] * n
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
                    if runs[e] is None and abs(records[e].length - run.length) <= 1e-10 * run.length:
                        runs[e] = run
        j = k + 1
    return runs


def _arc_run(records: list[PieceRecord], vertices: list[VertexRecord | None], first: int, stop: int, before: int,
             after: int, centre: list[float], sign: float) -> ArcLookup | None:
    """The lookup of :func:`_arc_runs` for the chords ``first..stop-1`` about ``centre`` (None if irregular)."""
    cx, cy = centre
    chords = records[first:stop]
    ends = [v for v in [vertices[before]] + vertices[first:stop] if v is not None]  # at each chord's start, the end
    if len(ends) != stop - first + 1:
        return None
    steps, rows = [], []
    for c in chords:
        ax, ay, ux, uy, length, s0 = c.ax, c.ay, c.ux, c.uy, c.length, c.s0
        bx, by = ax + ux * length, ay + uy * length
        ra, rb = (ax - cx, ay - cy), (bx - cx, by - cy)
        steps.append(abs(math.atan2(ra[0] * rb[1] - ra[1] * rb[0], ra[0] * rb[0] + ra[1] * rb[1])))
        rows.append(Chord(ux, uy, (cy - ay) * ux - (cx - ax) * uy, (cx - ax) * ux + (cy - ay) * uy, s0))
    delta = sum(steps) / len(steps)
    lengths = [c.length for c in chords]
    if max(steps) - min(steps) > 1e-10 * delta or max(lengths) - min(lengths) > 1e-10 * lengths[0] or \
            delta * len(steps) >= 2.0 * math.pi:
        return None
    mid = math.atan2(chords[0].ay - cy, chords[0].ax - cx) + sign * delta * len(chords) / 2.0
    cm, sm = math.cos(mid), math.sin(mid)  # the frame about C turned to the run's middle: no wrap of its angles
    rows = [Chord(ux * cm + uy * sm, uy * cm - ux * sm, kh, kt, s0) for ux, uy, kh, kt, s0 in rows]
    verts = [ArcVertex((v.x - cx) * cm + (v.y - cy) * sm, (v.y - cy) * cm - (v.x - cx) * sm, v.s) for v in ends]
    return ArcLookup(cx, cy, cm, sm, sign / delta, len(chords) / 2.0, len(chords), rows, min(lengths),
            min(c.clear_left for c in chords), min(c.clear_right for c in chords), min(c.s_per_m for c in chords),
            first, verts, min(v.clearance for v in ends), -sign, records[before], records[after])


class TrackIndex:
    """Per reach: the piece records of the cursor and the spatial grid of candidate pieces.

    Stored as plain tuples in the field order of :mod:`device_models.track_records`:
    ``records[j]`` piece j's :class:`PieceRecord` (start point, unit direction, length,
    bisector slopes at both ends, clearances (see :func:`~device_models.track_clearance.clearances`),
    arc length at the start, index), ``vertices[j]`` the :class:`VertexRecord` of the joint at
    its end (None at an open end), ``lines[j]`` and ``arcs[j]`` its :class:`LineRecord` and
    :class:`ArcLookup` (or None). The grid maps each cell (:data:`CELL_M`) within reach of the
    line to every piece that can be the nearest for some point of the cell: those within
    d0 + cell·√2 of its centre, d0 being the centre's distance to the line.
    """

    def __init__(self, pc: QueryPieces, reach: float) -> None:
        self.reach = reach
        left, right, vertex = clearances(pc, reach)
        cols = (pc.a[:, 0], pc.a[:, 1], pc.u[:, 0], pc.u[:, 1], pc.length, pc.tan_start, pc.tan_end, left, right,
                pc.s0, pc.s_per_m)
        records = [PieceRecord._make((*r, j)) for j, r in enumerate(zip(*(c.tolist() for c in cols)))]
        k = np.maximum(pc.next, 0)
        vcols = (pc.b[:, 0], pc.b[:, 1], pc.u[:, 0], pc.u[:, 1], pc.u[k, 0], pc.u[k, 1], vertex, pc.s0[k],
                 pc.side_end)
        vertices = [VertexRecord._make(r) if nxt >= 0 else None
                    for r, nxt in zip(zip(*(c.tolist() for c in vcols)), pc.next)]
        self.side_start, self.side_end = pc.side_start.tolist(), pc.side_end.tolist()
        self.next, self.prev = pc.next.tolist(), pc.prev.tolist()
        # built by name, stored as plain tuples (the same objects shared as in the named forms)
        self.records: list[PieceTuple] = [tuple(r) for r in records]
        self.vertices: list[VertexTuple | None] = [None if v is None else tuple(v) for v in vertices]
        self.arcs: list[ArcTuple | None] = shared_plain(_arc_runs(pc, records, vertices),
                                                        lambda arc: arc_tuple(arc, self.records))
        self.lines: list[LineTuple] = shared_plain(_lines(records, self.next), tuple)
        self.closed = pc.closed
        lo = np.minimum(pc.a.min(axis=0), pc.b.min(axis=0)) - reach - 3.0 * CELL_M
        hi = np.maximum(pc.a.max(axis=0), pc.b.max(axis=0)) + reach + 3.0 * CELL_M
        self.x0, self.y0, self.x1, self.y1 = float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])
        self.ox, self.oy = self.x0 - CELL_M, self.y0 - CELL_M  # every cell index is >= 1
        self.grid = self._grid(pc)

    def _grid(self, pc: QueryPieces) -> dict[int, tuple[PieceTuple, ...]]:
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
        pair = unique_ints((ix * _KEY + iy) * n + piece[owner])
        key, j = pair // n, pair % n
        centre = origin + (np.column_stack([key // _KEY, key % _KEY]) + 0.5) * CELL_M
        lat, _ = pc.nearest_of(centre, j[:, None])
        dist = np.abs(lat)
        starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
        d0 = np.repeat(np.minimum.reduceat(dist, starts), np.diff(np.r_[starts, len(key)]))
        ok = (d0 <= reach + CELL_M / math.sqrt(2.0)) & (dist <= d0 + CELL_M * math.sqrt(2.0))
        return self._cells(key[ok], j[ok])

    def _cells(self, key: np.ndarray, j: np.ndarray) -> dict[int, tuple[PieceTuple, ...]]:
        """key → tuple of piece records; equal candidate sets share one tuple."""
        grid: dict[int, tuple[PieceTuple, ...]] = {}
        shared: dict[tuple[int, ...], tuple[PieceTuple, ...]] = {}
        bounds = np.flatnonzero(np.r_[True, key[1:] != key[:-1], True])
        js = j.tolist()
        for a, b, k in zip(bounds[:-1].tolist(), bounds[1:].tolist(), key[bounds[:-1]].tolist()):
            ids = tuple(js[a:b])
            if ids not in shared:
                shared[ids] = tuple(self.records[i] for i in ids)
            grid[k] = shared[ids]
        return grid

    def locate(self, x: float, y: float, piece: PieceTuple, t: float) -> tuple[float, float, PieceTuple]:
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

    def exact(self, x: float, y: float, hint: PieceTuple) -> tuple[float, float, PieceTuple]:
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

    def measure(self, piece: PieceTuple, x: float, y: float) -> tuple[float, float, float]:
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
                    if piece[11] not in near:  # piece.number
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
