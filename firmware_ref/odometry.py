"""Dead reckoning (3.6–3.8) and the mapped line point (3.9).

The pose is in the firmware's own frame: origin and heading 0 at the pose the
robot had when the lap started (the runner maps it to the world with the start pose).
"""

from __future__ import annotations

import math


def line_point(x: float, y: float, cos_t: float, sin_t: float, offset_m: float, h_m: float) -> tuple[float, float]:
    """Eq. 3.9: ``x_l = x_r + l cos θ − h sin θ``, ``y_l = y_r + l sin θ + h cos θ``
    (cos θ and sin θ passed in: the odometry has just computed them)."""
    return x + offset_m * cos_t - h_m * sin_t, y + offset_m * sin_t + h_m * cos_t


class Odometry:
    """Pose from wheel increments: 3.6 then 3.8 (thesis order: the new heading is used
    for the translation), or the midpoint rule ``θ_{i−1} + R_i/2`` as an option.
    With a gyro, ``R`` (the heading increment) can come from the gyro instead of 3.6."""

    __slots__ = ("wheel_base", "midpoint", "x", "y", "theta", "s", "T", "R", "cos_t", "sin_t")

    def __init__(self, wheel_base_m: float, midpoint: bool = False) -> None:
        self.wheel_base, self.midpoint = wheel_base_m, midpoint
        self.reset()

    def reset(self) -> None:
        self.x = self.y = self.theta = self.s = self.T = self.R = self.sin_t = 0.0
        self.cos_t = 1.0

    def update(self, ds_left: float, ds_right: float, dtheta: float | None = None) -> None:
        """One step from the wheel travel increments (m); ``dtheta`` (rad) overrides R."""
        T = 0.5 * (ds_right + ds_left)                                       # 3.6
        R = (ds_right - ds_left) / self.wheel_base if dtheta is None else dtheta
        th_prev = self.theta
        th = th_prev + R                                                     # 3.8
        if self.midpoint:
            mid = th_prev + 0.5 * R
            self.x += T * math.cos(mid)
            self.y += T * math.sin(mid)
            self.cos_t, self.sin_t = math.cos(th), math.sin(th)
        else:
            self.cos_t = c = math.cos(th)
            self.sin_t = s = math.sin(th)
            self.x += T * c
            self.y += T * s
        self.theta, self.T, self.R = th, T, R
        self.s += T                                                          # s_r of 3.7
