"""The ``Target`` contract: a firmware the runner steps in lockstep."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from device_models.frames import ActuatorFrame, SensorFrame
from hil.errors import HilError

if TYPE_CHECKING:  # types only: the contract's records, not a dependency of every target
    from firmware_ref.config import FirmwareConfig
    from firmware_ref.interface import MapDump, Telemetry
    from hil.link.client import LinkEvent


@dataclass(frozen=True)
class FirmwareIdentity:
    name: str
    version: str
    build_id: str


class Target(ABC):
    """One firmware behind a transport. The rig owns time: one ``step`` per tick."""

    name: str = "target"

    @abstractmethod
    def open(self, config: FirmwareConfig) -> FirmwareIdentity:
        """Reset the firmware with ``config`` (a ``FirmwareConfig``) and identify it."""

    @abstractmethod
    def set_mode(self, mode: str) -> None:
        """Switch the firmware mode: idle, calibrate, mapping, fast."""

    @abstractmethod
    def step(self, frame: SensorFrame) -> ActuatorFrame:
        """Deliver one sensor frame (the control tick) and return the command."""

    @property
    @abstractmethod
    def telemetry(self) -> Telemetry:
        """The telemetry record of the last step."""

    @abstractmethod
    def export_map(self) -> MapDump:
        """The map the firmware built (a ``MapDump``)."""

    def link_events(self) -> list[LinkEvent]:
        """Faults the transport saw and recovered from (``hil.link.client.LinkEvent``); none in-process."""
        return []

    def link_summary(self) -> dict[str, Any]:
        """A wire link's counters (and real-time statistics); empty in-process."""
        return {}

    def close(self) -> None:  # noqa: B027 - optional hook: in-process targets hold nothing to release
        """Release the transport."""


class TargetError(HilError):
    """The target failed mid-run (no reply, board reset, port lost): the run stops and fails."""
