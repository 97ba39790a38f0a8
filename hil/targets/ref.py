"""``--target ref``: the reference firmware, in-process."""

from __future__ import annotations

from firmware_ref.firmware_fused import FusedFirmware
from hil.errors import HilError
from hil.targets.base import FirmwareIdentity, Target


class RefTarget(Target):
    name = "ref"

    def __init__(self, options: str = "") -> None:
        if options:
            raise HilError(f"--target ref takes no options, got 'ref:{options}'")
        self._fw = FusedFirmware()

    def open(self, config) -> FirmwareIdentity:
        self._fw.reset(config)
        return FirmwareIdentity(self._fw.name, self._fw.version, self._fw.build_id)

    def set_mode(self, mode: str) -> None:
        self._fw.set_mode(mode)

    def step(self, frame):
        return self._fw.step(frame)

    @property
    def telemetry(self):
        return self._fw.telemetry

    def export_map(self):
        return self._fw.export_map()
