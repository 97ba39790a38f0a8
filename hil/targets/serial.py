"""``--target serial:PORT[?baud=B&pace=on&…]``: a board over a UART, with pyserial.

``baud`` (default 115200) sets the port and the link budget; a pty ignores it, so
a pty is only budget-checked when ``baud`` is given, and ``pace=on`` makes the rig
hold each write for the bytes' time on a real line of that speed.
"""

from __future__ import annotations

from hil.link import budget
from hil.link.transport import SerialTransport
from hil.targets.link import LINK_OPTIONS, LinkTarget, is_pseudo_terminal, option_number, option_switch, split_options


class SerialTarget(LinkTarget):
    name = "serial"

    def __init__(self, spec: str) -> None:
        port, options = split_options(spec, "serial", LINK_OPTIONS + ("baud", "pace"))
        super().__init__(f"serial:{spec}", options)
        self.port = port
        self.baud = int(option_number(options, "baud", 115200, self.spec, int, low=50, high=100_000_000))
        self._baud_given = "baud" in options
        self._pace = option_switch(options, "pace", False, self.spec)

    def open_transport(self) -> SerialTransport:
        return SerialTransport(self.port, self.baud, self._pace)

    def max_rate_hz(self, cycle):
        if is_pseudo_terminal(self.port) and not self._baud_given:
            return None
        return budget.uart_max_rate_hz(self.baud, cycle, self.realtime), f"serial:{self.port} at {self.baud} baud"
