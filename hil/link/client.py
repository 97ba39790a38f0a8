"""The rig's side of a link: handshake, config, lockstep or real-time steps, map download.

Lockstep: each SENSOR waits for its ACTUATOR; a reply that does not come within
``timeout_s`` or arrives corrupt is asked for again with the same sequence number
(the board answers from its cache, so the firmware still steps once) — each such
fault is kept as a ``LinkEvent`` with the frame number and time. A board that stops
answering, resets (an unsolicited HELLO) or vanishes raises ``TargetError``.
Real-time: frames leave at the wall-clock control rate, the last command is held
(zero-order hold), latencies and missed deadlines are counted.
"""

from __future__ import annotations

import struct
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from device_models.frames import ActuatorFrame, SensorFrame
from firmware_ref.interface import MapDump, Telemetry
from hil.link import messages as m
from hil.link.framing import Deframer, encode_packet
from hil.link.transport import PortLost, Transport
from hil.targets.base import TargetError

MAX_EVENTS = 1000  # kept in full; all are counted


@dataclass(frozen=True)
class LinkEvent:
    kind: str        # timeout | corrupt | duplicate (recovered); the fatal ones raise TargetError
    frame: int       # sensor frames sent before it
    t_s: float       # rig time of the last sensor frame
    detail: str

    def describe(self) -> str:
        return f"{self.kind} at frame {self.frame} (t = {self.t_s:.3f} s): {self.detail}"


@dataclass
class RealtimeStats:
    """Real-time mode: reply latency per frame and the deadlines missed."""

    latencies_s: list[float] = field(default_factory=list)
    missed: int = 0
    first_missed_frame: int | None = None

    def summary(self) -> dict:
        lat = np.asarray(self.latencies_s) * 1e3
        pick = (lambda q: float(np.percentile(lat, q))) if lat.size else (lambda q: float("nan"))
        return {"replies": int(lat.size), "missed_deadlines": self.missed, "median_ms": pick(50),
                "p99_ms": pick(99), "max_ms": float(lat.max()) if lat.size else float("nan")}


class BoardLink:
    """One board behind a ``Transport`` (``SerialTransport``, ``CanTransport``, a child's pipe, …)."""

    def __init__(self, transport: Transport, timeout_s: float = 0.1, retries: int = 3) -> None:
        self.transport, self.name = transport, transport.name
        self.timeout_s, self.retries = timeout_s, retries
        self.telemetry = Telemetry()
        self.events: list[LinkEvent] = []
        self.event_count = 0
        self.logs: list[str] = []
        self.hello_info: m.Hello | None = None
        self.handshake_resends = 0
        self.frames = 0
        self.t_s = 0.0
        self._deframer = Deframer()
        self._inbox: deque = deque()
        self._seq = 0
        self._resent: deque = deque(maxlen=8)    # seqs asked twice: their second reply is expected
        self._sensor_pack = m.sensor_packer(10)
        self._command = ActuatorFrame()
        self.realtime: RealtimeStats | None = None
        self.expect_telemetry = False

    # ------------------------------------------------------------------ handshake
    def hello(self) -> m.Hello:
        """The first contact. Resends before the board has ever answered are a board still booting
        (or a port still settling), not a link fault: they are counted apart, in ``handshake_resends``."""
        first_contact = self.hello_info is None
        events, count = len(self.events), self.event_count
        _, payload = self._request(m.HELLO_REQ, b"", (m.HELLO,))
        self.hello_info = self._check_hello(self._decode("HELLO", m.decode_hello, payload))
        if first_contact:
            self.handshake_resends += self.event_count - count
            del self.events[events:]
            self.event_count = count
        return self.hello_info

    def configure(self, values: dict[str, float]) -> m.Hello:
        """Send every constant; the board answers the last CONFIG with its identity."""
        payloads = m.encode_config(values)
        for payload in payloads[:-1]:
            self._request(m.CONFIG, payload, (m.ACK,))
        _, reply = self._request(m.CONFIG, payloads[-1], (m.HELLO,))
        self.hello_info = self._check_hello(self._decode("HELLO", m.decode_hello, reply))
        self.expect_telemetry = bool(values.get(m.LINK_PREFIX + "telemetry", 1.0)) and bool(
            self.hello_info.capabilities & m.CAP_TELEMETRY)
        self._sensor_pack = m.sensor_packer(self.hello_info.sensor_count, self.hello_info.sensor_omit)
        return self.hello_info

    def set_mode(self, mode: str) -> None:
        self.telemetry.mode = mode
        self._request(m.MODE, m.encode_mode(mode), (m.ACK,))

    def _check_hello(self, hello: m.Hello) -> m.Hello:
        if hello.protocol_version != m.PROTOCOL_VERSION:
            raise TargetError(f"{self.name}: board speaks protocol version {hello.protocol_version}, "
                              f"the rig {m.PROTOCOL_VERSION}")
        if hello.frame_layout_version != m.FRAME_LAYOUT_VERSION:
            raise TargetError(f"{self.name}: board uses frame layout {hello.frame_layout_version}, "
                              f"the rig {m.FRAME_LAYOUT_VERSION} (docs/frames.md)")
        return hello

    # ------------------------------------------------------------------ steps
    def step(self, frame: SensorFrame) -> ActuatorFrame:
        """Lockstep: the frame is the board's control tick; returns its command."""
        self.frames += 1
        self.t_s = frame.t_us * 1e-6
        _, payload = self._request(m.SENSOR, self._sensor_pack(frame), (m.ACTUATOR,))
        return self._actuator(payload)

    def _actuator(self, payload: bytes) -> ActuatorFrame:
        if len(payload) != m.ACTUATOR_STRUCT.size:
            raise TargetError(f"{self.name}: malformed ACTUATOR at frame {self.frames} (t = {self.t_s:.3f} s): "
                              f"{len(payload)} B, expected {m.ACTUATOR_STRUCT.size}")
        cmd = self._command
        cmd.duty_left, cmd.duty_right, flags = m.ACTUATOR_STRUCT.unpack(payload)
        cmd.brake = bool(flags & 1)
        return cmd

    def start_realtime(self, rate_hz: float) -> None:
        self.realtime = RealtimeStats()
        self._period_s = 1.0 / rate_hz
        self._next_tick = time.perf_counter()
        self._sent_at: dict[int, float] = {}
        self._awaiting: int | None = None
        self._last_reply_at = self._next_tick

    def step_realtime(self, frame: SensorFrame) -> ActuatorFrame:
        """Real-time: wait for the tick, send, take whatever replies have arrived (zero-order hold)."""
        stats, now = self.realtime, time.perf_counter()
        assert stats is not None, "start_realtime() first"
        while now < self._next_tick:  # replies are taken as they come, so latencies are not rounded to ticks
            self._collect_realtime(self._next_tick - now)
            now = time.perf_counter()
        self._next_tick = max(self._next_tick + self._period_s, now - self._period_s)
        silent_s = now - self._last_reply_at
        if silent_s > self.timeout_s * (self.retries + 1):
            raise TargetError(f"{self.name}: no reply for {silent_s * 1e3:.0f} ms in real-time mode, at frame "
                              f"{self.frames} (t = {self.t_s:.3f} s): the board stopped answering")
        if self._awaiting is not None:
            stats.missed += 1
            if stats.first_missed_frame is None:
                stats.first_missed_frame = self.frames
        self.frames += 1
        self.t_s = frame.t_us * 1e-6
        seq = self._next_seq()
        self._sent_at[seq] = time.perf_counter()
        self._awaiting = seq
        self._write(encode_packet(m.SENSOR, seq, self._sensor_pack(frame)))
        self._collect_realtime(0.0)
        return self._command

    def _collect_realtime(self, timeout_s: float) -> None:
        stats = self.realtime
        assert stats is not None, "start_realtime() first"
        self._fill_inbox(timeout_s)
        while self._inbox:
            msg_type, seq, payload = self._inbox.popleft()
            if msg_type == m.ACTUATOR and seq in self._sent_at:
                self._last_reply_at = time.perf_counter()
                stats.latencies_s.append(self._last_reply_at - self._sent_at.pop(seq))
                self._actuator(payload)
                if seq == self._awaiting:
                    self._awaiting = None
            elif msg_type == m.TELEMETRY:
                self._decode("TELEMETRY", m.decode_telemetry, payload, self.telemetry)
            else:
                self._unsolicited(msg_type, seq, payload)

    def finish_realtime(self) -> None:
        """Wait one timeout for the last reply, then drop the real-time bookkeeping."""
        deadline = time.perf_counter() + self.timeout_s
        while self._awaiting is not None and time.perf_counter() < deadline:
            self._collect_realtime(0.005)

    # ------------------------------------------------------------------ map
    def download_map(self) -> MapDump:
        if not self.hello_info or not self.hello_info.capabilities & m.CAP_MAP:
            return MapDump()
        _, payload = self._request(m.MAP_REQ, m.MAP_REQ_STRUCT.pack(m.MAP_REQ_INFO, 0, 0), (m.MAP_INFO,))
        info = self._decode("MAP_INFO", m.decode_map_info, payload)
        columns = {}
        for index, name in enumerate(m.MAP_COLUMNS):
            values = np.empty(info.rows_of(name))
            start = 0
            while start < len(values):
                _, payload = self._request(m.MAP_REQ, m.MAP_REQ_STRUCT.pack(m.MAP_REQ_COLUMN, index, start),
                                           (m.MAP_DATA,))
                column, first, chunk = self._decode("MAP_DATA", m.decode_map_data, payload, info.value_size)
                if column != index or first != start or not 0 < len(chunk) <= len(values) - start:
                    raise TargetError(f"{self.name}: MAP_DATA for column {column} rows {first}+{len(chunk)}, "
                                      f"asked for column {index} from row {start} of {len(values)}")
                values[start:start + len(chunk)] = chunk
                start += len(chunk)
            columns[name] = values
        columns["line_found"] = columns["line_found"] != 0.0
        return MapDump(**columns, v_corner_mps=info.v_corner_mps, offset_m=info.offset_m, truncated=info.truncated)

    # ------------------------------------------------------------------ request/reply
    def _next_seq(self) -> int:
        self._seq = self._seq % 0xFFFF + 1  # 1 … 65535; 0 is the board's own (boot HELLO, logs)
        return self._seq

    def _request(self, msg_type: int, payload: bytes, finals: tuple[int, ...]) -> tuple[int, bytes]:
        seq = self._next_seq()
        packet = encode_packet(msg_type, seq, payload)
        for attempt in range(self.retries + 1):
            if attempt:
                self._resent.append(seq)
            self._write(packet)
            reply = self._await(seq, packet, msg_type, finals)
            if reply is not None:
                return reply
        what = ("the board stopped answering" if self.hello_info is not None else
                "no board answered (is one connected, powered and speaking this protocol at this baud rate?)")
        raise TargetError(f"{self.name}: no reply to {m.NAMES[msg_type]} at frame {self.frames} "
                          f"(t = {self.t_s:.3f} s) after {self.retries} resends, "
                          f"{self.timeout_s * 1e3:g} ms each: {what}")

    def _await(self, seq: int, packet: bytes, msg_type: int, finals: tuple[int, ...]) -> tuple[int, bytes] | None:
        """The final reply to ``seq``, or ``None`` after a timeout (resend).

        A corrupt packet while waiting is answered by one immediate resend within this
        attempt (the board replays its cached reply); a SENSOR reply whose TELEMETRY was
        the corrupt packet is asked for again, so the trace never keeps stale telemetry.
        """
        deadline = time.perf_counter() + self.timeout_s
        bad = self._deframer.bad_packets
        resent = got_telemetry = False
        while True:
            while self._inbox:
                rtype, rseq, rpayload = self._inbox.popleft()
                if rseq == seq and rtype == m.TELEMETRY:
                    self._decode("TELEMETRY", m.decode_telemetry, rpayload, self.telemetry)
                    got_telemetry = True
                elif rseq == seq and rtype in finals:
                    damaged = self._deframer.bad_packets != bad
                    if damaged and msg_type == m.SENSOR and self.expect_telemetry and not got_telemetry:
                        if not resent:
                            self._resend(seq, packet, msg_type, "its TELEMETRY")
                            resent = True
                        continue
                    if damaged and not resent:
                        self._event("corrupt", f"{self._deframer.last_error} before the reply to "
                                               f"{m.NAMES[msg_type]}, which came intact")
                    return rtype, rpayload
                else:
                    self._unsolicited(rtype, rseq, rpayload, msg_type)
            if self._deframer.bad_packets != bad and not resent:
                self._resend(seq, packet, msg_type, "the reply")
                resent = True
            left = deadline - time.perf_counter()
            if left <= 0 and not self._inbox:
                self._fill_inbox(0.0)  # what is already there counts, however short the timeout
                if not self._inbox:
                    self._event("timeout", f"no reply to {m.NAMES[msg_type]} within "
                                           f"{self.timeout_s * 1e3:g} ms; resent")
                    return None
                continue
            self._fill_inbox(max(left, 0.0))

    def _resend(self, seq: int, packet: bytes, msg_type: int, what: str) -> None:
        self._event("corrupt", f"{self._deframer.last_error} in {what} of {m.NAMES[msg_type]}; resent")
        self._resent.append(seq)
        self._write(packet)

    def _decode(self, kind: str, decode, *args):
        """A payload decoder whose failure is the board's fault: ``TargetError``, not a traceback."""
        try:
            return decode(*args)
        except (struct.error, ValueError, IndexError, OverflowError) as err:
            raise TargetError(f"{self.name}: malformed {kind} at frame {self.frames} "
                              f"(t = {self.t_s:.3f} s): {err}") from None

    def _unsolicited(self, rtype: int, rseq: int, payload: bytes, asked: int | None = None) -> None:
        if rtype == m.LOG:
            self.logs.append(m.decode_text(payload)[1])
        elif rtype == m.ERROR:
            code, text = m.decode_text(payload)
            raise TargetError(f"{self.name}: board error {code} at frame {self.frames} (t = {self.t_s:.3f} s): {text}")
        elif rtype == m.HELLO and rseq == 0:
            if self.hello_info is not None:
                raise TargetError(f"{self.name}: board reset at frame {self.frames} (t = {self.t_s:.3f} s): "
                                  f"it said HELLO again and lost its state")
        elif rseq in self._resent or (self.realtime is not None and rtype in (m.ACTUATOR, m.TELEMETRY)):
            pass  # the second answer to a request asked twice, or a late real-time reply
        elif asked is not None and rseq == self._seq:
            raise TargetError(f"{self.name}: {m.NAMES.get(rtype, hex(rtype))} is no answer to "
                              f"{m.NAMES[asked]} (frame {self.frames}, t = {self.t_s:.3f} s)")
        else:
            self._event("duplicate", f"stale {m.NAMES.get(rtype, hex(rtype))} #{rseq} ignored")

    def _fill_inbox(self, timeout_s: float) -> None:
        try:
            data = self.transport.read(timeout_s)
        except PortLost as err:
            raise TargetError(f"{err} at frame {self.frames} (t = {self.t_s:.3f} s)") from None
        if data:
            self._inbox.extend(self._deframer.feed(data))

    def _write(self, packet: bytes) -> None:
        try:
            self.transport.write(packet)
        except PortLost as err:
            raise TargetError(f"{err} at frame {self.frames} (t = {self.t_s:.3f} s)") from None

    def _event(self, kind: str, detail: str) -> None:
        self.event_count += 1
        if len(self.events) < MAX_EVENTS:
            self.events.append(LinkEvent(kind, self.frames, self.t_s, detail))

    def close(self) -> None:
        self.transport.close()
