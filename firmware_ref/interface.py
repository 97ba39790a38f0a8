"""The firmware contract: what the rig calls and what it may read back.

A firmware sees only ``SensorFrame``s and answers ``ActuatorFrame``s; it never sees
ground truth. A user's own Python firmware implements ``Firmware``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from device_models.frames import ActuatorFrame, SensorFrame

if TYPE_CHECKING:
    from firmware_ref.config import FirmwareConfig

MODES = ("idle", "calibrate", "mapping", "fast")


class Telemetry:
    """Refreshed by every ``step``. SI units; pose and map in the firmware's frame
    (origin = robot pose at the start of the lap, heading 0 along its x axis)."""

    __slots__ = (
        "mode",                 # "idle" | "calibrate" | "mapping" | "fast"
        "t_s",                  # time since the current mode started (s, from frame.t_us)
        "h_m",                  # line position (2.4), + = line to the left
        "line_found",           # some sensor sees the line
        "crossing",             # too many sensors see line (crossing / all line): h held
        "x_m", "y_m", "theta_rad",          # pose estimate (3.8)
        "s_m",                  # travelled distance s_r (3.7)
        "line_x_m", "line_y_m",             # mapped line point (3.9); held while the line is lost
        "v_base_mps",           # base speed: mapping speed or profile speed, ramped by 4.2
        "u_line_mps",           # line PID output u = v_R − v_L (2.16/2.20)
        "v_target_left_mps", "v_target_right_mps",
        "v_est_left_mps", "v_est_right_mps",  # wheel speeds of 2.14
        "vbat_v",               # measured battery voltage
        "stop_reason",          # "" while driving; "line_lost", "map_end", "no_map"
    )

    def __init__(self) -> None:
        self.mode, self.stop_reason = "idle", ""
        self.line_found = self.crossing = False
        self.t_s = self.h_m = self.x_m = self.y_m = self.theta_rad = self.s_m = 0.0
        self.line_x_m = self.line_y_m = self.v_base_mps = self.u_line_mps = 0.0
        self.v_target_left_mps = self.v_target_right_mps = 0.0
        self.v_est_left_mps = self.v_est_right_mps = self.vbat_v = 0.0


def _empty() -> np.ndarray:
    return np.zeros(0)


@dataclass
class MapDump:
    """The map of the last mapping lap, one row per map sample, SI units, firmware frame.

    ``profile_*`` are filled once a fast lap has been planned from this map (empty before).
    """

    t_s: np.ndarray = field(default_factory=_empty)            # sample time since the lap start (s)
    line_x: np.ndarray = field(default_factory=_empty)         # line points (3.9), m
    line_y: np.ndarray = field(default_factory=_empty)
    line_s: np.ndarray = field(default_factory=_empty)         # line arc length s_l (3.5), m
    line_k: np.ndarray = field(default_factory=_empty)         # line curvature K_l (3.5), 1/m
    line_found: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))  # line point measured (not held)
    robot_x: np.ndarray = field(default_factory=_empty)        # robot path (3.8), m
    robot_y: np.ndarray = field(default_factory=_empty)
    robot_theta: np.ndarray = field(default_factory=_empty)    # rad
    robot_s: np.ndarray = field(default_factory=_empty)        # s_r (3.7), m
    robot_k: np.ndarray = field(default_factory=_empty)        # K_r (3.7), 1/m
    profile_s: np.ndarray = field(default_factory=_empty)      # s_r of the profile samples, m
    profile_k: np.ndarray = field(default_factory=_empty)      # smoothed K_r, 1/m
    profile_v: np.ndarray = field(default_factory=_empty)      # planned speed, m/s
    v_corner_mps: float = float("nan")                         # eq. 4.1
    offset_m: float = float("nan")                             # the l the map was made with
    truncated: bool = False                                    # the memory budget ran out

    def __len__(self) -> int:
        return len(self.robot_s)


class Firmware(ABC):
    """One control loop behind ``step``: reset, pick a mode, step once per tick."""

    name: str
    version: str
    build_id: str
    telemetry: Telemetry

    @abstractmethod
    def reset(self, config: FirmwareConfig) -> None:
        """Start over with ``config`` (a ``FirmwareConfig``): mode idle, no map, uncalibrated."""

    @abstractmethod
    def set_mode(self, mode: str) -> None:
        """One of ``MODES``; takes effect at the next ``step``."""

    @abstractmethod
    def step(self, frame: SensorFrame) -> ActuatorFrame:
        """One control tick: the frame in, the command out (may be the same object each tick)."""

    @abstractmethod
    def export_map(self) -> MapDump:
        """The map of the last mapping lap (and the fast-lap profile, once planned)."""
