"""The records of the cursor's index (:mod:`device_models.track_index`): their fields, by name.

Each record is defined as a ``NamedTuple`` (the field names and order) and built by name; the
index stores it as a plain tuple in that order (:func:`shared_plain`, :func:`arc_tuple`), for the
per-step loops of :mod:`device_models.track_cursor` unpack and index records positionally, and
CPython unpacks an exact tuple about 4x faster than a tuple subclass (measured: 0.05 µs against
0.19 µs for 12 fields). ``PieceRecord._make(t)`` and the like view a stored one by name.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, NamedTuple, TypeVar

_Named = TypeVar("_Named", bound=tuple)


class PieceRecord(NamedTuple):
    """A straight query piece: its frame, bisector slopes, clearances and arc length."""

    ax: float  # start point
    ay: float
    ux: float  # unit direction
    uy: float
    length: float
    tan_start: float  # bisector slopes at both ends, tan(β/2)
    tan_end: float
    clear_left: float  # strip clearances
    clear_right: float
    s0: float  # arc length at the start
    s_per_m: float  # arc length per metre along the piece
    number: int  # the piece's index (its number along the course)


class VertexRecord(NamedTuple):
    """The joint at a piece's end: its outer wedge (between the normals of the two pieces) and round join."""

    x: float
    y: float
    u_in_x: float  # direction of the piece reaching the vertex
    u_in_y: float
    u_out_x: float  # direction of the piece leaving it
    u_out_y: float
    clearance: float  # of the outer wedge (0 where there is none)
    s: float  # arc length at the vertex
    side: float  # lateral sign outside the turn


class LineRecord(NamedTuple):
    """A run of collinear pieces with equal clearances: a piece record of the run, and four fields more."""

    ax: float
    ay: float
    ux: float
    uy: float
    length: float
    tan_start: float
    tan_end: float
    clear_left: float
    clear_right: float
    s0: float
    s_per_m: float
    first: int  # index of the run's first piece
    starts: list[float]  # the start of each piece along the line
    t_lo: float  # between the clearances and for t_lo <= t <= t_hi the bisector tests hold
    t_hi: float
    neg_clear_right: float  # −clear_right


class Chord(NamedTuple):
    """A chord of a sampled arc in the arc's frame: ``t = d·u + t_offset`` along it, ``h = u × d + h_offset``."""

    ux: float
    uy: float
    h_offset: float
    t_offset: float
    s0: float


class ArcVertex(NamedTuple):
    """A vertex of a sampled arc in the arc's frame, with its arc length."""

    x: float
    y: float
    s: float


class ArcLookup(NamedTuple):
    """The polar lookup of a sampled arc: see :func:`_arc_runs`."""

    cx: float  # the arc's centre C
    cy: float
    cos_mid: float  # the frame about C turned to the run's middle direction μ
    sin_mid: float
    per_rad: float  # ±1/δ, δ the chords' central angle
    half_count: float  # chord_count / 2
    chord_count: int
    chords: list[Chord]
    length: float  # the chords' length
    clear_left: float  # the run's smallest strip clearances
    clear_right: float
    s_per_m: float
    first: int  # index of the first chord's piece
    verts: list[ArcVertex]  # verts[m] starts chord m; verts[chord_count] ends it
    vertex_clear: float  # the run's smallest vertex clearance
    side: float  # the lateral sign outside the turn
    before: PieceRecord  # the pieces on either side: the arc's end chords
    after: PieceRecord


# The stored forms: plain tuples in the field order of the NamedTuples above.
PieceTuple = tuple[Any, ...]  # a PieceRecord's fields
VertexTuple = tuple[Any, ...]  # a VertexRecord's
LineTuple = tuple[Any, ...]  # a LineRecord's
ArcTuple = tuple[Any, ...]  # an ArcLookup's, its chords and verts plain tuples too, before and after stored records


def shared_plain(items: Sequence[_Named | None], plain: Callable[[_Named], tuple[Any, ...]]) -> list[Any]:
    """``items`` as plain tuples, each distinct object converted once (pieces of one line or arc share it)."""
    done: dict[int, tuple[Any, ...]] = {}
    out: list[tuple[Any, ...] | None] = []
    for item in items:
        if item is None:
            out.append(None)
            continue
        if id(item) not in done:
            done[id(item)] = plain(item)
        out.append(done[id(item)])
    return out


def arc_tuple(arc: ArcLookup, records: list[PieceTuple]) -> ArcTuple:
    """``arc`` stored: its chords and verts plain tuples, its end pieces the stored records."""
    fields = arc._asdict()  # in field order
    fields.update(chords=[tuple(c) for c in arc.chords], verts=[tuple(v) for v in arc.verts],
                  before=records[arc.before.number], after=records[arc.after.number])
    return tuple(fields.values())
