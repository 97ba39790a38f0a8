"""User firmware for the ``--target python:`` tests: two versions built on the reference firmware."""

from dataclasses import replace

from firmware_ref.firmware_fused import FusedFirmware


class UserFirmware(FusedFirmware):
    """Version 1.0: the reference algorithms under the user's own identity."""

    name = "user_fw"
    version = "1.0.0"


class UserFirmwareUnscheduled(UserFirmware):
    """Version 1.1: drops offset scheduling (eq. 2.20) — a regression at short offsets."""

    version = "1.1.0"

    def reset(self, config) -> None:
        super().reset(replace(config, offset_scheduling=False))
