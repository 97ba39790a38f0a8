"""Track geometry (segments and point files) and the cursor / projection queries."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from device_models.track import SAGITTA_M
from device_models.track_records import ArcLookup, LineRecord, PieceRecord, VertexRecord
from hil.errors import HilError
from hil.scenario import TrackSpec
from hil.track_build import build_track, read_points

ROBOTRACE = Path(__file__).resolve().parents[1] / "scenarios" / "tracks" / "robotrace"
# nominal minimum radius of each course (its tightest arcs), mm
COURSES = {"2013alljapan_pre": 150, "2018student": 100, "2019kansai": 150, "2020shorttrack": 100,
           "2023east": 100, "2025alljapan": 100}


def segments_track(*segments, closed=False, **spec):
    return build_track(TrackSpec(segments=list(segments), closed=closed, **spec), Path("."))


def straight(mm):
    return {"straight": {"length_mm": mm}}


def arc(radius_mm, angle_deg):
    return {"arc": {"radius_mm": radius_mm, "angle_deg": angle_deg}}


def points_track(tmp_path, xy_mm, closed=False, **spec):
    (tmp_path / "p.csv").write_text("x_mm,y_mm\n" + "\n".join(f"{float(x)!r},{float(y)!r}" for x, y in xy_mm))
    return build_track(TrackSpec(file="p.csv", closed=closed, **spec), tmp_path)


def distance_to_polyline(xy: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Brute force: distance from each point to the polyline (every piece)."""
    a, d = xy[:-1], np.diff(xy, axis=0)
    out = np.empty(len(p))
    for i in range(0, len(p), 256):
        r = p[i:i + 256, None, :] - a[None]
        t = np.clip((r * d).sum(-1) / (d * d).sum(-1), 0.0, 1.0)
        out[i:i + 256] = np.hypot(*np.moveaxis(r - t[..., None] * d, -1, 0)).min(axis=1)
    return out


def points_near(track, n, spread_m, seed):
    """Random points within ±spread of the line (and a bit along it)."""
    rng = np.random.default_rng(seed)
    s = np.sort(rng.uniform(0.0, track.length_m, n))
    x, y, th = track.pose_at(s)
    off, along = rng.uniform(-spread_m, spread_m, n), rng.uniform(-0.02, 0.02, n)
    return np.column_stack([x - off * np.sin(th) + along * np.cos(th), y + off * np.cos(th) + along * np.sin(th)])


@pytest.fixture(scope="module")
def robotrace():
    return {name: build_track(TrackSpec(file=f"{name}.tsv"), ROBOTRACE) for name in COURSES}


@pytest.fixture(scope="module")
def loop():
    """A closed course: straights, two 100 mm arcs and two zero-radius left corners (turns sum to 360°)."""
    return segments_track(straight(1000), arc(100, 90), straight(400), {"corner": "left"}, straight(1200),
                          {"corner": "left"}, straight(400), arc(100, 90), closed=True)


# --------------------------------------------------------------------------- robotrace courses
@pytest.mark.parametrize("name", COURSES)
def test_robotrace_course_loads(robotrace, name):
    track = robotrace[name]
    file_length_m = read_points(ROBOTRACE / f"{name}.tsv").distance_mm[-1] / 1000.0
    assert track.length_m == pytest.approx(file_length_m, rel=0.005)
    assert not track.closed and len(track.corners_s) == 0
    assert track.start_pose() == (0.0, 0.0, 0.0)
    np.testing.assert_allclose(track.xy[-1], [-1.0, 0.0])
    assert track.file_line_width_m == pytest.approx(0.019) and track.meta["course_id"] == name
    assert track.source == str(ROBOTRACE / f"{name}.tsv")


@pytest.mark.parametrize("name", COURSES)
def test_robotrace_minimum_radius(robotrace, name):
    # the files sample their arcs every 10 mm: the chord method gives 99.95 mm and 149.97 mm
    radius_mm = robotrace[name].min_radius_m() * 1000.0
    assert 99.0 < radius_mm < 151.0
    assert radius_mm == pytest.approx(COURSES[name], rel=0.002)


@pytest.mark.parametrize("name", COURSES)
def test_robotrace_courses_cross_themselves(robotrace, name):
    crossings = robotrace[name].crossings()
    assert crossings
    for x, y, s_a, s_b in crossings:
        assert s_b - s_a > 0.1
        for s in (s_a, s_b):
            px, py, _ = robotrace[name].pose_at(s)
            assert math.hypot(px - x, py - y) < 1e-6


# --------------------------------------------------------------------------- segments
@pytest.mark.parametrize("angle", [90.0, -90.0, 30.0, -270.0])
def test_arc_curvature_is_one_over_r(angle):
    track = segments_track(straight(200), arc(250, angle), straight(100))
    on_arc = (track.s > 0.2 + 1e-9) & (track.s < 0.2 + 0.25 * math.radians(abs(angle)) - 1e-9)
    assert on_arc.sum() > 5
    np.testing.assert_array_equal(track.curvature[on_arc], math.copysign(4.0, angle))
    assert track.min_radius_m() == pytest.approx(0.25)
    assert track.length_m == pytest.approx(0.3 + 0.25 * math.radians(abs(angle)), abs=1e-12)


def test_arc_sampling_keeps_sagitta_below_limit():
    track = segments_track(arc(100, 180))
    mid = (track.xy[:-1] + track.xy[1:]) / 2.0
    sagitta = 0.1 - np.hypot(mid[:, 0], mid[:, 1] - 0.1)  # centre (0, 0.1)
    assert 0.0 < sagitta.max() < SAGITTA_M < 0.05e-3
    np.testing.assert_allclose(np.hypot(track.xy[:, 0], track.xy[:, 1] - 0.1), 0.1, atol=1e-12)


@pytest.mark.parametrize("side, turn", [("left", 1.0), ("right", -1.0)])
def test_corner_turns_heading_by_exactly_90_degrees(side, turn):
    track = segments_track(straight(300), {"corner": side}, straight(200))
    assert track.corners_s.tolist() == [0.3] and track.corner_turns.tolist() == [turn]
    i = int(np.flatnonzero(track.s == 0.3)[0])
    assert track.heading[i] - track.heading[i - 1] == turn * math.pi / 2.0
    np.testing.assert_allclose(track.xy[-1], [0.3, turn * 0.2], atol=1e-15)
    assert track.pose_at(0.299)[2] == 0.0 and track.pose_at(0.301)[2] == turn * math.pi / 2.0
    assert track.min_radius_m() == math.inf  # zero-radius corners are not radii


def test_closed_course_closes(loop):
    assert loop.closed and (loop.xy[-1] == loop.xy[0]).all()
    assert loop.length_m == pytest.approx(3.0 + 2 * 0.1 * math.pi / 2.0, abs=1e-12)
    assert loop.heading[-1] - loop.heading[0] == pytest.approx(2.0 * math.pi)
    np.testing.assert_allclose(loop.corners_s, [1.0 + 0.05 * math.pi + 0.4, 2.6 + 0.05 * math.pi])
    assert loop.pose_at(loop.length_m + 0.25) == pytest.approx(loop.pose_at(0.25))


def test_markers_every_half_metre(loop):
    assert loop.markers_s[0] == 0.0 and np.allclose(np.diff(loop.markers_s), 0.5)
    assert loop.markers_s[-1] < loop.length_m and len(loop.markers_s) == 7
    open_track = segments_track(straight(1500))
    assert open_track.markers_s.tolist() == [0.0, 0.5, 1.0, 1.5]


def test_start_pose_places_the_course():
    track = segments_track(straight(100), arc(100, 90), start={"x_mm": 50, "y_mm": -20, "heading_deg": 90})
    assert track.start_pose() == pytest.approx((0.05, -0.02, math.pi / 2.0))
    assert track.pose_at(track.length_m) == pytest.approx((-0.05, 0.18, math.pi), abs=1e-12)


@pytest.mark.parametrize("segments, closed, message", [
    ([{"corner": "left"}, straight(100)], False, r"track\.segments\[0\]: a course cannot start with a corner"),
    ([straight(100), {"corner": "left"}, {"corner": "left"}, straight(100)], False, r"\[2\]: two corners in a row"),
    ([straight(100), {"corner": "left"}], False, r"\[1\]: an open course cannot end with a corner"),
    ([straight(100), arc(100, 270)], True, "closed but its end is .* mm from its start"),
    ([straight(100), {"corner": "left"}, straight(100), {"corner": "left"}, straight(100), {"corner": "left"},
      straight(100)], True, "end heading differs from the start heading by -90.0°"),
])
def test_bad_segment_courses(segments, closed, message):
    with pytest.raises(HilError, match=message):
        segments_track(*segments, closed=closed)


# --------------------------------------------------------------------------- point files
def test_noisy_circle_curvature_and_radius(tmp_path):
    angle = np.arange(0.0, 2.0 * np.pi, 0.1)  # 10 mm apart on R = 100 mm
    circle = np.column_stack([100.0 * np.cos(angle), 100.0 * np.sin(angle)])
    clean = points_track(tmp_path, circle, closed=True)
    np.testing.assert_allclose(clean.curvature, 10.0, rtol=1e-3)
    assert clean.closed and (clean.xy[-1] == clean.xy[0]).all()
    noisy = points_track(tmp_path, circle + np.random.default_rng(3).normal(0.0, 0.05, circle.shape), closed=True)
    assert noisy.min_radius_m() == pytest.approx(0.1, rel=0.1)


def test_point_file_corners_and_headings(tmp_path):
    square = np.array([[0.0, 0.0], [500.0, 0.0], [500.0, 500.0], [0.0, 500.0]])
    points = np.vstack([a + (b - a) * f for a, b in zip(square, np.roll(square, -1, axis=0))
                        for f in np.linspace(0.0, 1.0, 51)[:-1]])
    track = points_track(tmp_path, points, closed=True)
    np.testing.assert_allclose(track.corners_s, [0.0, 0.5, 1.0, 1.5], atol=1e-12)
    assert track.corner_turns.tolist() == [1.0, 1.0, 1.0, 1.0]
    assert track.pose_at(0.49)[2] == 0.0 and track.pose_at(0.51)[2] == pytest.approx(math.pi / 2.0)
    np.testing.assert_allclose(track.curvature, 0.0, atol=1e-9)


def test_point_file_moved_by_explicit_start(tmp_path):
    track = points_track(tmp_path, [(0, 0), (100, 0), (100, 100)], start={"x_mm": 10, "y_mm": 20, "heading_deg": 90})
    np.testing.assert_allclose(track.xy, [[0.01, 0.02], [0.01, 0.12], [-0.09, 0.12]], atol=1e-15)
    unmoved = points_track(tmp_path, [(5, 5), (100, 5)])
    assert unmoved.start_pose() == (0.005, 0.005, 0.0)


# --------------------------------------------------------------------------- cursor and projection
def test_nearest_on_a_straight():
    cursor = segments_track(straight(1000), start={"x_mm": 0, "y_mm": 0, "heading_deg": 0}).cursor()
    assert cursor.nearest(0.3, 0.02) == pytest.approx((0.02, 0.3), abs=1e-15)
    assert cursor.nearest(0.7, -0.05) == pytest.approx((-0.05, 0.7), abs=1e-15)
    assert cursor.nearest(1.03, 0.04) == pytest.approx((0.05, 1.0))  # beyond the end: to the end point
    assert cursor.nearest(-0.03, -0.04) == pytest.approx((-0.05, 0.0))
    lateral, s = cursor.nearest(0.5, 0.5)
    assert lateral == math.inf and math.isnan(s)  # beyond the reach


@pytest.mark.parametrize("angle", [90.0, -90.0])
def test_nearest_on_an_arc(angle):
    radius, side = 0.2, math.copysign(1.0, angle)
    track = segments_track(arc(200, angle))
    cursor = track.cursor()
    for offset in (-0.05, -0.01, 0.0, 0.03, 0.08):  # positive: left of the line
        for phi in np.linspace(0.0, math.radians(abs(angle)), 17):
            r = radius - side * offset  # the centre is on the left of a left arc
            x, y = r * math.sin(phi), side * (radius - r * math.cos(phi))
            lateral, s = cursor.nearest(x, y)
            assert lateral == pytest.approx(offset, abs=SAGITTA_M)
            # a polyline's nearest point strays along the arc by up to |offset| × half a chord's angle
            assert s == pytest.approx(radius * phi, abs=abs(offset) * 0.021 + 1e-12)
    vertex = track.xy[5]  # along a vertex's radius the nearest point is that vertex
    x, y = vertex + (vertex - [0.0, side * radius]) * 0.25
    assert cursor.nearest(x, y) == pytest.approx((-side * 0.05, track.s[5]), abs=1e-12)


def test_nearest_at_a_corner_is_the_true_polyline_distance():
    cursor = segments_track(straight(500), {"corner": "left"}, straight(500)).cursor()
    assert cursor.nearest(0.53, -0.04) == pytest.approx((-0.05, 0.5))  # outer side: round join
    assert cursor.nearest(0.47, 0.01) == pytest.approx((0.01, 0.47))  # inner side: the nearer leg
    assert cursor.nearest(0.49, 0.02) == pytest.approx((0.01, 0.52))
    assert cursor.nearest(0.52, 0.03) == pytest.approx((-0.02, 0.53))


def test_nearest_many_fills_the_lists(robotrace):
    track = robotrace["2020shorttrack"]
    p = points_near(track, 10, 0.06, seed=5)
    cursor = track.cursor()
    lateral, s = [0.0] * 10, [0.0] * 10
    cursor.nearest_many(p[:, 0].tolist(), p[:, 1].tolist(), lateral, s)
    assert [track.cursor().nearest(x, y) for x, y in p.tolist()] == list(zip(lateral, s))


@pytest.mark.parametrize("name", ["2025alljapan", "2018student", "loop"])
def test_cursor_agrees_with_project_and_brute_force(robotrace, loop, name):
    track = loop if name == "loop" else robotrace[name]
    p = points_near(track, 4000, 0.11, seed=7)
    truth = distance_to_polyline(track.xy, p)
    lateral, s = track.project(p)
    np.testing.assert_allclose(np.abs(lateral), truth, atol=1e-6)
    cursor, bar = track.cursor(), track.cursor()
    single = np.array([cursor.nearest(x, y) for x, y in p.tolist()])
    many_lat, many_s = [0.0] * 10, [0.0] * 10
    many = np.empty_like(single)
    for i in range(0, len(p), 10):  # groups of 10 ordered along the course, like a moving bar
        bar.nearest_many(p[i:i + 10, 0].tolist(), p[i:i + 10, 1].tolist(), many_lat, many_s)
        many[i:i + 10] = np.column_stack([many_lat, many_s])
    within = truth <= cursor.reach_m
    assert within.mean() > 0.9 and np.isinf(single[~within, 0]).all()
    for got in (single, many):
        np.testing.assert_allclose(got[within, 0], lateral[within], atol=1e-12)
        x, y, _ = track.pose_at(got[within, 1])  # s names a nearest point
        np.testing.assert_allclose(np.hypot(x - p[within, 0], y - p[within, 1]), truth[within], atol=1e-6)


def test_project_has_no_reach_limit(loop):
    far = np.array([[0.5, -1.0], [3.0, 3.0], [-2.0, 0.2]])
    lateral, _ = loop.project(far)
    np.testing.assert_allclose(np.abs(lateral), distance_to_polyline(loop.xy, far), atol=1e-12)
    assert (lateral < 0).all()  # outside a counter-clockwise loop is to the right


def test_pieces_at_a_self_crossing(robotrace):
    track = robotrace["2025alljapan"]
    x, y, s_a, s_b = track.crossings()[0]
    cursor = track.cursor()
    found = cursor.pieces(x + 0.003, y - 0.002, 0.02)
    assert len(found) == 2
    assert sorted(s for _, s in found) == pytest.approx([s_a, s_b], abs=0.01)
    assert all(abs(lateral) < 0.004 for lateral, _ in found)
    px, py, _ = track.pose_at(s_a + 0.3)
    assert len(cursor.pieces(px, py, 0.02)) == 1
    with pytest.raises(ValueError):
        cursor.pieces(x, y, 1.0)


@pytest.mark.parametrize("seed", range(6))
def test_cursor_is_exact_on_random_polylines(tmp_path, seed):
    """Random walks with sharp turns, reversals and self-crossings: the cursor matches brute force."""
    rng = np.random.default_rng(seed)
    n = 150
    turn = rng.normal(0.0, 0.6, n)
    turn[rng.random(n) < 0.1] = rng.choice([-math.pi / 2, math.pi / 2, 2.5, -2.5])
    heading = np.cumsum(turn)
    step = rng.uniform(1.0, 60.0, n)
    xy = np.cumsum(np.column_stack([step * np.cos(heading), step * np.sin(heading)]), axis=0)
    track = points_track(tmp_path, xy, closed=seed % 2 == 1)
    p = points_near(track, 1500, 0.1, seed)
    truth = distance_to_polyline(track.xy, p)
    lateral, _ = track.project(p)
    np.testing.assert_allclose(np.abs(lateral), truth, atol=1e-6)
    cursor = track.cursor(reach_m=0.05)
    got = np.array([cursor.nearest(x, y)[0] for x, y in p.tolist()])
    within = truth <= 0.05
    np.testing.assert_allclose(got[within], lateral[within], atol=1e-12)
    assert np.isinf(got[~within]).all()


# --------------------------------------------------------------------------- the bar query
def bar_poses(track, n, seed, step_m=0.0005):
    """A 10-sensor bar (12 mm pitch) weaving along the course: (centre x, y, cos θ, sin θ) per step."""
    rng = np.random.default_rng(seed)
    s = (np.arange(n) * step_m + rng.uniform(0.0, track.length_m)) % track.length_m if track.closed else \
        np.linspace(0.0, track.length_m, n)
    x, y, th = track.pose_at(s)
    phase = rng.uniform(0.0, 2.0 * np.pi, 2)
    weave = 0.03 * np.sin(2.0 * np.pi * s / 0.35 + phase[0])  # up to ±30 mm off the line
    yaw = th + math.radians(25.0) * np.sin(2.0 * np.pi * s / 0.5 + phase[1])  # and ±25° across it
    return np.column_stack([x - weave * np.sin(th), y + weave * np.cos(th), np.cos(yaw), np.sin(yaw)])


OFFSETS = [(i - 4.5) * 0.012 for i in range(10)]


def check_bar(track, poses, reach_m=None):
    """nearest_bar against nearest (point by point) and project; the near range holds every near sensor."""
    cursor = track.cursor() if reach_m is None else track.cursor(reach_m=reach_m)
    single = track.cursor() if reach_m is None else track.cursor(reach_m=reach_m)
    lateral, s = [0.0] * 10, [0.0] * 10
    got, centres, pts = [], [], []
    for xb, yb, c, sn in poses.tolist():
        lat_c, s_c, first, stop = cursor.nearest_bar(xb, yb, c, sn, OFFSETS, lateral, s, 0.0125)
        assert 0 <= first <= stop <= 10
        assert all(not abs(a) < 0.0125 for k, a in enumerate(lateral) if not first <= k < stop)
        got.append(list(zip(lateral, s)))
        centres.append((lat_c, s_c, *single.nearest(xb, yb)))
        pts += [(xb - o * sn, yb + o * c) for o in OFFSETS]
    got, centres, pts = np.array(got).reshape(-1, 2), np.array(centres), np.array(pts)
    point_by_point = np.array([single.nearest(x, y) for x, y in pts.tolist()])
    np.testing.assert_allclose(got, point_by_point, atol=1e-12)  # inf and nan in the same places too
    np.testing.assert_allclose(centres[:, :2], centres[:, 2:], atol=1e-12)
    lat, _ = track.project(pts)  # exact to the polyline (see test_cursor_agrees_with_project_and_brute_force)
    within = np.abs(lat) <= cursor.reach_m
    np.testing.assert_allclose(got[within, 0], lat[within], atol=1e-12)
    assert np.isinf(got[~within, 0]).all()
    return got


def test_nearest_bar_on_arcs_corners_and_straights(loop):
    """The segment loop: polar lookups on its arcs, lines across its cut straights, its right angles."""
    got = check_bar(loop, bar_poses(loop, 3000, seed=1, step_m=0.0015))
    assert np.isfinite(got[:, 0]).mean() > 0.99


@pytest.mark.parametrize("name", ["2025alljapan", "2018student"])
def test_nearest_bar_on_point_files(robotrace, name):
    check_bar(robotrace[name], bar_poses(robotrace[name], 1200, seed=2, step_m=0.004))


@pytest.mark.parametrize("seed", range(3))
def test_nearest_bar_on_random_polylines(tmp_path, seed):
    """Sharp turns, reversals and self-crossings, and a short reach: beyond it, inf."""
    rng = np.random.default_rng(seed)
    turn = rng.normal(0.0, 0.6, 120)
    turn[rng.random(120) < 0.1] = rng.choice([-math.pi / 2, math.pi / 2, 2.5, -2.5])
    heading = np.cumsum(turn)
    step = rng.uniform(1.0, 60.0, 120)
    xy = np.cumsum(np.column_stack([step * np.cos(heading), step * np.sin(heading)]), axis=0)
    track = points_track(tmp_path, xy, closed=seed % 2 == 1)
    check_bar(track, bar_poses(track, 1000, seed, step_m=0.002), reach_m=0.05)


def test_bar_query_structures_of_a_segment_course(loop):
    """Both 100 mm arcs get a polar lookup; a straight cut into 50 mm pieces is one line where its clearances agree."""
    index = loop.cursor()._index
    runs = {id(r): ArcLookup._make(r) for r in index.arcs if r is not None}
    assert len(runs) == 2
    assert all(r.chord_count == 26 for r in runs.values())  # 28 chords each, less the two end ones
    longest = LineRecord._make(max(index.lines, key=lambda line: len(LineRecord._make(line).starts)))
    assert len(longest.starts) == 18 and longest.length == pytest.approx(0.9)  # the first straight, but its ends
    for stored in index.lines:
        line = LineRecord._make(stored)
        members = [PieceRecord._make(r) for r in index.records[line.first:line.first + len(line.starts)]]
        assert all(index.lines[r.number] is stored for r in members)
        assert all((r.clear_left, r.clear_right) == (line.clear_left, line.clear_right) for r in members)


def test_stored_records_are_plain_tuples_in_field_order(loop):
    """The per-step code unpacks the records positionally (exact tuples unpack faster than NamedTuples)."""
    index = loop.cursor()._index
    arc = next(r for r in index.arcs if r is not None)
    assert {type(r) for r in index.records} | {type(r) for r in index.lines} | {type(arc)} == {tuple}
    assert len(index.records[0]) == len(PieceRecord._fields) and PieceRecord._fields[11] == "number"
    assert len(index.lines[0]) == len(LineRecord._fields) and LineRecord._fields[11] == "first"
    assert ArcLookup._fields[:7] + ArcLookup._fields[12:13] == (
        "cx", "cy", "cos_mid", "sin_mid", "per_rad", "half_count", "chord_count", "first")
    assert ArcLookup._make(arc).before in index.records and ArcLookup._make(arc).after in index.records
    vertex = next(v for v in index.vertices if v is not None)
    assert type(vertex) is tuple and len(vertex) == len(VertexRecord._fields)


def test_tracks_of_one_centreline_share_their_query_structures_and_answers():
    """The index is built once per centreline and process (runs of a sweep unpickle the same track
    again and again); a pickle carries no index, and the shared one answers exactly as a fresh one."""
    import pickle

    first = segments_track(straight(400), arc(150, 120), straight(300), arc(200, -90))
    twin = segments_track(straight(400), arc(150, 120), straight(300), arc(200, -90))
    other = segments_track(straight(400), arc(150, 121), straight(300), arc(200, -90))
    a, b = first.cursor(), pickle.loads(pickle.dumps(twin)).cursor()
    assert b.index is a.index and other.cursor().index is not a.index
    assert len(pickle.dumps(first)) < len(pickle.dumps(first.xy)) * 6   # centreline arrays, no index
    rng = np.random.default_rng(3)
    for x, y in rng.uniform([-0.2, -0.3], [1.0, 0.6], size=(200, 2)):
        assert a.nearest(x, y) == b.nearest(x, y)
