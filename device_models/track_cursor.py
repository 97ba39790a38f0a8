"""The per-step nearest-line queries of one robot, in pure Python floats (the hot path).

:class:`TrackCursor` answers from the records of a :class:`~device_models.track_index.TrackIndex`.
The records are ``NamedTuple``s; here they are unpacked positionally into locals once per
record (the field order is that of :class:`~device_models.track_index.PieceRecord`,
:class:`~device_models.track_index.LineRecord` and :class:`~device_models.track_index.ArcLookup`).
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from math import atan2, floor, hypot

from device_models.track_index import TrackIndex


class TrackCursor:
    """Fast nearest-line queries for one robot, in pure Python floats.

    Each query first tries the piece of the previous query (the *hint*): a point is
    taken as nearest to that piece without looking further when it lies in the
    piece's strip, on the piece's side of the angle bisectors at both end vertices,
    and within the piece's clearance (see :func:`~device_models.track_clearance.clearances`). Otherwise the cursor
    walks along the course (:meth:`TrackIndex.locate`: the vertex passed, whose round join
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

    def __init__(self, index: TrackIndex) -> None:
        self._index = index
        self._hint = self._hint_many = index.records[0]
        self._hint_bar = index.lines[0]
        self._arcs, self._records, self._lines, self._locate = index.arcs, index.records, index.lines, index.locate
        self._next, self._prev = index.next, index.prev
        self.reach_m = index.reach

    @property
    def index(self) -> TrackIndex:
        """The read-only index this cursor walks (shared by every cursor of the same centreline and reach)."""
        return self._index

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
        *line*, a run of collinear pieces with equal clearances (:attr:`TrackIndex.lines`).
        So when the hint line passes it for the two end sensors it holds the whole bar:
        then every sensor is one multiply-add from the centre's coordinates along the line.
        Otherwise the sensors are taken in order: on a sampled arc each by the polar angle
        of its chord (:func:`~device_models.track_index._arc_runs`), elsewhere each from the piece of the one before,
        then :meth:`TrackIndex.locate`. The same answers as :meth:`nearest` point by point,
        to rounding.
        """
        line = self._hint_bar
        arcs = self._arcs
        arc = arcs[line[11]]  # line.first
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
            arc = arcs[piece[11]]  # piece.number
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
                if a is not None:  # onto a sampled arc: the chord of the polar angle (ArcLookup fields 0-6, 12)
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
