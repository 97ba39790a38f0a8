"""The reference firmware with line_kp nudged by a relative 1e-9, for the sensitivity test (``--target python:``)."""

from dataclasses import replace

from firmware_ref.firmware_fused import FusedFirmware

NUDGE = 1e-9


class NudgedFirmware(FusedFirmware):
    name = "nudged_fw"

    def reset(self, config) -> None:
        super().reset(replace(config, line_kp=config.line_kp * (1.0 + NUDGE)))
