"""Course order on constructed courses and bar paths: markers in order, crossings, wrong way, shortcuts."""

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from hil.course_progress import COURSE_ORDER, LAP_DONE, ONGOING, WRONG_WAY, CourseProgress
from hil.scenario import TrackSpec
from hil.track_build import build_track

DT = 1e-3
OFFSET = 0.125
LOCK = 0.06
STEP = 0.001  # bar travel per step (1 m/s)


def track_of(segments, closed=False):
    return build_track(TrackSpec(segments=segments, closed=closed), Path("."))


# an open course with a loop: east 1.5 m, a 270° left arc (R = 0.3 m), then south 1 m across the first straight
ALPHA = [{"straight": {"length_mm": 1500}}, {"arc": {"radius_mm": 300, "angle_deg": 270}},
         {"straight": {"length_mm": 1000}}]
CROSS_A = 1.2                                  # the crossing on the first straight ...
CROSS_B = 1.5 + 0.3 * 1.5 * math.pi + 0.3      # ... and on the last one


class Bar:
    """Moves a sensor-bar centre along a path and feeds the judge what the World would say."""

    def __init__(self, track, lap_end=None):
        self.track, self.world_cursor = track, track.cursor()
        self.truth = SimpleNamespace(s_m=0.0, bar_lateral_m=0.0, x=0.0, y=0.0, theta=0.0, v=0.0, omega=0.0)
        end = lap_end if lap_end is not None else track.length_m - (0.0 if track.closed else 0.005)
        self.judge = CourseProgress(track, self.truth, track.cursor(), lock_m=LOCK, offset_m=OFFSET, dt_s=DT,
                                    lap_end_m=end)
        self.xy, self.theta = np.array(track.start_pose()[:2]), track.start_pose()[2]

    def go(self, points, headings) -> int:
        """Visit each point (bar centre) with its heading; the first verdict that is not ONGOING, else ONGOING."""
        truth = self.truth
        for (x, y), th in zip(points, headings):
            step = math.hypot(x - self.xy[0], y - self.xy[1])
            truth.omega = (th - self.theta) / DT
            self.xy, self.theta = np.array([x, y]), th
            truth.x, truth.y, truth.theta = x - OFFSET * math.cos(th), y - OFFSET * math.sin(th), th
            truth.v = step / DT
            truth.bar_lateral_m, truth.s_m = self.world_cursor.nearest(x, y)
            verdict = self.judge.advance()
            if verdict != ONGOING:
                return verdict
        return ONGOING

    def along(self, s0, s1, backwards=False) -> int:
        """Drive along the course from s0 to s1 (facing against the course when ``backwards``)."""
        s = np.arange(s0, s1, STEP if s1 >= s0 else -STEP)
        x, y, th = self.track.pose_at(s)
        return self.go(np.column_stack([x, y]), th + (math.pi if backwards else 0.0))

    def line(self, to_xy, heading, steps=None) -> int:
        """Drive straight from the bar's point to ``to_xy`` with a fixed heading."""
        n = steps or max(1, int(math.hypot(*(np.asarray(to_xy) - self.xy)) / STEP))
        pts = self.xy + (np.asarray(to_xy) - self.xy) * np.arange(1, n + 1)[:, None] / n
        return self.go(pts, np.full(n, heading))


def test_a_lap_along_the_line_passes_every_marker_in_order():
    track = track_of(ALPHA)
    bar = Bar(track)
    assert bar.judge.markers_passed == 1  # the start line is the first marker
    assert bar.along(0.0, track.length_m + 0.01) == LAP_DONE
    assert bar.judge.markers_passed == bar.judge.markers_total == len(track.markers_s) == 8
    assert bar.judge.progress_m == pytest.approx(track.length_m - 0.005, abs=2 * STEP)


def test_a_closed_lap_ends_on_the_start_line_after_all_markers():
    track = track_of([{"straight": {"length_mm": 1000}}, {"arc": {"radius_mm": 300, "angle_deg": 180}},
                      {"straight": {"length_mm": 1000}}, {"arc": {"radius_mm": 300, "angle_deg": 180}}], closed=True)
    bar = Bar(track)
    assert bar.along(0.0, track.length_m - 0.01) == ONGOING
    assert bar.judge.markers_passed == bar.judge.markers_total == 8  # all but the goal: the lap is not done
    assert bar.along(track.length_m - 0.01, track.length_m + 0.01) == LAP_DONE


def test_markers_count_only_in_order():
    track = track_of([{"straight": {"length_mm": 3000}}])
    bar = Bar(track)
    assert bar.along(0.0, 1.26) == ONGOING and bar.judge.markers_passed == 3  # 0, 0.5, 1.0
    assert bar.along(1.26, 1.2) == ONGOING  # a few cm back: still the same markers
    assert bar.judge.markers_passed == 3


def test_driving_backwards_on_the_line_is_wrong_way():
    track = track_of([{"straight": {"length_mm": 3000}}])
    bar = Bar(track)
    assert bar.along(0.0, 1.5) == ONGOING
    assert bar.along(1.5, 0.0, backwards=True) == WRONG_WAY
    assert bar.judge.progress_m == pytest.approx(1.5 - 0.1, abs=3 * STEP)
    assert bar.judge.detail.startswith("drove against the course from s = 1.50 m to s = 1.40 m")


def test_a_robot_that_loses_the_line_and_reverses_on_the_straight_is_wrong_way_never_complete():
    track = track_of([{"straight": {"length_mm": 3000}}])
    bar = Bar(track)
    assert bar.along(0.0, 1.2) == ONGOING
    assert bar.line((1.25, 0.09), 0.5) == ONGOING and bar.judge.state == "lost"  # off the line, 90 mm aside
    assert bar.line((1.17, 0.0), math.pi) == ONGOING  # back onto the line, facing the start
    assert bar.judge.state == "tracked"
    verdict = bar.along(1.17, 0.0, backwards=True)
    assert verdict == WRONG_WAY and bar.judge.markers_passed == 3
    assert bar.judge.progress_m < 1.2


def test_a_crossing_driven_straight_through_keeps_the_branch():
    track = track_of(ALPHA)
    bar = Bar(track)
    assert bar.along(0.0, CROSS_A + 0.2) == ONGOING
    assert bar.judge.state == "tracked" and bar.judge.progress_m == pytest.approx(CROSS_A + 0.2, abs=2 * STEP)
    assert bar.along(CROSS_A + 0.2, track.length_m + 0.01) == LAP_DONE  # through the crossing again, southbound


def test_taking_the_other_branch_at_a_crossing_is_course_order_naming_the_skipped_section():
    track = track_of(ALPHA)
    bar = Bar(track)
    assert bar.along(0.0, CROSS_A) == ONGOING
    verdict = bar.along(CROSS_B, CROSS_B + 0.5)  # turned south at the crossing: the loop skipped
    assert verdict == COURSE_ORDER
    a, b = (float(x) for x in bar.judge.detail.split("from s = ")[1].split(" m was")[0].split(" to s = "))
    assert a == pytest.approx(CROSS_A, abs=0.01)
    assert b == pytest.approx(CROSS_B, abs=LOCK + 0.01)  # rejoined where the first branch went out of reach
    assert bar.judge.progress_m == pytest.approx(CROSS_A, abs=0.01) and bar.judge.markers_passed == 3


def test_taking_the_other_branch_against_the_course_is_wrong_way():
    track = track_of(ALPHA)
    bar = Bar(track)
    assert bar.along(0.0, CROSS_A) == ONGOING
    assert bar.along(CROSS_B, CROSS_B - 0.5, backwards=True) == WRONG_WAY  # turned north at the crossing
    assert "left the course at s = 1.20 m and drove against it" in bar.judge.detail


def test_a_line_found_again_where_it_was_left_relocks():
    """Off the line in an arc, back onto it a little further on (the curve cut short): the lap goes on."""
    track = track_of(ALPHA)
    bar = Bar(track)
    s_out = 1.5 + 0.3 * 0.5
    assert bar.along(0.0, s_out) == ONGOING
    x, y, _ = track.pose_at(s_out + 0.25)
    cx, cy = 1.5, 0.3
    out = np.array([cx, cy]) + 1.3 * (bar.xy - np.array([cx, cy]))  # 90 mm outside the arc
    assert bar.line(out, bar.theta) == ONGOING and bar.judge.state == "lost"
    assert bar.line((x, y), bar.theta + 0.8) == ONGOING and bar.judge.state == "tracked"
    assert bar.judge.progress_m == pytest.approx(s_out + 0.25, abs=0.01)
    assert bar.along(s_out + 0.25, track.length_m + 0.01) == LAP_DONE
    assert bar.judge.markers_passed == bar.judge.markers_total


def test_a_line_crossed_while_lost_is_not_a_rejoin():
    """Lost beside the first straight, the bar crosses the last one at right angles and finds its own again."""
    track = track_of(ALPHA)
    bar = Bar(track)
    assert bar.along(0.0, 1.0) == ONGOING
    assert bar.line((1.0, -0.1), -math.pi / 2) == ONGOING and bar.judge.state == "lost"
    assert bar.line((1.4, -0.1), 0.0) == ONGOING  # across the southbound straight at x = 1.2
    assert bar.judge.state in ("lost", "probing")
    assert bar.line((1.45, 0.0), math.pi / 4) == ONGOING and bar.judge.state == "tracked"
    assert bar.judge.progress_m == pytest.approx(1.45, abs=0.01)


def test_a_lap_end_before_the_last_marker_counts_it():
    """An open course whose length is a marker spacing: the marker on the goal is passed at the lap end."""
    track = track_of([{"straight": {"length_mm": 1000}}])
    bar = Bar(track)
    assert track.markers_s.tolist() == [0.0, 0.5, 1.0]
    assert bar.along(0.0, 1.01) == LAP_DONE and bar.judge.markers_passed == 3


def test_a_line_found_again_a_little_behind_relocks_and_the_lap_goes_on():
    track = track_of([{"straight": {"length_mm": 3000}}])
    bar = Bar(track)
    assert bar.along(0.0, 1.5) == ONGOING
    assert bar.line((1.45, 0.09), 2.0) == ONGOING and bar.judge.state == "lost"  # swung aside and back
    assert bar.line((1.33, 0.0), 0.3) == ONGOING and bar.judge.state == "tracked"
    assert bar.judge.progress_m == pytest.approx(1.33, abs=0.01)
    assert bar.along(1.33, track.length_m + 0.01) == LAP_DONE and bar.judge.markers_passed == 7
    bar = Bar(track)
    assert bar.along(0.0, 1.5) == ONGOING
    assert bar.line((1.45, 0.09), 2.0) == ONGOING
    assert bar.line((1.33, 0.0), 0.3) == ONGOING
    assert bar.along(1.33, 1.0, backwards=True) == WRONG_WAY  # 0.1 m against the course from where it was found
    assert bar.judge.detail == "drove against the course from s = 1.41 m to s = 1.31 m"  # found at 1.41 m


def test_another_section_far_behind_driven_forwards_is_course_order():
    """Round the loop to the second crossing, then east along the first straight again: out of order."""
    track = track_of(ALPHA)
    bar = Bar(track)
    assert bar.along(0.0, CROSS_B) == ONGOING
    assert bar.along(CROSS_A, CROSS_A + 0.5) == COURSE_ORDER
    assert bar.judge.detail.startswith(f"left the course at s = {CROSS_B:.2f} m and rejoined it 1.9")
    assert bar.judge.detail.endswith("m behind, at s = 1.26 m")
