"""``--target labgrid:PLACE[?coordinator=HOST:PORT&reset=on|off&…]``: a board in a labgrid lab
(``pip install 'lf-hil[lab]'``; docs/protocol.md, "In a labgrid lab").

The rig acquires the place through labgrid's client API (``labgrid.remote.client``) at the
coordinator (``coordinator``, default ``$LG_COORDINATOR`` or labgrid's 127.0.0.1:20408), talks to
the board over the place's ``NetworkSerialPort`` (ser2net on the exporter, RFC 2217), power-cycles
it first when the place has a ``NetworkPowerPort`` (``reset=off`` skips that; ``reset_delay_s``,
default 0.5, is the time it stays off), and releases the place when the run ends — passed,
failed, or Ctrl-C. ``baud`` sets the link budget's line speed (unchecked without it, as for a
pty); the link options of every wire target apply (``timeout_ms`` here 500 by default,
``retries``, ``telemetry``, ``mode``; hil/targets/link.py).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import logging
import os
import time
from urllib.parse import parse_qsl

from hil.errors import HilError
from hil.link import budget
from hil.link.transport import SerialTransport
from hil.targets.link import LINK_OPTIONS, LinkTarget, option_number, option_switch

OPTIONS = LINK_OPTIONS + ("coordinator", "reset", "reset_delay_s", "baud")
DEFAULT_COORDINATOR = "127.0.0.1:20408"
DEFAULT_TIMEOUT_MS = 500            # a network hop and ser2net between the rig and the UART
CONNECT_TIMEOUT_S = 10.0            # the exporter starts ser2net on acquire: its port opens a moment later




class LabgridPlace:
    """One place, acquired: its serial port's URL, its power switch (if any), and ``release``."""

    def __init__(self, name: str, coordinator: str, spec: str) -> None:
        from hil.extras import require

        require("labgrid.remote.client", "lab", f"--target {spec}")
        from labgrid import Target as LabgridTarget
        from labgrid.factory import target_factory
        from labgrid.remote.client import Error as LabgridError
        from labgrid.remote.client import start_session

        self.name, self.spec, self._error = name, spec, LabgridError
        quiet = logging.NullHandler()   # labgrid logs the failure to the root logger too: say it once, here
        logging.getLogger().addHandler(quiet)
        try:
            self.session = start_session(coordinator)
        except Exception as err:  # grpc and OS errors of a coordinator that is not there
            raise HilError(f"--target {spec}: no labgrid coordinator at {coordinator}: "
                           f"{_first_line(err).removeprefix('Error: ')}") from None
        finally:
            logging.getLogger().removeHandler(quiet)
        self.session.args = argparse.Namespace(place=name, allow_unmatched=False, kick=False)
        self.acquired = False
        try:
            with contextlib.redirect_stdout(io.StringIO()):   # labgrid prints "acquired place …"
                self._run(self.session.acquire())
            self.acquired = True
            place = self.session.get_acquired_place(name)
            self.target = LabgridTarget(name)
            self.resources = [target_factory.make_resource(self.target, entry.cls, resource_name, entry.args)
                              for (resource_name, _), entry in self.session.get_target_resources(place).items()]
        except LabgridError as err:
            self.release()
            raise HilError(f"--target {spec}: {_first_line(err).removeprefix('Error: ')}") from None
        except BaseException:
            self.release()
            raise

    def _run(self, coroutine):
        return self.session.loop.run_until_complete(coroutine)

    def _resource(self, cls: str):
        return next((r for r in self.resources if type(r).__name__ == cls), None)

    def serial_url(self) -> str:
        """The place's serial port through ser2net: ``rfc2217://HOST:PORT`` (or ``socket://`` for raw)."""
        from labgrid.util.proxy import proxymanager

        port = self._resource("NetworkSerialPort")
        if port is None:
            kinds = ", ".join(sorted({type(r).__name__ for r in self.resources})) or "none"
            raise HilError(f"--target {self.spec}: place '{self.name}' has no serial port "
                           f"(NetworkSerialPort; its resources: {kinds})")
        host, tcp_port = proxymanager.get_host_and_port(port)
        return (f"rfc2217://{host}:{tcp_port}?ign_set_control" if port.protocol == "rfc2217"
                else f"socket://{host}:{tcp_port}")

    def power_cycle(self, off_s: float) -> bool:
        """Off, ``off_s``, on, through the place's ``NetworkPowerPort``; False if it has none."""
        if self._resource("NetworkPowerPort") is None:
            return False
        from labgrid.driver import NetworkPowerDriver

        driver = NetworkPowerDriver(self.target, name=None, delay=float(off_s))
        self.target.activate(driver)
        try:
            driver.cycle()
        except Exception as err:  # the switch's HTTP/SNMP/… error
            raise HilError(f"--target {self.spec}: power cycle of place '{self.name}' failed: "
                           f"{_first_line(err)}") from None
        finally:
            self.target.deactivate(driver)
        return True

    def release(self) -> None:
        """Give the place back (idempotent) and close the session."""
        session, self.session = getattr(self, "session", None), None
        if session is None:
            return
        try:
            if self.acquired:
                with contextlib.redirect_stdout(io.StringIO()):
                    session.loop.run_until_complete(session.release())
        except self._error:
            pass
        finally:
            self.acquired = False
            with contextlib.suppress(Exception):
                session.loop.run_until_complete(session.stop())


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


class LabgridTarget(LinkTarget):
    name = "labgrid"

    def __init__(self, spec: str) -> None:
        place, _, query = spec.partition("?")
        options: dict[str, str] = {}
        for key, value in parse_qsl(query, keep_blank_values=True):
            if key not in OPTIONS or key in options:
                raise HilError(f"--target labgrid:{spec}: option '{key}' " + (
                    "given twice" if key in options else f"unknown (known: {', '.join(OPTIONS)})"))
            options[key] = value
        if not place:
            raise HilError(f"--target labgrid:{spec}: no place given (labgrid:PLACE)")
        options.setdefault("timeout_ms", str(DEFAULT_TIMEOUT_MS))
        super().__init__(f"labgrid:{spec}", options)
        self.place_name = place
        self.coordinator = options.get("coordinator") or os.environ.get("LG_COORDINATOR") or DEFAULT_COORDINATOR
        self.reset = option_switch(options, "reset", True, self.spec)
        self.reset_delay_s = option_number(options, "reset_delay_s", 0.5, self.spec, high=60.0)
        self.baud = int(option_number(options, "baud", 0, self.spec, int, high=100_000_000)) or None
        self.place: LabgridPlace | None = None

    def open_transport(self) -> SerialTransport:
        self.place = LabgridPlace(self.place_name, self.coordinator, self.spec)
        if self.reset:
            self.place.power_cycle(self.reset_delay_s)
        url, deadline = self.place.serial_url(), time.monotonic() + CONNECT_TIMEOUT_S
        while True:
            try:
                return SerialTransport(url, self.baud or 115200)
            except HilError as err:
                if time.monotonic() > deadline:
                    raise HilError(f"--target {self.spec}: {err}") from None
                time.sleep(0.1)

    def max_rate_hz(self, cycle):
        if not self.baud:
            return None
        return budget.uart_max_rate_hz(self.baud, cycle, self.realtime), f"{self.spec} at {self.baud} baud"

    def close(self) -> None:
        try:
            super().close()
        finally:
            if self.place is not None:
                self.place.release()
                self.place = None
