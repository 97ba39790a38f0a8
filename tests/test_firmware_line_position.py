"""Line position (thesis 2.1–2.4), calibration (2.3) and the cases the thesis leaves open."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_ref.line_position import LineSensor, parabola_vertex

N, PITCH = 10, 0.012
WHITE, BLACK = 600.0, 3600.0
EDGE = 0.5 * N * PITCH


def sensor_y(j: int) -> float:
    """Body-frame lateral position of sensor j (index 0 = rightmost, + = left)."""
    return (j - 0.5 * (N - 1)) * PITCH


def readings(line_y, gains=None, line_color="black", width=0.019, radius=0.004) -> list[int]:
    """ADC counts of the bar with line(s) at lateral positions ``line_y`` (m): a smooth footprint."""
    lines = line_y if isinstance(line_y, (list, tuple)) else [line_y]
    out = []
    for j in range(N):
        cover = 0.0
        for y in lines:
            d = abs(sensor_y(j) - y)
            cover = max(cover, min(1.0, max(0.0, (0.5 * width + radius - d) / (2 * radius))) ** 1.5)
        lo, hi = (WHITE, BLACK) if line_color == "black" else (BLACK, WHITE)
        g = 1.0 if gains is None else gains[j]
        bg = BLACK + (lo - BLACK) * g if line_color == "black" else lo * g
        out.append(int(round(bg + (hi - bg) * cover)))
    return out


def calibrated(line_color="black", gains=None) -> LineSensor:
    ls = LineSensor(N, PITCH, line_color, 4095, 0.5, 4)
    bg = readings([], gains, line_color)
    ls.start_calibration()
    for _ in range(20):
        ls.calibrate(bg)
    return ls


@pytest.mark.parametrize("line_y", np.linspace(-0.045, 0.045, 37))
def test_eq_2_4_is_the_vertex_of_the_parabola_through_three_points(line_y):
    ls = calibrated()
    h = ls.update(readings(float(line_y)))
    p = ls.p
    k = int(np.argmin(p))
    assert 0 < k < N - 1
    xs = [sensor_y(i) for i in (k - 1, k, k + 1)]
    a, b, _ = np.polyfit(xs, [p[k - 1], p[k], p[k + 1]], 2)
    assert h == pytest.approx(-b / (2 * a), abs=1e-12)
    assert ls.found and not ls.crossing


def test_parabola_vertex_formula_against_polyfit_with_random_points():
    rng = np.random.default_rng(4)
    for _ in range(50):
        k = int(rng.integers(1, N - 1))
        p_k = rng.uniform(0.0, 0.5)
        p_prev, p_next = p_k + rng.uniform(0.01, 1.0, 2)
        xs = [sensor_y(i) for i in (k - 1, k, k + 1)]
        a, b, _ = np.polyfit(xs, [p_prev, p_k, p_next], 2)
        assert parabola_vertex(p_prev, p_k, p_next, k, N, PITCH) == pytest.approx(-b / (2 * a), abs=1e-12)


def test_sign_convention_line_to_the_left_is_positive():
    ls = calibrated()
    assert ls.update(readings(0.030)) > 0.02      # higher sensor indices are on the left
    assert ls.update(readings(-0.030)) < -0.02
    assert abs(ls.update(readings(0.0))) < 1e-3


def test_h_tracks_the_line_monotonically_between_and_on_sensors():
    ls = calibrated()
    ys = np.linspace(-0.05, 0.05, 201)
    hs = [ls.update(readings(float(y))) for y in ys]
    assert np.all(np.diff(hs) > 0)
    inner = np.abs(ys) < 0.045
    assert np.max(np.abs(np.array(hs)[inner] - ys[inner])) < 0.003   # the vertex method's bias is small


def test_calibration_makes_the_background_read_one():
    gains = [1.0 + 0.05 * math.sin(3 * j) for j in range(N)]
    ls = calibrated(gains=gains)
    ls.update(readings([], gains))
    assert ls.p == pytest.approx([1.0] * N, abs=1e-3)
    assert not ls.found


def test_white_line_on_black_gives_the_same_position():
    black, white = calibrated("black"), calibrated("white")
    for y in (-0.03, -0.007, 0.0, 0.013, 0.041):
        hb = black.update(readings(y, line_color="black"))
        hw = white.update(readings(y, line_color="white"))
        assert hw == pytest.approx(hb, abs=2e-4)
        white.update(readings([], line_color="white"))
        assert white.p == pytest.approx([1.0] * N, abs=2e-3)


def test_edge_sensor_minimum_uses_a_virtual_background_neighbour():
    ls = calibrated()
    h_inner = ls.update(readings(0.048))
    h_edge = ls.update(readings(0.054))      # the line under the leftmost sensor
    assert h_inner < h_edge <= EDGE
    assert h_edge == pytest.approx(0.054, abs=0.002)


def test_line_lost_off_centre_turns_towards_the_side_last_seen():
    ls = calibrated()
    ls.update(readings(0.040))
    h = ls.update(readings([]))
    assert not ls.found and ls.turn == 1 and h == pytest.approx(EDGE)
    ls.update(readings(-0.030))
    assert ls.turn == 0
    assert ls.update(readings([])) == pytest.approx(-EDGE) and ls.turn == -1


def test_line_lost_near_centre_holds_h():
    ls = calibrated()
    h0 = ls.update(readings(0.004))
    assert ls.update(readings([])) == pytest.approx(h0)
    assert ls.turn == 0 and not ls.found


def test_all_black_is_a_crossing_and_holds_the_last_position():
    ls = calibrated()
    h0 = ls.update(readings(-0.006))
    all_black = [int(BLACK)] * N
    assert ls.update(all_black) == pytest.approx(h0)
    assert ls.found and ls.crossing and ls.turn == 0
    assert ls.update(readings(-0.005)) == pytest.approx(-0.005, abs=0.002)
    assert not ls.crossing


def test_one_sided_wide_reading_is_a_right_angle():
    ls = calibrated()
    ls.update(readings(0.0))
    right_half = readings([-0.054, -0.042, -0.030, -0.018, -0.006])
    assert ls.update(right_half) == pytest.approx(-EDGE)
    assert ls.crossing and ls.turn == -1
    assert ls.update(readings([])) == pytest.approx(-EDGE)   # then lost: keep turning right
    assert ls.turn == -1


def test_two_lines_follow_the_one_nearest_the_last_position():
    ls = calibrated()
    ls.update(readings(0.010))
    h = ls.update(readings([0.012, -0.040]))
    assert h == pytest.approx(0.012, abs=0.002)
    ls.update(readings(-0.038))
    assert ls.update(readings([0.012, -0.040])) == pytest.approx(-0.040, abs=0.002)
