"""Wheel speed by the least-squares slope of eqs. 2.5–2.14, kept as O(1) running sums."""

from __future__ import annotations

import numpy as np
import pytest

from firmware_ref.wheel_speed import WheelSpeed

TAU = 1e-3
MPC = np.pi * 0.060 / 40960          # metres per count


def slope_direct(y: list[int], tau: float) -> float:
    """Eqs. 2.9–2.14 written out over the window, x_1 = 0 (counts per second)."""
    m = len(y)
    xx = tau * tau * sum(i * i for i in range(1, m))            # 2.9
    x1 = tau * (m * m - m) / 2                                   # 2.10
    one_y = sum(y)                                               # 2.12
    xy = tau * sum(i * y[i] for i in range(1, m))                # 2.13 (y_{i+1}, 0-based y[i])
    return (m * xy - x1 * one_y) / (m * xx - x1 * x1)            # 2.14


def counts(n: int, rate: float, noise: float, seed: int, start: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * TAU
    pos = start + rate * t + 300 * np.sin(7 * t) + rng.normal(0, noise, n)
    return np.floor(pos).astype(np.int64)


@pytest.mark.parametrize("m", [2, 3, 5, 16, 33, 64])
def test_running_sums_equal_the_direct_formula_and_polyfit(m):
    y = counts(600, rate=80_000, noise=3.0, seed=m)
    ws = WheelSpeed(m, TAU, MPC)
    ws.rebase(int(y[0]) & 0xFFFF)
    for i in range(1, len(y)):
        ws.push(int(y[i]) & 0xFFFF)                # the counter wraps at 2**16: 48 wraps here
        if i >= m:
            window = (y[i - m + 1:i + 1] - y[0]).tolist()
            direct = slope_direct(window, TAU) * MPC
            fit = np.polyfit(np.arange(m) * TAU, window, 1)[0] * MPC
            assert ws.v == pytest.approx(direct, rel=1e-12, abs=1e-12)
            assert ws.v == pytest.approx(fit, rel=1e-9, abs=1e-9)


def test_unwrapped_increments_follow_the_counter_through_its_wrap():
    ws = WheelSpeed(8, TAU, MPC)
    ws.rebase(65530)
    assert [ws.push(r) for r in (65535, 3, 10, 65533)] == [5, 4, 7, -13]
    assert ws.count == 3


def test_constant_speed_reads_exactly_after_the_window_fills():
    ws = WheelSpeed(16, TAU, MPC)
    ws.rebase(0)
    for i in range(1, 40):
        ws.push(100 * i)
    assert ws.v == pytest.approx(100 / TAU * MPC, rel=1e-12)


def test_at_rest_after_a_rebase_the_speed_is_zero():
    ws = WheelSpeed(16, TAU, MPC)
    ws.rebase(12345)
    ws.push(12345)
    assert ws.v == 0.0
