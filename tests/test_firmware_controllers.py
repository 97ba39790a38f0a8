"""Wheel-speed PI (2.15) with anti-windup, line PID (2.16) and the offset-scheduled gain (2.20)."""

from __future__ import annotations

import math

import pytest

from firmware_ref.controllers import PI, LinePID, WheelPair, scheduled_kp, steering_priority

DT = 1e-3


def clamped(pi: PI, e: float, limit: float) -> float:
    y = pi.output(e)
    applied = max(-limit, min(limit, y))
    pi.commit(y, applied)
    return applied


def test_pi_is_the_ind_form_with_trapezoidal_integration():
    kp, ki = 2.0, 50.0
    pi = PI(kp, ki, DT)
    errors = [0.3 * math.sin(0.01 * i) + 0.1 for i in range(500)]
    integral, prev = 0.0, 0.0
    for e in errors:
        integral += 0.5 * DT * (e + prev)          # trapezoidal rule
        prev = e
        assert clamped(pi, e, 1e9) == pytest.approx(kp * e + ki * integral, rel=1e-12)


def test_pi_anti_windup_stops_the_integrator_while_saturated():
    pi = PI(1.0, 100.0, DT)
    for _ in range(2000):
        assert clamped(pi, 10.0, 5.0) == 5.0           # saturated for 2 s
    assert pi.integ <= 5.0                         # a free integrator would hold 2000
    assert clamped(pi, -1.0, 5.0) < 5.0                # so the output leaves saturation at once


def test_pi_integrator_may_move_back_out_of_saturation():
    pi = PI(1.0, 100.0, DT)
    pi.integ = 10.0                                # wound up above the limit
    assert clamped(pi, -1.0, 5.0) == 5.0               # still clamped high, but integrating down: kept
    assert pi.integ < 10.0
    pi.integ = -3.0
    clamped(pi, -20.0, 5.0)                            # clamped low and integrating further down: refused
    assert pi.integ == -3.0


def test_steering_priority_keeps_the_difference():
    for vl, vr in [(9.0, 11.0), (-3.0, 12.0), (2.0, 3.0), (-20.0, -12.0)]:
        al, ar = steering_priority(vl, vr, 7.4)
        assert max(abs(al), abs(ar)) <= 7.4 + 1e-12
        if abs(vr - vl) <= 2 * 7.4:
            assert ar - al == pytest.approx(vr - vl)
    assert steering_priority(2.0, 3.0, 7.4) == (2.0, 3.0)


def test_wheel_pair_commits_each_integrator_against_its_applied_voltage():
    pair = WheelPair(1.0, 100.0, DT)
    for _ in range(1000):
        vl, vr = pair.volts(20.0, 20.0, 7.4)       # both ask for full forward
    assert vl == vr == pytest.approx(7.4)
    assert pair.left.integ < 8.0 and pair.right.integ < 8.0


def test_eq_2_20_same_heading_deviation_gives_the_same_proportional_output():
    kp, l_n = 7.5, 0.200
    for beta in (0.02, 0.1, 0.3):
        outputs, plain = [], []
        for l_i in (0.050, 0.125, 0.200):
            eps = l_i * math.tan(beta)             # ε_n / ε_i = l_n / l_i (2.18)
            outputs.append(LinePID(scheduled_kp(kp, l_n, l_i), 0.0, 0.0, DT, 1.0).step(eps, True))
            plain.append(LinePID(scheduled_kp(kp, l_n, l_i, enabled=False), 0.0, 0.0, DT, 1.0).step(eps, True))
        assert outputs == pytest.approx([kp * l_n * math.tan(beta)] * 3, rel=1e-12)
        assert plain[0] == pytest.approx(plain[2] * 0.050 / 0.200)     # unscheduled: 4× weaker at 50 mm


def test_line_pid_terms():
    pid = LinePID(kp=2.0, ki=10.0, kd=0.5, dt_s=DT, i_limit=1.0, d_filter_s=0.0)
    assert pid.step(0.01, True) == pytest.approx(0.02)                 # first sample: P only
    y = pid.step(0.02, True)
    assert y == pytest.approx(2.0 * 0.02 + 0.5 * 0.01 / DT + 10.0 * 0.5 * DT * 0.03)


def test_line_pid_skips_d_and_i_on_a_substituted_h_and_clamps():
    pid = LinePID(kp=2.0, ki=1000.0, kd=0.5, dt_s=DT, i_limit=0.05, u_limit=0.3)
    pid.step(0.0, True)
    assert pid.step(0.06, False) == pytest.approx(0.12)                # lost: P only, no kick
    for _ in range(1000):
        pid.step(0.01, True)
    assert pid.integ == pytest.approx(0.05)                            # integral clamped
    assert pid.step(0.5, True) == 0.3                                  # output clamped
