"""Fast-lap velocity profile (4.1, 4.2) on hand-worked cases, and the error bound (3.19–3.24)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_ref.interface import MapDump
from firmware_ref.profile import accel_limit, corner_speed, moving_mean, plan_profile, speed_caps
from firmware_ref.uncertainty import line_bound, map_bound, robot_bound

S = np.arange(11) * 0.5                                  # 11 samples, Δs = 0.5 m
R2, R3, R5, R6 = math.sqrt(2), math.sqrt(3), math.sqrt(5), math.sqrt(6)
KW = dict(window_m=0.1, a_d=4.0, a_w=1.0, v_top=3.0, v_end=1.0)   # 2·a_w·Δs = 1 (m/s)²


def curvature(k6: float, k7: float) -> np.ndarray:
    k = np.zeros(11)
    k[6], k[7] = k6, k7
    return k


def test_eq_4_1_corner_speed():
    assert corner_speed(np.array([0.0, -2.0, 0.5]), 5.0) == pytest.approx(math.sqrt(5.0 / 2.0))
    assert corner_speed(np.zeros(3), 5.0) == math.inf


def test_hand_worked_global_profile():
    """Corner K = 1 at s = 3.0, 3.5 m: v_z = √(4/1) = 2 (4.1); top speed 3; |v² − v_p²| ≤ 1 (4.2)."""
    p = plan_profile(S, curvature(1.0, 1.0), mode="global", **KW)
    assert p.v_corner == pytest.approx(2.0)
    assert p.v == pytest.approx([1, R2, R3, 2, R5, R5, 2, 2, R3, R2, 1])


def test_hand_worked_global_profile_takes_the_largest_curvature_for_every_corner():
    p = plan_profile(S, curvature(1.0, 4.0), mode="global", **KW)
    assert p.v_corner == pytest.approx(1.0)              # √(4/4), applied at both corner samples
    assert p.v == pytest.approx([1, R2, R3, 2, R3, R2, 1, 1, R2, R2, 1])


def test_hand_worked_per_corner_profile():
    p = plan_profile(S, curvature(1.0, 4.0), mode="per_corner", **KW)
    assert p.v == pytest.approx([1, R2, R3, 2, 2, R3, R2, 1, R2, R2, 1])


def test_profile_respects_4_1_and_4_2_on_a_random_path():
    rng = np.random.default_rng(3)
    s = np.cumsum(rng.uniform(0.004, 0.006, 3000))
    k = np.convolve(rng.normal(0, 3, 3000), np.ones(80) / 80, mode="same")
    for mode in ("global", "per_corner"):
        p = plan_profile(s, k, window_m=0.05, a_d=5.0, a_w=4.0, v_top=2.5, v_end=0.5, mode=mode)
        assert np.all(p.v ** 2 * np.abs(p.k) <= 5.0 * (1 + 1e-9))
        assert np.all(np.abs(np.diff(p.v ** 2)) <= 2 * 4.0 * np.diff(s) * (1 + 1e-9))
        assert p.v[0] == pytest.approx(0.5) and p.v[-1] == pytest.approx(0.5) and p.v.max() <= 2.5


def test_global_caps_straights_at_top_speed_and_corners_at_the_corner_speed():
    """|K| > a_d/v_top² = 0.44 is a corner: all corners get √(4/max|K|) = √2 (4.1)."""
    k = np.array([0.0, 0.5, 2.0, 0.2])
    assert speed_caps(k, 4.0, 3.0, "global") == pytest.approx([3.0, math.sqrt(2), math.sqrt(2), 3.0])
    assert speed_caps(k, 4.0, 3.0, "per_corner") == pytest.approx([3.0, math.sqrt(8), math.sqrt(2), 3.0])


def test_moving_mean_over_a_distance_window():
    s = np.arange(7) * 0.01
    k = np.array([0.0, 0.0, 3.0, 0.0, 6.0, 0.0, 0.0])
    got = moving_mean(s, k, 0.02 + 1e-9)                 # ±1 sample, shrinking at the ends
    want = [0.0, 1.0, 1.0, 3.0, 2.0, 2.0, 0.0]
    assert got == pytest.approx(want)


def test_accel_limit_forward_and_backward_passes():
    v = accel_limit(np.arange(5) * 1.0, np.full(5, 10.0), a_w=0.5, v_start=0.0, v_end=0.0)
    assert v == pytest.approx([0.0, 1.0, R2, 1.0, 0.0])


# --------------------------------------------------------------------------- bound of 3.24
def test_robot_bound_on_a_straight_by_hand():
    n, T = 100, 0.005
    xi = robot_bound(np.zeros(n), np.full(n, T), dT=1e-5, dtheta=1e-3)
    ex, ey = 1e-5 * np.arange(1, n + 1), 1e-3 * T * np.arange(1, n + 1)     # 3.20 with θ = 0
    assert xi == pytest.approx(np.sqrt(ex ** 2 + ey ** 2 + 1e-6))           # 3.21


def test_line_bound_grows_with_offset_and_distance():
    theta = np.linspace(0, 2 * np.pi, 500)
    T = np.full(500, 0.005)
    bounds = [line_bound(theta, T, l, 1e-5, 2e-3, 5e-4) for l in (0.05, 0.125, 0.2)]
    for b in bounds:
        assert np.all(np.diff(b) > 0)
    assert np.all(bounds[0] < bounds[1]) and np.all(bounds[1] < bounds[2])
    assert bounds[2] - bounds[0] == pytest.approx(np.full(500, 0.15 * 2e-3))    # l·Δθ (3.24)


def test_map_bound_uses_the_map_increments():
    s = np.arange(1, 201) * 0.005
    dump = MapDump(robot_s=s, robot_theta=np.zeros(200), offset_m=0.1)
    assert map_bound(dump, 1e-5, 1e-3, 1e-4) == pytest.approx(
        line_bound(np.zeros(200), np.full(200, 0.005), 0.1, 1e-5, 1e-3, 1e-4))
