"""A board's side of the link, in Python: any ``Firmware`` behind the protocol.

``hil emulate`` runs the reference firmware this way in its own process. Faults
can be injected at a given sensor frame (1 = the first SENSOR the board answers),
so the rig's fault handling is tested against real bytes:

- ``drop``: step the firmware, send nothing (the rig's resend gets the cached reply);
- ``crc``: send the reply with a broken CRC;  ``dup``: send the reply twice;
- ``garbage``: send random bytes before the reply;  ``delay:MS``: wait MS ms before replying;
- ``reset``: lose all state and say HELLO (as a board that rebooted);
- ``silent``: stop answering, keep reading;  ``exit``: close the port and end the process.

Whatever arrives, the board answers and serves on (docs/protocol.md, "A board survives any
request"): CONFIG values are checked against the C board's table (``hil.link.config_keys``),
a malformed request is ERROR 1, whatever the firmware raises ERROR 5.
"""

from __future__ import annotations

import contextlib
import logging
import math
import random
import struct
import time
from dataclasses import dataclass

from device_models.frames import SensorFrame
from firmware_ref.firmware_fused import FusedFirmware
from firmware_ref.interface import Firmware, MapDump
from hil.errors import HilError
from hil.link import config_keys
from hil.link import messages as m
from hil.link.framing import Deframer, encode_packet
from hil.link.transport import PortLost

_TELEMETRY = m.LINK_PREFIX + "telemetry"
log = logging.getLogger(__name__)
MAX_DELAY_MS = 60_000.0     # a longer delay is a silent board: use ``silent``
FAULT_KINDS = ("drop", "crc", "dup", "garbage", "delay", "reset", "silent", "exit")


@dataclass(frozen=True)
class Fault:
    kind: str
    frame: int
    arg: float = 0.0

    @classmethod
    def parse(cls, text: str) -> Fault:
        """``KIND@FRAME`` or ``delay@FRAME:MS``."""
        kind, _, rest = text.partition("@")
        frame, _, arg = rest.partition(":")
        if kind not in FAULT_KINDS or not frame.isdigit() or int(frame) < 1 or (arg and kind != "delay"):
            raise HilError(f"--fault {text!r}: expected KIND@FRAME with KIND one of {', '.join(FAULT_KINDS)} "
                           f"and FRAME ≥ 1 (delay@FRAME:MS)")
        try:
            value = float(arg) if arg else (10.0 if kind == "delay" else 0.0)
        except ValueError:
            value = math.nan
        if not 0.0 <= value <= MAX_DELAY_MS:  # NaN, inf and a negative sleep would end the board at that frame
            raise HilError(f"--fault {text!r}: the delay must be a number of milliseconds in [0, {MAX_DELAY_MS:.0f}]")
        return cls(kind, int(frame), value)


class BoardServer:
    """Answers the rig's requests from one firmware, over one transport, until told to stop."""

    def __init__(self, transport, firmware: Firmware | None = None, faults=(), seed: int = 0) -> None:
        self.transport = transport
        self.firmware = firmware or FusedFirmware()
        self.faults = {f.frame: f for f in faults}
        self._rng = random.Random(seed)
        self._deframer = Deframer()
        self._pending_config: dict[str, float] = {}
        self._config_error = ""       # the first refused entry of the CONFIG set being received
        self._telemetry = True
        self._frame = SensorFrame(self._sensor_count())
        self._unpack = m.sensor_unpacker(len(self._frame.adc))
        self._last_request: tuple[int, int] | None = None
        self._last_reply = b""
        self._map: MapDump | None = None
        self.sensor_frames = 0
        self.silent = False

    def _sensor_count(self) -> int:
        # the Firmware contract names no ``config``; the firmwares served here keep the one they were reset with
        count: int = self.firmware.config.sensor_count  # type: ignore[attr-defined]
        return count

    def hello(self) -> m.Hello:
        fw = self.firmware
        return m.Hello(fw.name, fw.version, fw.build_id, sensor_count=self._sensor_count())

    def boot(self) -> None:
        """A board says HELLO (sequence number 0) when it starts."""
        self.transport.write(encode_packet(m.HELLO, 0, m.encode_hello(self.hello())))

    def serve(self, should_stop=lambda: False) -> str:
        """Answer requests until the port goes away, an ``exit`` fault, or ``should_stop()``."""
        try:
            while not should_stop():
                data = self.transport.read(0.2)
                for packet in self._deframer.feed(data) if data else ():
                    if self._handle(*packet) == "exit":
                        self.transport.close()
                        return "exit fault"
        except PortLost as err:
            return str(err)
        return "stopped"

    # ------------------------------------------------------------------ requests
    def _handle(self, msg_type: int, seq: int, payload: bytes) -> str | None:
        if self.silent:
            return None
        if (msg_type, seq) == self._last_request:  # the rig asks again: same answer, no second step
            self.transport.write(self._last_reply)
            return None
        fault = None
        if msg_type == m.SENSOR:
            self.sensor_frames += 1
            fault = self.faults.get(self.sensor_frames)
            if fault and fault.kind in ("reset", "silent", "exit"):
                return self._fatal(fault)
        try:
            reply = self._answer(msg_type, seq, payload)
        except (ValueError, IndexError, struct.error) as err:  # a malformed request: say so, keep serving
            reply = self._error(m.ERR_BAD_MESSAGE, seq, f"{m.NAMES.get(msg_type, msg_type)}: {err}")
        except Exception as err:  # whatever the firmware raises, the board answers and serves on
            reply = self._error(m.ERR_INTERNAL, seq, f"{m.NAMES.get(msg_type, msg_type)}: {type(err).__name__}: {err}")
        self._last_request, self._last_reply = (msg_type, seq), reply
        self._send(reply, fault)
        return None

    def _answer(self, msg_type: int, seq: int, payload: bytes) -> bytes:
        fw = self.firmware
        if msg_type == m.SENSOR:
            self._unpack(payload, self._frame)
            cmd = fw.step(self._frame)
            out = encode_packet(m.TELEMETRY, seq, m.encode_telemetry(fw.telemetry)) if self._telemetry else b""
            return out + encode_packet(m.ACTUATOR, seq, m.encode_actuator(cmd))
        if msg_type == m.HELLO_REQ:
            return encode_packet(m.HELLO, seq, m.encode_hello(self.hello()))
        if msg_type == m.CONFIG:
            return self._configure(seq, payload)
        if msg_type == m.MODE:
            fw.set_mode(m.decode_mode(payload))
            return encode_packet(m.ACK, seq)
        if msg_type == m.MAP_REQ:
            what, column, start = m.MAP_REQ_STRUCT.unpack(payload)
            dump = self._map
            if what == m.MAP_REQ_INFO or dump is None:
                dump = self._map = fw.export_map()
            if what == m.MAP_REQ_INFO:
                return encode_packet(m.MAP_INFO, seq, m.encode_map_info(dump))
            return encode_packet(m.MAP_DATA, seq, m.encode_map_data(dump, column, start))
        return encode_packet(m.ERROR, seq, m.encode_text(m.ERR_BAD_MESSAGE, f"unknown message type {msg_type:#04x}"))

    @staticmethod
    def _error(code: int, seq: int, text: str) -> bytes:
        return encode_packet(m.ERROR, seq, m.encode_text(code, " ".join(text.split())))  # one line

    def _configure(self, seq: int, payload: bytes) -> bytes:
        """Each entry is checked as it arrives (``hil.link.config_keys``, the C board's table); the
        first refused one of a set is named in the ERROR that answers its last packet, and the
        firmware keeps its previous config."""
        flags, values = m.decode_config(payload)
        for key, value in values.items():
            why = config_keys.check(key, value)
            if why and not self._config_error:
                self._config_error = why
        # only the keys a board knows are kept: endless CONFIG packets of new keys cost no memory
        self._pending_config.update((k, config_keys.taken(k, v)) for k, v in values.items()
                                    if k in config_keys.RULES or k == _TELEMETRY)
        if not flags & m.CONFIG_APPLY:
            return encode_packet(m.ACK, seq)
        (values, self._pending_config), (why, self._config_error) = (self._pending_config, {}), (self._config_error, "")
        self._telemetry = bool(values.get(_TELEMETRY, 1.0))
        if why:
            return self._error(m.ERR_BAD_CONFIG, seq, why)
        previous = getattr(self.firmware, "config", None)
        try:
            config = m.config_from_values(values)
            self.firmware.reset(config)
        except Exception as err:  # a combination the firmware refuses: it starts over with the config it had
            if previous is not None:
                with contextlib.suppress(Exception):
                    self.firmware.reset(previous)
            return self._error(m.ERR_BAD_CONFIG, seq, f"config: {type(err).__name__}: {err}")
        self._frame = SensorFrame(config.sensor_count)
        self._unpack = m.sensor_unpacker(config.sensor_count)
        self._map = None
        return encode_packet(m.HELLO, seq, m.encode_hello(self.hello()))

    # ------------------------------------------------------------------ faults
    def _send(self, reply: bytes, fault: Fault | None) -> None:
        if fault is None:  # the hot path
            self.transport.write(reply)
            return
        kind = fault.kind
        if kind == "drop":
            return
        if kind == "crc":  # flip a bit of the last packet's CRC (the byte before its delimiter)
            reply = reply[:-2] + bytes((reply[-2] ^ 0x01 or 0x02,)) + reply[-1:]
        elif kind == "garbage":
            reply = bytes(self._rng.randrange(256) for _ in range(self._rng.randrange(16, 64))) + reply
        elif fault is not None and kind == "delay":
            time.sleep(fault.arg / 1e3)
        self.transport.write(reply)
        if kind == "dup":
            self.transport.write(reply)

    def _fatal(self, fault: Fault) -> str | None:
        log.info("fault %s at sensor frame %d", fault.kind, fault.frame)
        if fault.kind == "silent":
            self.silent = True
        elif fault.kind == "reset":
            self.firmware = type(self.firmware)()
            self._last_request, self._pending_config, self._config_error = None, {}, ""
            self.boot()
        return "exit" if fault.kind == "exit" else None
