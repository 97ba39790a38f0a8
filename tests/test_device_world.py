"""The World on real tracks: analytic plant results, sensor streams, seeds, surfaces, line geometry."""

import math
from pathlib import Path

import numpy as np
import pytest

from device_models.frames import ADC_VREF_V, GYRO_DPS_PER_DIGIT, ActuatorFrame
from device_models.world_fused import FusedWorld
from hil.model_params import world_params
from hil.scenario import FaultSpec, PlantSpec, Scenario, TrackSpec
from hil.track_build import build_track

HERE = Path(__file__).parent


def straight(length_mm=2000.0, **track) -> TrackSpec:
    """A straight along +x from the origin; the long runs drive off its end (sensors then see background)."""
    return TrackSpec(segments=[{"straight": {"length_mm": length_mm}}], **track)


def world(track: TrackSpec | None = None, seed=1, offset_mm=125.0, **sections) -> FusedWorld:
    sc = Scenario(name="t", track=track or straight(), **sections)
    return FusedWorld(world_params(sc), build_track(sc.track, HERE), offset_mm / 1000.0, np.random.default_rng(seed))


def drive(w: FusedWorld, duty_l: int, duty_r: int, steps: int, brake=False) -> None:
    cmd = ActuatorFrame(duty_l, duty_r, brake)
    for _ in range(steps):
        w.sense()
        w.actuate(cmd)


def mean_adc(w: FusedWorld, steps: int) -> np.ndarray:
    """Mean ADC counts over ``steps`` reads at rest (the frame is refilled in place: copy)."""
    return np.mean([list(w.sense().adc) for _ in range(steps)], axis=0)


def unwrap(counts: list[int]) -> np.ndarray:
    d = np.diff(np.array(counts, dtype=np.int64)) & 0xFFFF
    return np.concatenate([[0], np.cumsum(np.where(d >= 0x8000, d - 0x10000, d))])


# ------------------------------------------------------------------ plant, analytic
@pytest.mark.parametrize("rint", [0.0, 0.3])
def test_constant_pwm_reaches_the_analytic_steady_speed(rint):
    w = world(plant=PlantSpec(battery={"voltage_v": 7.4, "internal_resistance_ohm": rint}))
    duty = 1500
    drive(w, duty, duty, 15000)
    mc = w.motor_constants
    # steady state: the motor supplies its friction, i = I_free; V_bat = V_oc − R_int·2·d·I_free
    i_free = mc.friction_nm / mc.k_t
    vbat = 7.4 - rint * 2 * (duty / 10000) * i_free
    v_expected = (duty / 10000 * vbat - mc.resistance_ohm * i_free) / mc.k_e * 0.030
    assert w.truth.v == pytest.approx(v_expected, rel=0.01)
    assert w.truth.vbat_v == pytest.approx(vbat, rel=1e-3)
    assert w.truth.current_left_a == pytest.approx(i_free, rel=0.05)
    assert abs(w.truth.y) < 1e-9 and abs(w.truth.theta) < 1e-12


def test_equal_and_opposite_pwm_spins_in_place():
    w = world()
    x0, y0 = w.truth.x, w.truth.y
    drive(w, -2000, 2000, 2000)
    assert math.hypot(w.truth.x - x0, w.truth.y - y0) < 1e-9
    assert w.truth.theta > 3.0 and w.truth.omega > 0  # counter-clockwise
    assert w.truth.wheel_angle_left == pytest.approx(-w.truth.wheel_angle_right)


def test_encoder_counts_match_wheel_travel_including_wrap():
    w = world()
    x0 = w.truth.x
    raw_l, raw_r = [], []
    cmd = ActuatorFrame(3000, 3000)
    for _ in range(3000):
        f = w.sense()
        raw_l.append(f.enc_left)
        raw_r.append(f.enc_right)
        w.actuate(cmd)
    f = w.sense()
    raw_l.append(f.enc_left)
    raw_r.append(f.enc_right)
    counts = unwrap(raw_l)
    assert np.array_equal(unwrap(raw_r), counts)  # same motors, same wheels: same counts
    assert max(raw_l) > 60000 and counts[-1] > 3 * 65536  # wrapped several times
    cpr = 40960
    # counts follow the motor angle exactly (floor), the wheel within the gear play
    assert counts[-1] == math.floor(w.truth.motor_angle_left * cpr / (2 * math.pi))
    travel = w.truth.x - x0  # straight along +x, no slip at this torque
    play = math.radians(1.0)
    assert counts[-1] * math.pi * 0.060 / cpr == pytest.approx(travel, abs=0.030 * play + 1e-5)
    assert w.truth.slip_left == pytest.approx(0.0, abs=1e-9)


def test_backlash_is_a_dead_band_in_the_encoder_counts():
    """From rest the encoder counts half the play before the wheel turns; on a reversal
    the counts run back through the whole play while the wheel keeps rolling forward."""
    w = world()
    counts_per_rad = 40960 / (2 * math.pi)
    play = math.radians(1.0)
    cmd = ActuatorFrame(1500, 1500)
    enc = []
    while w.truth.wheel_angle_left == 0.0:
        enc.append(w.sense().enc_left)
        w.actuate(cmd)
    # ≈ 57 counts with the wheel still (the last read is up to one step's advance short of it)
    assert play / 2 * counts_per_rad - 8 < enc[-1] <= play / 2 * counts_per_rad
    assert len(enc) > 5
    drive(w, 1500, 1500, 500)
    lead = w.sense().enc_left - w.truth.wheel_angle_left * counts_per_rad  # motor ahead by half the play
    assert lead == pytest.approx(play / 2 * counts_per_rad, abs=1.5)
    wheel_before = w.truth.wheel_angle_left
    drive(w, -1500, -1500, 15)  # reversed: the motor crosses the play, the wheel is not driven
    assert w.truth.wheel_angle_left > wheel_before  # still rolling forward
    lag = w.sense().enc_left - w.truth.wheel_angle_left * counts_per_rad
    assert lag == pytest.approx(-play / 2 * counts_per_rad, abs=1.5)  # ≈ 114 counts swept


def test_above_the_count_rate_limit_the_measured_speed_collapses():
    limit = 2.0e5  # counts/s: 0.92 m/s on 60 mm wheels
    w = world(faults=FaultSpec(encoder_max_count_rate_hz=limit))
    cpr_per_m = 40960 / (math.pi * 0.060)
    true, measured = [], []
    prev = w.sense().enc_left
    cmd = ActuatorFrame(2500, 2500)
    for _ in range(6000):
        w.actuate(cmd)
        raw = w.sense().enc_left
        d = (raw - prev) & 0xFFFF
        measured.append((d - 0x10000 if d >= 0x8000 else d) / w.dt)
        prev = raw
        true.append(w.truth.v * cpr_per_m)
    true, measured = np.array(true), np.array(measured)
    below = true < 0.95 * limit
    assert np.allclose(measured[below][50:], true[below][50:], rtol=0.02, atol=2000)
    above = true > 1.3 * limit
    assert above.sum() > 500
    assert np.all(measured[above] < 0.75 * limit)  # collapses while the real speed rises
    assert np.allclose(measured[above], (2 - true[above] / limit) * limit, rtol=0.02, atol=2000)


def test_turn_above_mu_g_slides_and_truth_reports_it():
    w = world()
    drive(w, 3000, 3000, 3000)
    drive(w, -3000, 3000, 400)
    assert w.truth.sliding and w.truth.slip_lateral < 0.0  # outward in a left turn


# ------------------------------------------------------------------ sensors
def test_truth_lateral_matches_the_bar_geometry_on_a_straight():
    w = world()
    assert w.truth.x == pytest.approx(-0.125)  # built with the bar centre on the track's start
    w.reset(0.0, 0.0, 0.0)
    w.sense()
    t = w.truth
    pitch = 0.012
    assert t.sensor_lateral_m == pytest.approx([(i - 4.5) * pitch for i in range(10)], abs=1e-9)
    assert t.bar_lateral_m == pytest.approx(0.0, abs=1e-9) and t.s_m == pytest.approx(0.125, abs=1e-9)


def test_sensors_over_the_line_read_black_and_the_rest_white():
    w = world()
    adc = mean_adc(w, 200)
    bar = w.bar
    # sensors 4 and 5 sit 6 mm from the centre of a 19 mm line: their 3 mm footprints are covered;
    # the next ones, 18 mm out, are beyond the line's edge plus a footprint (12.5 mm)
    for i in (4, 5):
        assert adc[i] == pytest.approx(bar.black_level[i], abs=3)
    for i in (0, 1, 2, 3, 6, 7, 8, 9):
        assert adc[i] == pytest.approx(bar.white_level[i], abs=3)
    w.reset(0.0, 0.003, 0.0)  # 3 mm left of the line: sensor 5 is 9 mm from its centre, partly covered
    adc = mean_adc(w, 200)
    assert adc[4] == pytest.approx(bar.black_level[4], abs=3)
    assert bar.white_level[5] + 100 < adc[5] < bar.black_level[5] - 100


def test_surface_override_shows_background():
    w = world()
    w.surface_override = "background"
    adc = mean_adc(w, 200)
    assert adc == pytest.approx(w.bar.white_level, abs=3)
    assert w.truth.bar_lateral_m == pytest.approx(0.0, abs=1e-9)  # truth still sees the line
    w.surface_override = None
    assert w.sense().adc[4] > 3000
    with pytest.raises(ValueError):
        w.surface_override = "white"


def test_white_line_on_black_inverts_the_readings():
    w = world(straight(line_color="white", background_color="black"))
    adc = mean_adc(w, 200)
    assert adc[4] == pytest.approx(w.bar.white_level[4], abs=3)
    assert adc[0] == pytest.approx(w.bar.black_level[0], abs=3)
    w.surface_override = "background"
    assert mean_adc(w, 200) == pytest.approx(w.bar.black_level, abs=3)


def test_no_line_past_the_end_of_an_open_course():
    w = world(straight(500.0))
    w.reset(0.500 - 0.125 + 0.030, 0.0, 0.0)  # bar 30 mm past the line's end
    adc = mean_adc(w, 100)
    assert adc == pytest.approx(w.bar.white_level, abs=3)
    w.reset(0.500 - 0.125 - 0.030, 0.0, 0.0)  # 30 mm before it: the line is there
    assert mean_adc(w, 100)[4] == pytest.approx(w.bar.black_level[4], abs=3)


def test_a_crossing_reads_as_line():
    # out along +x, a 270° loop to the left, back down through the first straight at x = 0.3 m
    loop = TrackSpec(segments=[{"straight": {"length_mm": 400}}, {"arc": {"radius_mm": 100, "angle_deg": 270}},
                               {"straight": {"length_mm": 400}}])
    w = world(loop)
    w.reset(0.300 - 0.125, 0.0, 0.0)  # the bar lies along the crossing line
    adc = mean_adc(w, 100)
    assert adc == pytest.approx(w.bar.black_level, abs=3)  # every sensor sees line
    assert max(abs(d) for d in w.truth.sensor_lateral_m) < 1e-6
    w.reset(0.240 - 0.125, 0.0, 0.0)  # 60 mm before it: only the first line, centred
    adc = mean_adc(w, 100)
    assert adc[0] == pytest.approx(w.bar.white_level[0], abs=3)
    assert adc[4] == pytest.approx(w.bar.black_level[4], abs=3)


def test_gyro_at_rest_reads_its_bias():
    w = world()
    z = [w.sense().gyro[2] for _ in range(3000)]
    sigma = 0.03 * math.sqrt(500) / GYRO_DPS_PER_DIGIT
    assert np.mean(z) == pytest.approx(0.5 / GYRO_DPS_PER_DIGIT, abs=4 * sigma / math.sqrt(3000))
    assert w.frame.accel[2] == pytest.approx(16393, abs=200)


def test_battery_adc_and_timestamp():
    w = world()
    drive(w, 0, 0, 1234)
    f = w.sense()
    assert f.t_us == 1_234_000
    assert f.vbat_adc == pytest.approx(7.4 / 3.0 / ADC_VREF_V * 4095, abs=40)


# ------------------------------------------------------------------ streams and contract
def record(w: FusedWorld, steps=600) -> list:
    frames = []
    for k in range(steps):
        frames.append(w.sense().copy())
        w.actuate(ActuatorFrame(2000 + k, 1800, False))
    return [(f.t_us, f.adc, f.enc_left, f.enc_right, f.gyro, f.accel, f.mag, f.vbat_adc) for f in frames]


def test_same_seed_same_stream_different_seed_differs():
    a, b, c = record(world(seed=7)), record(world(seed=7)), record(world(seed=8))
    assert a == b
    assert a != c
    assert sum(x[1] != y[1] for x, y in zip(a, c)) > 500  # the ADC noise differs almost every step


def test_sense_refills_the_same_frame_and_reset_keeps_the_clock():
    w = world()
    f = w.sense()
    drive(w, 3000, 3000, 500)
    assert w.sense() is f
    enc = f.enc_left
    w.reset(1.0, 0.0, 0.0)
    assert w.truth.v == 0.0 and w.truth.x == 1.0
    assert w.sense().t_us == 500_000 and w.frame.enc_left == enc
