"""The map of the mapping lap: curvature forms (3.2–3.7) and their storage.

Memory budget (as on the STM32F767, 512 KB SRAM): one map sample is

    t (u32 µs) 4 B + robot x, y, θ, s_r, K_r (5 × f32) 20 B
    + line x, y, s_l, K_l (4 × f32) 16 B + line-found flag (u8) 1 B      = 41 B
    + the fast-lap profile per sample: v and smoothed K_r (2 × f32)        =  8 B

49 B per sample. A sample is stored every ``map_spacing_m`` of robot travel, and
only of travel: a pivot (heading change without travel) folds into the next sample,
so no sample has a curvature from almost no travel. The default 384 KiB budget holds
8 023 samples (the capacity is odd, see ``MapStore.thin``) = 40.1 m at 5 mm. When the
store is full it is thinned: every second sample is merged into its neighbour (the
curvature forms stay exact over the merged interval) and the spacing doubles, so any
course maps — up to 80.2 m at 10 mm, 160 m at 20 mm — with the whole course in the map.
"""

from __future__ import annotations

import math
from array import array

SAMPLE_BYTES = 4 + 5 * 4 + 4 * 4 + 1
PROFILE_BYTES = 2 * 4
BYTES_PER_SAMPLE = SAMPLE_BYTES + PROFILE_BYTES

TWO_PI = 2.0 * math.pi


def map_capacity(budget_bytes: int) -> int:
    """How many map samples (with their profile) fit in ``budget_bytes``: odd, so that a
    full store thins to the first sample and every second one after it, the last included."""
    n = budget_bytes // BYTES_PER_SAMPLE
    return n - 1 if n % 2 == 0 and n else n      # a budget below one sample: no map (0), as lf_map_capacity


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
    """Eq. 3.7: ``K_r = R / T`` (T, R summed over the sample interval, T ≥ the map spacing)."""
    return R / T


class MapStore:
    """Preallocated columns of map samples (``array``: f32/u32/u8 as on the MCU).

    ``thinned`` counts the halvings (``thin``): the map spacing is ``map_spacing_m · 2^thinned``."""

    __slots__ = ("capacity", "n", "t_us", "rx", "ry", "rth", "rs", "rk", "lx", "ly", "ls", "lk", "found", "full",
                 "thinned")
    t_us: array[int]
    rx: array[float]
    ry: array[float]
    rth: array[float]
    rs: array[float]
    rk: array[float]
    lx: array[float]
    ly: array[float]
    ls: array[float]
    lk: array[float]
    found: array[int]

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self.t_us = array("I", bytes(4 * capacity))
        for name in ("rx", "ry", "rth", "rs", "rk", "lx", "ly", "ls", "lk"):
            setattr(self, name, array("f", bytes(4 * capacity)))
        self.found = array("B", bytes(capacity))
        self.clear()

    def clear(self) -> None:
        self.n, self.full, self.thinned = 0, False, 0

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

    def thin(self) -> None:
        """Halve a full store in place: keep sample 0 and every second one after it (the last
        too, the capacity being odd); a kept sample takes over the interval of the dropped one
        before it, its curvatures becoming those of the merged interval (3.5, 3.7:
        ``K = (K_a Δs_a + K_b Δs_b) / (Δs_a + Δs_b)``, the turn over the length)."""
        n, rs, ls = self.n, self.rs, self.ls
        for column in (self.rk, self.lk):
            s = rs if column is self.rk else ls
            for j in range(1, (n + 1) // 2):
                a, b = 2 * j - 1, 2 * j
                ds_a, ds_b = s[a] - s[a - 1], s[b] - s[a]
                length = ds_a + ds_b
                column[j] = (column[a] * ds_a + column[b] * ds_b) / length if length > 0.0 else 0.0
        columns: tuple[array, ...] = (self.t_us, self.rx, self.ry, self.rth, self.rs, self.lx, self.ly, self.ls,
                                      self.found)
        for column in columns:
            column[:(n + 1) // 2] = column[0:n:2]
        self.n = (n + 1) // 2
        self.thinned += 1
