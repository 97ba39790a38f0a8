"""Wheel speed from the encoder: the least-squares slope of eqs. 2.5–2.14.

The window holds the last ``m`` unwrapped encoder counts, sampled every ``τ``.
With the simplified sums (2.9–2.13) the denominator is a constant,
``m⟨x,x⟩ − ⟨1,x⟩² = τ² m² (m² − 1) / 12``, and the two data sums
``S0 = Σ y_i`` (= ⟨1,y⟩, 2.12) and ``S1 = Σ (i−1) y_i`` (= ⟨x,y⟩/τ, 2.13) are kept
as running integer sums, so each new sample costs O(1) and never drifts:

    S1' = S1 − (S0 − y_oldest) + (m − 1) y_new,    S0' = S0 − y_oldest + y_new.
"""

from __future__ import annotations

ENCODER_HALF = 1 << 15
ENCODER_MASK = (1 << 16) - 1


class WheelSpeed:
    """Running least-squares slope (2.14) of the unwrapped counts, scaled to m/s."""

    __slots__ = ("m", "buf", "head", "s0", "s1", "a", "b", "prev_raw", "count", "v")

    def __init__(self, m: int, tau_s: float, metres_per_count: float) -> None:
        self.m = m
        xx = tau_s * tau_s * sum(i * i for i in range(1, m))    # ⟨x,x⟩, 2.9
        x1 = tau_s * (m * m - m) / 2.0                           # ⟨1,x⟩, 2.10
        den = m * xx - x1 * x1                                   # ⟨1,1⟩ = m, 2.11
        # ω = (m⟨x,y⟩ − ⟨1,x⟩⟨1,y⟩) / den = a·S1 − b·S0  (2.14), then counts → metres
        self.a = m * tau_s / den * metres_per_count
        self.b = x1 / den * metres_per_count
        self.buf = [0] * m
        self.rebase(0)

    def rebase(self, raw: int) -> None:
        """Start over at rest at encoder reading ``raw``: the window is filled with it."""
        self.prev_raw, self.count = raw, 0
        self.buf = [0] * self.m
        self.head, self.s0, self.s1, self.v = 0, 0, 0, 0.0

    def push(self, raw: int) -> int:
        """Take one 16-bit encoder reading; refresh ``v`` (m/s); return the signed count increment.

        The increment is unwrapped into −32768..32767 counts per tick (±57 m/s here)."""
        d = (raw - self.prev_raw) & ENCODER_MASK
        if d >= ENCODER_HALF:
            d -= 1 << 16
        self.prev_raw = raw
        y = self.count + d
        self.count = y
        buf, head = self.buf, self.head
        y_old = buf[head]
        buf[head] = y
        self.head = head + 1 if head + 1 < self.m else 0
        s0 = self.s0
        self.s1 = s1 = self.s1 - (s0 - y_old) + (self.m - 1) * y
        self.s0 = s0 = s0 - y_old + y
        self.v = self.a * s1 - self.b * s0
        return d
