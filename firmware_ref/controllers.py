"""The two controllers: wheel-speed PI (2.15) and line-position PID (2.16, 2.20)."""

from __future__ import annotations


def scheduled_kp(kp: float, tuned_offset_m: float, offset_m: float, enabled: bool = True) -> float:
    """Eq. 2.20: the proportional gain scaled by l_n / l_i, so that the same heading
    deviation β (ε = l·tan β, eq. 2.18) gives the same proportional output at any offset."""
    return kp * tuned_offset_m / offset_m if enabled else kp


class PI:
    """Eq. 2.15 in the independent (IND) form, ``y = k_p ε + k_i ∫ε``, the integral by
    the trapezoidal rule; anti-windup by conditional integration: while the output is
    clamped to ±limit, the integrator only takes steps that lead out of saturation."""

    __slots__ = ("kp", "ki_half_dt", "integ", "e_prev")

    def __init__(self, kp: float, ki: float, dt_s: float) -> None:
        self.kp, self.ki_half_dt = kp, 0.5 * ki * dt_s
        self.integ = self.e_prev = 0.0

    def reset(self) -> None:
        self.integ = self.e_prev = 0.0

    def step(self, e: float, limit: float) -> float:
        integ = self.integ
        cand = integ + self.ki_half_dt * (e + self.e_prev)
        self.e_prev = e
        y = self.kp * e + cand
        if y > limit:
            if cand < integ:
                self.integ = cand
            return limit
        if y < -limit:
            if cand > integ:
                self.integ = cand
            return -limit
        self.integ = cand
        return y


class LinePID:
    """Eq. 2.16 with the scheduled k_p of 2.20: ``u = (l_n/l_i) k_p ε + k_d dε/dt + k_i ∫ε``.

    ε = h (m, setpoint 0), u = v_R − v_L (m/s). The derivative is the backward
    difference over one period and the integral the trapezoidal rule; both run only
    while the line is measured (not while ``h`` is a line-lost substitute), and the
    integral term is clamped to ±``i_limit`` (anti-windup) and the output to ±``u_limit``.
    """

    __slots__ = ("kp", "ki_half_dt", "kd_rate", "i_limit", "u_limit", "integ", "e_prev", "have_prev")

    def __init__(self, kp: float, ki: float, kd: float, dt_s: float, i_limit: float,
                 u_limit: float = float("inf")) -> None:
        self.kp, self.ki_half_dt, self.kd_rate, self.i_limit = kp, 0.5 * ki * dt_s, kd / dt_s, i_limit
        self.u_limit = u_limit
        self.reset()

    def reset(self) -> None:
        self.integ = self.e_prev = 0.0
        self.have_prev = False

    def step(self, e: float, measured: bool) -> float:
        y = self.kp * e
        if measured:
            if self.have_prev:
                integ = self.integ + self.ki_half_dt * (e + self.e_prev)
                lim = self.i_limit
                self.integ = integ = lim if integ > lim else (-lim if integ < -lim else integ)
                y += self.kd_rate * (e - self.e_prev) + integ
            else:
                y += self.integ
            self.e_prev = e
        else:
            y += self.integ
        self.have_prev = measured
        lim = self.u_limit
        return lim if y > lim else (-lim if y < -lim else y)
