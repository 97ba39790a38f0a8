"""Reflectance bar: coverage geometry, levels, height, colours, dead sensor."""

import math

import numpy as np
import pytest

from device_models.reflectance import (
    ReflectanceArray,
    coverage_table,
    disc_fraction_below,
    line_coverage,
    sensor_height_m,
)
from hil.model_params import reflectance_params, robot_params
from hil.scenario import ReflectanceSpec, RobotSpec

W, R = 0.019, 0.003  # line width, footprint radius (m)


def make(line_color="black", offset_mm=125.0, seed=1, dead=None, **spec) -> ReflectanceArray:
    return ReflectanceArray(reflectance_params(ReflectanceSpec(**spec)), robot_params(RobotSpec()), 8.0, W, line_color,
                            offset_mm / 1000.0, np.random.default_rng(seed), dead)


def counts(bar: ReflectanceArray, lateral, z=None):
    """One read with standard normals ``z`` (zero: the noise-free reading)."""
    z = np.zeros(bar.n) if z is None else z
    f = [b + s * z[c] for c, b, s in bar.float_channels]
    i = [int(min(hi, max(lo, math.floor(b + s * z[c] + 0.5)))) for c, b, s, lo, hi in bar.int_channels]
    out = [0] * bar.n
    bar.read(list(lateral), f, 0, i, 0, out, False)
    return out


def test_disc_fraction_limits():
    assert disc_fraction_below(-1.0, R) == 0.0 and disc_fraction_below(1.0, R) == 1.0
    assert disc_fraction_below(0.0, R) == pytest.approx(0.5)
    # half-width strip through the centre: segment area formula
    assert disc_fraction_below(0.5 * R, R) - 0.5 == pytest.approx((math.asin(0.5) + 0.5 * math.sqrt(0.75)) / math.pi)


def test_coverage_is_symmetric_and_monotone():
    d = np.linspace(0, 0.02, 2001)
    c = np.array([line_coverage(x, W, R) for x in d])
    assert all(line_coverage(x, W, R) == pytest.approx(line_coverage(-x, W, R), abs=1e-15) for x in d)
    assert np.all(np.diff(c) <= 1e-15)              # never rises away from the centre
    assert c[0] == 1.0                              # a 19 mm line covers a 6 mm footprint
    assert line_coverage(W / 2, W, R) == pytest.approx(0.5)  # footprint centred on the edge
    assert line_coverage(W / 2 + R + 1e-9, W, R) == 0.0
    # narrow line: partial coverage only, strictly decreasing across the footprint
    narrow = [line_coverage(x, 0.002, R) for x in np.linspace(0, 0.004, 41)]
    assert narrow[0] < 1.0 and all(a > b for a, b in zip(narrow, narrow[1:]))


def test_table_matches_the_closed_form():
    table = coverage_table(W, R)
    for d in np.random.default_rng(0).uniform(0, W / 2 + R, 200):
        assert table[int(d * 1e6)] == pytest.approx(line_coverage(d, W, R), abs=2e-3)
    assert table[-1] == 0.0


def test_response_vs_offset_symmetric_monotone_and_black_over_centre():
    bar = make(gain_spread=0.0, offset_spread_counts=0.0)
    spec = ReflectanceSpec()
    # sensor 0 swept across the line; the others far away
    sweep = [counts(bar, [k * 1e-4] + [math.inf] * 9)[0] for k in range(-150, 151)]
    assert sweep == sweep[::-1]
    centre = len(sweep) // 2
    assert all(a <= b for a, b in zip(sweep[:centre], sweep[1:centre + 1]))
    assert sweep[centre] == round(spec.black_counts)
    assert sweep[0] == round(spec.white_counts)


def test_noise_spread_and_quantisation():
    bar = make(seed=4)
    rng = np.random.default_rng(5)
    reads = np.array([counts(bar, [0.0] * 10, rng.standard_normal(10)) for _ in range(2000)])
    assert reads.dtype.kind == "i" and reads.min() >= 0 and reads.max() <= 4095
    assert np.std(reads[:, 3]) == pytest.approx(8.0, rel=0.1)
    means = reads.mean(axis=0)
    assert np.ptp(means) > 20  # per-sensor offsets (σ = 40 counts) differ from sensor to sensor
    assert abs(np.mean(means) - 3600) < 60


def test_clipping_at_the_adc_range():
    bar = make(black_counts=4090.0, white_counts=10.0, gain_spread=0.0, offset_spread_counts=0.0)
    out = counts(bar, [0.0] * 5 + [math.inf] * 5, np.array([3.0] * 5 + [-3.0] * 5))
    assert out == [4095] * 5 + [0] * 5


def test_height_changes_contrast_and_footprint():
    spec = ReflectanceSpec()
    params = reflectance_params(spec)
    assert sensor_height_m(params, 0.125) == spec.height_mm / 1000
    assert sensor_height_m(params, 0.200) == pytest.approx((spec.height_mm + 75 * spec.height_per_offset_mm) / 1000)
    near, far = (make(offset_mm=o, gain_spread=0.0, offset_spread_counts=0.0) for o in (50.0, 200.0))
    assert near.white_level[0] < spec.white_counts < far.white_level[0]  # less light from higher up
    assert near.black_level[0] == far.black_level[0] == spec.black_counts
    assert far.reach_m > near.reach_m  # wider footprint


def test_white_line_on_black_inverts_the_readings():
    black_line = make("black", gain_spread=0.0, offset_spread_counts=0.0)
    white_line = make("white", gain_spread=0.0, offset_spread_counts=0.0)
    lateral = [0.0, 0.004, 0.008, 0.0105, 0.02] + [math.inf] * 5
    b, w = counts(black_line, lateral), counts(white_line, lateral)
    assert [x + y for x, y in zip(b, w)] == pytest.approx([3600 + 600] * 10, abs=1)
    assert w[0] == 600 and w[-1] == 3600


def test_dead_sensor_is_stuck_at_white():
    bar = make(dead=3, gain_spread=0.0, offset_spread_counts=0.0)
    assert counts(bar, [0.0] * 10)[3] == 600
    with pytest.raises(ValueError, match="dead_sensor"):
        make(dead=10)
