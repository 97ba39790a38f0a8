"""Motor-shaft incremental encoder read by a 16-bit timer in encoder mode.

The AM4096 (12 bit per motor turn, 4096 quadrature edges) sits on the motor shaft,
so one wheel turn is ``counts_per_rev`` = 4096 × 10 = 40 960 counts and the counts
follow the *motor* angle: gear backlash shows in them. The counter is the floor of
the continuous count position minus the counts lost so far, modulo 2**16.

Count-rate limit (aliasing). The quadrature state (A, B) is sampled at
``max_rate_hz`` (the AM4096's interpolator update, or the timer's input filter).
A decoder sees only the state change between samples, modulo 4: one step counts
±1, a jump of two is an illegal transition and counts nothing, a jump of three is
read as one step backwards. With a true advance of ``Δ`` counts per sample the mean
count per sample is the triangle wave of period 4:
``g(Δ) = Δ`` for ``|Δ| ≤ 1``, ``2 − Δ`` for ``1 ≤ Δ ≤ 3``, ... So the measured
speed equals the true one up to the limit, then collapses linearly to zero at twice
the limit and goes negative beyond (the thesis's speed cap). Per control step the
true increment ``D`` is spread over ``N = max_rate·dt`` samples and the counter
registers ``N·g(D/N)``; the difference is lost for good.
"""

from __future__ import annotations

import math

ENCODER_MASK = 0xFFFF


def aliased_increment(true_counts: float, samples: float) -> float:
    """Mean counts a sampled quadrature decoder registers for ``true_counts`` over ``samples`` samples."""
    x = true_counts / samples
    y = x - 4.0 * math.floor(x / 4.0 + 0.5)  # wrap into [−2, 2)
    if y > 1.0:
        y = 2.0 - y
    elif y < -1.0:
        y = -2.0 - y
    return samples * y


class Encoder:
    """One encoder channel: ``update(motor_angle)`` once per control period, read ``value``."""

    __slots__ = ("_counts_per_rad", "_samples", "_last", "lost", "value")

    def __init__(self, counts_per_rev: int, max_rate_hz: float | None, dt: float) -> None:
        self._counts_per_rad = counts_per_rev / (2.0 * math.pi)
        self._samples = max_rate_hz * dt if max_rate_hz else math.inf  # decoder samples per step
        self._last = 0.0
        self.lost = 0     # counts lost to aliasing since start (signed)
        self.value = 0    # u16 counter as the MCU reads it

    @property
    def counts_per_rad(self) -> float:
        return self._counts_per_rad

    @property
    def samples_per_step(self) -> float:
        """Decoder samples per control period (``inf``: no count-rate limit)."""
        return self._samples

    def update(self, motor_angle_rad: float) -> int:
        """New counter value for the motor angle (rad, referred to the wheel) at the end of a period."""
        pos = motor_angle_rad * self._counts_per_rad
        d = pos - self._last
        self._last = pos
        n = self._samples
        if d > n or d < -n:
            self.lost += round(d - aliased_increment(d, n))
        self.value = (math.floor(pos) - self.lost) & ENCODER_MASK
        return self.value
