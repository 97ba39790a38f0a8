"""``--target can:INTERFACE:CHANNEL[?fd=on&bitrate=B&tx=ID&rx=ID&…]``: a board over CAN, with python-can.

The packet stream is cut into CAN frames (8 B, or 64 B with ``fd=on``) on identifier
``tx`` (rig → board, default 0x610) and read back from ``rx`` (default 0x611).
``bitrate`` is passed to the bus and sets the link budget (not checked without it).
"""

from __future__ import annotations

from hil.errors import HilError
from hil.link import budget
from hil.link.transport import CanTransport
from hil.targets.link import LINK_OPTIONS, LinkTarget, option_number, option_switch, split_options

CAN_REQUEST_ID, CAN_REPLY_ID = 0x610, 0x611


def parse_can_id(text: str, what: str) -> int:
    try:
        value = int(text, 0)
    except ValueError:
        raise HilError(f"{what}: CAN identifier {text!r} is not a number (e.g. 0x610)") from None
    if not 0 <= value <= 0x7FF:
        raise HilError(f"{what}: CAN identifier {text} is outside 0…0x7FF (11-bit)")
    return value


class CanTarget(LinkTarget):
    name = "can"

    def __init__(self, spec: str) -> None:
        address, options = split_options(spec, "can", LINK_OPTIONS + ("fd", "bitrate", "tx", "rx"))
        super().__init__(f"can:{spec}", options)
        self.interface, _, self.channel = address.partition(":")
        if not self.interface or not self.channel:
            raise HilError(f"--target can:{spec}: expected can:INTERFACE:CHANNEL, e.g. can:virtual:rig")
        self.fd = option_switch(options, "fd", False, self.spec)
        self.bitrate = int(option_number(options, "bitrate", 0, self.spec, int, high=20_000_000)) or None
        self.tx_id = parse_can_id(options.get("tx", hex(CAN_REQUEST_ID)), self.spec)
        self.rx_id = parse_can_id(options.get("rx", hex(CAN_REPLY_ID)), self.spec)

    def open_transport(self) -> CanTransport:
        return CanTransport(self.interface, self.channel, self.tx_id, self.rx_id, self.fd, self.bitrate)

    def open_board_transport(self) -> CanTransport:
        return CanTransport(self.interface, self.channel, self.rx_id, self.tx_id, self.fd, self.bitrate)

    def max_rate_hz(self, cycle):
        if not self.bitrate:
            return None
        kind = "CAN FD" if self.fd else "CAN"
        return (budget.can_max_rate_hz(self.bitrate, cycle, self.fd),
                f"{self.spec} ({kind} at {self.bitrate} bit/s)")
