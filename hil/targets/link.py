"""Targets on a wire: the firmware runs on a board the rig reaches over a ``BoardLink``.

Options follow the port after ``?``, e.g. ``serial:/dev/ttyACM0?baud=921600&mode=realtime``:

``mode``        ``lockstep`` (default: the frame is the board's tick, deterministic) or ``realtime``
``timeout_ms``  wait for each reply (default 100), then resend; ``retries`` resends (default 3)
``telemetry``   ``on`` (default) or ``off``: the board sends TELEMETRY with each ACTUATOR
"""

from __future__ import annotations

import logging
import math
import os
from urllib.parse import parse_qsl

from firmware_ref.interface import MapDump
from hil.errors import HilError
from hil.link import budget
from hil.link import messages as m
from hil.link.client import BoardLink
from hil.link.transport import Transport
from hil.targets.base import FirmwareIdentity, Target, TargetError

LINK_OPTIONS = ("mode", "timeout_ms", "retries", "telemetry")
log = logging.getLogger(__name__)


def split_options(spec: str, kind: str, known: tuple[str, ...]) -> tuple[str, dict[str, str]]:
    """``ADDRESS?k=v&…`` → address and options; unknown or repeated options are errors."""
    address, _, query = spec.rpartition("?") if "?" in spec else (spec, "", "")
    pairs = parse_qsl(query, keep_blank_values=True, strict_parsing=False) if query else []
    options: dict[str, str] = {}
    for key, value in pairs:
        if key not in known:
            raise HilError(f"--target {kind}:{spec}: unknown option '{key}' (known: {', '.join(known)})")
        if key in options:
            raise HilError(f"--target {kind}:{spec}: option '{key}' given twice")
        options[key] = value
    if not address:
        raise HilError(f"--target {kind}:{spec}: no port given")
    return address, options


def option_number(options: dict, key: str, default: float, spec: str, kind=float, low: float = 0.0,
            high: float = math.inf, low_included: bool = True) -> float:
    """An option's number, within ``[low, high]`` (or ``(low, high]``)."""
    try:
        value = kind(options.get(key, default))
    except (ValueError, OverflowError):
        raise HilError(f"--target {spec}: option {key}={options[key]!r} is not a number") from None
    if not (low <= value if low_included else low < value) or not value <= high:
        bounds = f"{'[' if low_included else '('}{low:g}, {high:g}]"
        raise HilError(f"--target {spec}: option {key}={options.get(key, default)} is outside {bounds}")
    return value


def option_switch(options: dict, key: str, default: bool, spec: str) -> bool:
    value = options.get(key, "on" if default else "off").lower()
    if value not in ("on", "off", "1", "0", "true", "false"):
        raise HilError(f"--target {spec}: option {key}={value!r} must be on or off")
    return value in ("on", "1", "true")


class LinkTarget(Target):
    """The ``Target`` contract over a ``BoardLink``; subclasses build the transport."""

    def __init__(self, spec: str, options: dict[str, str]) -> None:
        self.spec = spec
        mode = options.get("mode", "lockstep")
        if mode not in ("lockstep", "realtime"):
            raise HilError(f"--target {spec}: option mode={mode!r} must be lockstep or realtime")
        self.realtime = mode == "realtime"
        self.telemetry_on = option_switch(options, "telemetry", True, spec)
        self._timeout_s = option_number(options, "timeout_ms", 100.0, spec, low=0.0, high=60000.0,
                                        low_included=False) / 1e3
        self._retries = int(option_number(options, "retries", 3, spec, int, high=100))
        self.link: BoardLink | None = None
        self._rate_hz = 0.0

    def open_transport(self) -> Transport:
        """The rig's end of the link (``SerialTransport``, ``CanTransport``, …)."""
        raise NotImplementedError

    def open_board_transport(self) -> Transport:
        """The board's end, for ``hil emulate``: the same port, unless the kind says otherwise (CAN)."""
        return self.open_transport()

    def max_rate_hz(self, cycle: budget.CycleBytes) -> tuple[float, str] | None:
        """Highest control rate the link carries and the link's description; ``None``: not limited."""
        return None

    def open(self, config) -> FirmwareIdentity:
        self.link = BoardLink(self.open_transport(), self._timeout_s, self._retries)
        self._rate_hz = config.control_rate_hz
        self._check_budget(config, self.link.hello().sensor_omit)
        values = m.config_values(config)
        values[m.LINK_PREFIX + "telemetry"] = float(self.telemetry_on)
        hello = self.link.configure(values)
        if hello.sensor_count != config.sensor_count:
            raise HilError(f"--target {self.spec}: the board reads {hello.sensor_count} sensors, "
                           f"the scenario has {config.sensor_count}")
        return FirmwareIdentity(hello.name, hello.version, hello.build_id)

    def _check_budget(self, config, sensor_omit: int) -> None:
        cycle = budget.cycle_bytes(config.sensor_count, self.telemetry_on, sensor_omit)
        limit = self.max_rate_hz(cycle)
        if limit is None:
            return
        max_rate, link_text = limit
        text = budget.check(config.control_rate_hz, max_rate, link_text,
                            f"{cycle.down} B down + {cycle.up} B up" + (" (full duplex)" if self.realtime else ""))
        if text and text.startswith("warning: "):
            log.warning("%s", text.removeprefix("warning: "))
        elif text:
            raise HilError(text)

    def _opened(self) -> BoardLink:
        if self.link is None:
            raise TargetError(f"--target {self.spec}: the target is not open")
        return self.link

    def set_mode(self, mode: str) -> None:
        link = self._opened()
        if self.realtime and link.realtime is not None:
            link.finish_realtime()
        link.set_mode(mode)
        if self.realtime and mode != "idle":
            link.start_realtime(self._rate_hz)

    def step(self, frame):
        return self.link.step_realtime(frame) if self.realtime else self.link.step(frame)

    @property
    def telemetry(self):
        return self.link.telemetry

    def export_map(self) -> MapDump:
        return self._opened().download_map()

    def link_events(self) -> list:
        return list(self.link.events) if self.link else []

    def link_summary(self) -> dict:
        if not self.link:
            return {}
        summary = {"port": self.link.name, "frames": self.link.frames, "faults": self.link.event_count,
                   "handshake_resends": self.link.handshake_resends, "logs": self.link.logs[-20:]}
        if self.link.realtime is not None:
            summary["realtime"] = self.link.realtime.summary()
        return summary

    def close(self) -> None:
        if self.link:
            self.link.close()


def is_pseudo_terminal(port: str) -> bool:
    """A pty (or a pyserial URL) ignores the baud rate."""
    return "://" in port or os.path.realpath(port).startswith("/dev/pts/")
