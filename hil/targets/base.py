"""The ``Target`` contract: a firmware the runner steps in lockstep."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

from device_models.frames import ActuatorFrame, SensorFrame


@dataclass(frozen=True)
class FirmwareIdentity:
    name: str
    version: str
    build_id: str


class Target(ABC):
    """One firmware behind a transport. The rig owns time: one ``step`` per tick."""

    name: str = "target"

    @abstractmethod
    def open(self, config) -> FirmwareIdentity:
        """Reset the firmware with ``config`` (a ``FirmwareConfig``) and identify it."""

    @abstractmethod
    def set_mode(self, mode: str) -> None:
        """Switch the firmware mode: idle, calibrate, mapping, fast."""

    @abstractmethod
    def step(self, frame: SensorFrame) -> ActuatorFrame:
        """Deliver one sensor frame (the control tick) and return the command."""

    @property
    @abstractmethod
    def telemetry(self):
        """The telemetry record of the last step."""

    @abstractmethod
    def export_map(self):
        """The map the firmware built (a ``MapDump``)."""

    def close(self) -> None:
        """Release the transport."""
