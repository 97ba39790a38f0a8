"""Encoder counter: quantisation, 16-bit wrap, motor-side counting and the count-rate limit."""

import math

import pytest

from device_models.encoder import Encoder, aliased_increment

CPR = 40960
DT = 1e-3
RAD_PER_COUNT = 2 * math.pi / CPR


def test_counter_is_the_floor_of_the_angle_and_wraps_at_16_bit():
    enc = Encoder(CPR, None, DT)
    assert enc.update(2.5 * RAD_PER_COUNT) == 2
    assert enc.update(-0.5 * RAD_PER_COUNT) == 0xFFFF  # one count below zero
    total = 0
    prev = enc.value
    for k in range(1, 3001):  # 3 wheel turns in 3000 steps, 41 counts per step
        raw = enc.update(k * 3 * 2 * math.pi / 3000)
        total += (raw - prev) & 0xFFFF
        prev = raw
    assert total == 3 * CPR + 1  # from −1 to 3·CPR: the wrap is invisible to a modular diff
    assert enc.value == (3 * CPR) % 65536


def test_aliased_increment_is_a_triangle_wave():
    n = 1000.0
    for true, seen in [(500, 500), (1000, 1000), (1500, 500), (2000, 0), (2500, -500), (3500, -500),
                       (4000, 0), (4500, 500), (-1500, -500)]:
        assert aliased_increment(true, n) == pytest.approx(seen)


@pytest.mark.parametrize("factor", [0.5, 0.9, 1.2, 1.6, 1.9])
def test_measured_speed_collapses_above_the_count_rate_limit(factor):
    limit = 1.5e6
    rate = factor * limit  # counts/s
    enc = Encoder(CPR, limit, DT)
    prev, measured = enc.value, 0
    for k in range(1, 101):
        raw = enc.update(k * rate * DT * RAD_PER_COUNT)
        d = (raw - prev) & 0xFFFF
        measured += d - 65536 if d >= 32768 else d
        prev = raw
    measured_rate = measured / 0.1
    expected = rate if factor <= 1 else (2 - factor) * limit
    assert measured_rate == pytest.approx(expected, rel=1e-3)
    if factor > 1:
        assert measured_rate < limit * (2 - factor) + 1 and enc.lost > 0
