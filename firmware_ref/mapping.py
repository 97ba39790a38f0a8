"""The map of the mapping lap: curvature forms (3.2–3.7) and their storage.

Memory budget (as on the STM32F767, 512 KB SRAM): one map sample is

    t (u32 µs) 4 B + robot x, y, θ, s_r, K_r (5 × f32) 20 B
    + line x, y, s_l, K_l (4 × f32) 16 B + line-found flag (u8) 1 B      = 41 B
    + the fast-lap profile per sample: v and smoothed K_r (2 × f32)        =  8 B

49 B per sample. A sample is stored every ``map_spacing_m`` of robot travel (or
every ``map_angle_step_rad`` of turn), so the default 384 KiB budget holds
393 216 // 49 = 8 024 samples = 40.1 m at 5 mm spacing. (The thesis's minimal
curvature-only form — s and K of line and path, 16 B — would hold 122 m.)
"""

from __future__ import annotations

import math
from array import array

SAMPLE_BYTES = 4 + 5 * 4 + 4 * 4 + 1
PROFILE_BYTES = 2 * 4
BYTES_PER_SAMPLE = SAMPLE_BYTES + PROFILE_BYTES

TWO_PI = 2.0 * math.pi


def map_capacity(budget_bytes: int) -> int:
    """How many map samples (with their profile) fit in ``budget_bytes``."""
    return budget_bytes // BYTES_PER_SAMPLE


class LineCurvature:
    """Curvature form of the line map from successive points: eqs. 3.2–3.5.

    ``α = atan2(Δy, Δx)`` (3.3, the quadrant-correct arctan) and Δα is wrapped into
    (−π, π]. A point that coincides with the previous one (the line point is held
    while the line is lost) adds nothing: K = 0, s unchanged.
    """

    __slots__ = ("x", "y", "alpha", "s", "k")

    def __init__(self) -> None:
        self.reset(0.0, 0.0, 0.0)

    def reset(self, x0: float, y0: float, alpha0: float) -> None:
        """Start at the first point, with ``alpha0`` as the direction before it."""
        self.x, self.y, self.alpha, self.s, self.k = x0, y0, alpha0, 0.0, 0.0

    def add(self, x: float, y: float) -> float:
        dx, dy = x - self.x, y - self.y                 # 3.2
        ds = math.hypot(dx, dy)                          # 3.4
        if ds < 1e-9:
            self.k = 0.0
            return 0.0
        a = math.atan2(dy, dx)                           # 3.3
        da = (a - self.alpha) % TWO_PI                   # 3.4, wrapped into (−π, π]
        if da > math.pi:
            da -= TWO_PI
        self.k = k = da / ds                             # 3.5
        self.s += ds
        self.x, self.y, self.alpha = x, y, a
        return k


def path_curvature(T: float, R: float) -> float:
    """Eq. 3.7: ``K_r = R / T`` (T, R summed over the sample interval; T ≥ 1 µm)."""
    return R / (T if abs(T) >= 1e-6 else math.copysign(1e-6, T))


class MapStore:
    """Preallocated columns of map samples (``array``: f32/u32/u8 as on the MCU)."""

    __slots__ = ("capacity", "n", "t_us", "rx", "ry", "rth", "rs", "rk", "lx", "ly", "ls", "lk", "found", "full")

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self.t_us = array("I", bytes(4 * capacity))
        for name in ("rx", "ry", "rth", "rs", "rk", "lx", "ly", "ls", "lk"):
            setattr(self, name, array("f", bytes(4 * capacity)))
        self.found = array("B", bytes(capacity))
        self.clear()

    def clear(self) -> None:
        self.n, self.full = 0, False

    def append(self, t_us: int, rx: float, ry: float, rth: float, rs: float, rk: float,
               lx: float, ly: float, ls: float, lk: float, found: bool) -> None:
        i = self.n
        if i >= self.capacity:
            self.full = True
            return
        self.t_us[i] = t_us
        self.rx[i], self.ry[i], self.rth[i], self.rs[i], self.rk[i] = rx, ry, rth, rs, rk
        self.lx[i], self.ly[i], self.ls[i], self.lk[i] = lx, ly, ls, lk
        self.found[i] = found
        self.n = i + 1
