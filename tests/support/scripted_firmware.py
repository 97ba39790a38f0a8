"""Scripted firmwares for ``--target python:``: the reference firmware with one scripted manoeuvre.

At ``AT_M`` of its own odometry in the mapping lap (or ``AFTER_CROSSING_M`` after its
sensors first saw a crossing) the robot brakes to a stop, pivots on
the spot by ``TURN_RAD`` (its own heading estimate, from the encoders), then starts a new
mapping lap from there and follows whatever line is under the bar. It sees only what the MCU
sees; the rig's judge must say what it did.
"""

from __future__ import annotations

import math

from device_models.frames import ActuatorFrame
from firmware_ref.firmware_fused import FusedFirmware
from firmware_ref.interface import Telemetry

PIVOT_DUTY = 2500  # of ±10000: a slow pivot
BRAKE_DUTY = 6000  # backwards, to stop within a few centimetres
AT_REST_MPS = 0.01


class PivotingFirmware:
    name = "pivoting-ref"
    version = "1.0"
    AT_M = 1.0
    AFTER_CROSSING_M: float | None = None
    TURN_RAD = math.pi

    def reset(self, config) -> None:
        self._fw = FusedFirmware()
        self._fw.reset(config)
        self.build_id = f"{type(self).__name__}+{self._fw.build_id}"
        self._mode, self._pivoting, self._done, self._stopped = "idle", False, False, False
        self._at = None if self.AFTER_CROSSING_M is not None else self.AT_M
        self._cmd, self._quiet = ActuatorFrame(), Telemetry()

    def set_mode(self, mode: str) -> None:
        self._mode, self._pivoting = mode, False
        self._fw.set_mode(mode)

    @property
    def telemetry(self) -> Telemetry:
        return self._quiet if self._pivoting else self._fw.telemetry  # the pivot is not a stop

    def step(self, frame) -> ActuatorFrame:
        cmd = self._fw.step(frame)  # its odometry runs on through the pivot
        tel = self._fw.telemetry
        if self._at is None and tel.crossing:
            self._at = tel.s_m + self.AFTER_CROSSING_M
        if self._mode == "mapping" and not self._done and self._at is not None and tel.s_m >= self._at:
            self._pivoting, self._done, self._stopped = True, True, False
        if not self._pivoting:
            return cmd
        if not self._stopped:  # brake to rest first
            v = (tel.v_est_left_mps + tel.v_est_right_mps) / 2.0
            self._stopped = v < AT_REST_MPS
            self._theta0 = tel.theta_rad
            duty = 0 if self._stopped else -BRAKE_DUTY
            self._cmd.duty_left, self._cmd.duty_right, self._cmd.brake = duty, duty, self._stopped
            return self._cmd
        if abs(tel.theta_rad - self._theta0) >= abs(self.TURN_RAD):
            self._pivoting = False
            self._fw.set_mode("mapping")  # a new lap from here, on the line under the bar
            return cmd
        duty = int(math.copysign(PIVOT_DUTY, self.TURN_RAD))
        self._cmd.duty_left, self._cmd.duty_right, self._cmd.brake = -duty, duty, False
        return self._cmd

    def export_map(self):
        return self._fw.export_map()


class ReversesOnStraight(PivotingFirmware):
    """Half a turn on a straight: the bar leaves the line, finds it again facing the start."""


class TakesTheOtherBranch(PivotingFirmware):
    """A quarter turn right with the wheel axis on the first crossing: onto the other branch."""

    AFTER_CROSSING_M = 0.07  # the bar on the crossing, the axis l = 100 mm behind it, less the braking
    TURN_RAD = -math.pi / 2
