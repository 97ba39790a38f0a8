"""The Python board (``hil.link.board.BoardServer``, behind ``hil emulate``) under hostile requests
(issue 16): every CONFIG value is checked against the C board's table and a bad one is answered
with ERROR naming the key; TELEMETRY packing never overflows; no request makes the board stop
answering. The last test is the must-show: a real ``hil emulate`` process on a real pty."""

from __future__ import annotations

import math
import re
import shutil
import struct
import time
from pathlib import Path

import pytest
from support.ptys import emulator, pty_pair

from device_models.frames import SensorFrame
from firmware_ref.config import FirmwareConfig
from firmware_ref.firmware_fused import FusedFirmware
from firmware_ref.interface import Telemetry
from hil.api import run_plan
from hil.errors import HilError
from hil.link import config_keys
from hil.link import messages as m
from hil.link.board import BoardServer, Fault
from hil.link.client import BoardLink
from hil.link.framing import MAX_ENCODED, MAX_PAYLOAD, Deframer, encode_packet
from hil.link.transport import PortLost, SerialTransport
from hil.runner import expand_runs
from hil.scenario_loader import load_scenario
from hil.targets.base import TargetError

ROOT = Path(__file__).resolve().parents[1]
C_TABLE = ROOT / "board/controller/lf_config_keys.c"
C_LIMITS = ROOT / "board/controller/lf_controller.h"
SHORT = ROOT / "tests/data/e2e/short.yaml"

# key, value, what the ERROR says after "key: ": the values first, the same list as the C board's
# test (tests/test_c_board_config.py), so both boards are held to the same words
HOSTILE = [
    ("sensor_count", math.inf, "not a finite number"), ("line_color", -math.inf, "not a finite number"),
    ("profile", math.nan, "not a finite number"), ("counts_per_rev", 0.0, "outside 1 ... 1e9"),
    ("vbat_divider", 1e300, "outside [1, 100]"), ("speed_window", 1e8, "outside 2 ... LF_MAX_SPEED_WINDOW"),
    ("speed_window", -math.inf, "not a finite number"), ("duty_max", math.inf, "not a finite number"),
    ("odometry", math.nan, "not a finite number"), ("control_rate_hz", math.nan, "not a finite number"),
    ("sensor_count", 10.5, "not a whole number"), ("line_color", 2.0, "outside 0 black or 1 white"),
    ("control_rate_hz", 5e-324, "outside (0, 20000] Hz"), ("offset_m", -0.1, "outside (0, 1] m"),
    ("map_budget_bytes", 2.0 ** 40, "outside 0 ... 16777216 B"), ("curvature_window_m", 1e9, "outside [0, 1] m"),
    ("duty_max", -1.0, "outside 1 ... 32767"), ("sensor_count", 300.0, "outside 3 ... LF_MAX_SENSORS"),
    ("wheel_diameter_m", 1e-300, "outside (0, 1] m"),
]


class Wire:
    """A transport of scripted chunks: each read is the next chunk; then the port is gone."""

    name = "wire"

    def __init__(self, chunks=()) -> None:
        self.chunks, self.out = list(chunks), bytearray()

    def read(self, timeout_s: float) -> bytes:
        if not self.chunks:
            raise PortLost("wire: no more requests")
        return self.chunks.pop(0)

    def write(self, data: bytes) -> None:
        self.out += data

    def close(self) -> None:
        pass


def exchange(server: BoardServer, *chunks: bytes) -> list[tuple[int, int, bytes]]:
    """Feed ``chunks`` through ``server.serve`` (the real loop); the packets it wrote."""
    wire = server.transport
    wire.chunks, wire.out = list(chunks), bytearray()
    assert server.serve() == "wire: no more requests"
    return Deframer().feed(bytes(wire.out))


def configure(server: BoardServer, values: dict[str, float], seq: int) -> list[tuple[int, int, bytes]]:
    """A CONFIG set from ``seq`` on: the ACKs of all but its last packet, then the last's reply (returned)."""
    payloads = m.encode_config(values)
    replies = exchange(server, *(encode_packet(m.CONFIG, seq + i, p) for i, p in enumerate(payloads)))
    assert [(k, s) for k, s, _ in replies[:-1]] == [(m.ACK, seq + i) for i in range(len(payloads) - 1)]
    return replies[-1:]


def sensor(seq: int, n: int = 10) -> bytes:
    frame = SensorFrame(n)
    frame.adc, frame.vbat_adc = [600] * (n // 2 - 1) + [3600, 3600] + [600] * (n - n // 2 - 1), 3000
    return encode_packet(m.SENSOR, seq, m.sensor_packer(n)(frame))


GOOD = m.config_values(FirmwareConfig())


# ------------------------------------------------------------------ one range table
def c_rules() -> dict[str, tuple]:
    """The C board's table, parsed from lf_config_keys.c: key → (kind, integral, low_open, lo, hi, range)."""
    limits = dict(re.findall(r"#define (LF_MAX_\w+) (\d+)", C_LIMITS.read_text()))
    text = C_TABLE.read_text()
    body = text[text.index("RULES[] = {"):text.index("};", text.index("RULES[] = {"))]

    def number(expr: str) -> float:
        expr = expr.strip()
        expr = re.sub(r"\(double\)(\w+)", lambda g: limits.get(g.group(1), g.group(1)), expr)
        return float(expr)

    rules = {}
    for macro, args in re.findall(r"^\s*(POS|REAL|INT|CHOICE)\((.*)\),\s*(?:/\*.*\*/)?$", body, re.M):
        quoted = re.search(r'"([^"]*)"\s*$', args)
        parts, text_range = [p.strip() for p in args[:quoted.start()].split(",")], quoted.group(1)
        if macro == "POS":
            rules[parts[0]] = ("f32", False, True, 0.0, number(parts[1]), text_range)
        elif macro == "REAL":
            rules[parts[0]] = ("f32", False, False, number(parts[1]), number(parts[2]), text_range)
        elif macro == "INT":
            rules[parts[0]] = (parts[1].lower(), True, False, number(parts[2]), number(parts[3]), text_range)
        else:
            rules[parts[0].strip('"')] = ("u8", True, False, 0.0, 1.0, text_range)
    return rules


def test_the_python_board_checks_the_c_boards_table_entry_for_entry():
    c = c_rules()
    python = {r.key: (r.kind, r.integral, r.low_open, r.lo, r.hi, r.range) for r in config_keys.RULES.values()}
    assert len(c) == 48 and list(python) == list(c)          # the same keys, in the same order
    assert python == c
    assert set(python) == set(m.config_values(FirmwareConfig()))   # every firmware constant, nothing else
    for key, value in m.config_values(FirmwareConfig()).items():  # the defaults pass, of course
        assert config_keys.check(key, value) is None, key


@pytest.mark.parametrize("key, value, says", HOSTILE)
def test_a_hostile_config_value_is_answered_with_an_error_naming_the_key(key, value, says):
    server = BoardServer(Wire())
    before = server.firmware.config
    [(kind, seq, payload)] = configure(server, GOOD | {key: value}, 10)
    code, text = m.decode_text(payload)
    assert (kind, code) == (m.ERROR, m.ERR_BAD_CONFIG)
    assert text.startswith(f"{key}: {says}") and "\n" not in text
    assert server.firmware.config == before                  # the previous config is kept
    replies = exchange(server, sensor(20))                   # and the board serves on: TELEMETRY, ACTUATOR
    assert [(k, s) for k, s, _ in replies] == [(m.TELEMETRY, 20), (m.ACTUATOR, 20)]
    [(kind, _, _)] = configure(server, GOOD, 21)
    assert kind == m.HELLO                                    # a clean CONFIG set afterwards is taken


def test_the_first_refused_entry_of_a_set_spread_over_packets_is_named_at_its_last():
    server = BoardServer(Wire())
    [first] = m.encode_config({f"unknown_{i}": 1.0 for i in range(20)} | {"speed_window": 1e8})
    rest = m.encode_config(GOOD | {"counts_per_rev": 0.0})     # speed_window good again, too late
    packets = [encode_packet(m.CONFIG, 1, bytes((0,)) + first[1:])] + [
        encode_packet(m.CONFIG, 2 + i, p) for i, p in enumerate(rest)]
    replies = exchange(server, *packets)
    assert [k for k, _, _ in replies] == [m.ACK] * len(rest) + [m.ERROR]
    assert m.decode_text(replies[-1][2])[1] == "speed_window: outside 2 ... LF_MAX_SPEED_WINDOW (64)"
    assert configure(server, GOOD, 100)[0][0] == m.HELLO     # the next set starts clean


def test_in_range_values_are_taken_as_the_firmware_sees_them():
    server = BoardServer(Wire())
    edge = GOOD | {"speed_window": 64.0, "sensor_count": 16.0, "map_budget_bytes": float(1 << 24),
                   "vbat_divider": 100.0, "counts_per_rev": 1.0, "line_color": 1.0}
    [(kind, _, payload)] = configure(server, edge, 1)
    assert kind == m.HELLO and m.decode_hello(payload).sensor_count == 16
    config = server.firmware.config
    assert (config.speed_window, config.counts_per_rev, config.line_color) == (64, 1, "white")
    assert [k for k, _, _ in exchange(server, sensor(2, 16))] == [m.TELEMETRY, m.ACTUATOR]


# ------------------------------------------------------------------ TELEMETRY never overflows
def test_telemetry_packing_saturates_instead_of_overflowing():
    tel = Telemetry()
    tel.vbat_v, tel.h_m, tel.x_m, tel.y_m, tel.s_m = 1e300, -1e300, math.nan, math.inf, 10 ** 400
    tel.line_x_m, tel.stop_reason = "not a number", "no such reason"
    got = Telemetry()
    m.decode_telemetry(m.encode_telemetry(tel), got)
    assert (got.vbat_v, got.h_m, got.y_m, got.s_m) == (math.inf, -math.inf, math.inf, math.inf)
    assert math.isnan(got.x_m) and math.isnan(got.line_x_m) and got.stop_reason == "?"
    tel = Telemetry()
    tel.vbat_v = 3.4028235e38                                # float32's largest: sent as it is
    m.decode_telemetry(m.encode_telemetry(tel), got)
    assert got.vbat_v == pytest.approx(3.4028235e38)


class Wild(FusedFirmware):
    """Telemetry no float32 holds, whatever the config (a firmware's bug, not the rig's)."""

    def step(self, frame):
        cmd = super().step(frame)
        self.telemetry.vbat_v, self.telemetry.x_m = 1e300, -1e39
        return cmd


def test_a_sensor_frame_after_any_telemetry_gets_its_telemetry_and_actuator():
    server = BoardServer(Wire(), firmware=Wild())
    replies = exchange(server, sensor(1))
    assert [(k, s) for k, s, _ in replies] == [(m.TELEMETRY, 1), (m.ACTUATOR, 1)]
    got = Telemetry()
    m.decode_telemetry(replies[0][2], got)
    assert (got.vbat_v, got.x_m) == (math.inf, -math.inf)


class Crashing(FusedFirmware):
    def step(self, frame):
        raise ZeroDivisionError("float division by zero")

    def export_map(self):
        raise MemoryError()


def test_whatever_the_firmware_raises_the_board_answers_error_and_serves_on():
    server = BoardServer(Wire(), firmware=Crashing())
    replies = exchange(server, sensor(1), encode_packet(m.MAP_REQ, 2, m.MAP_REQ_STRUCT.pack(0, 0, 0)),
                       encode_packet(m.HELLO_REQ, 3))
    assert [(k, s) for k, s, _ in replies] == [(m.ERROR, 1), (m.ERROR, 2), (m.HELLO, 3)]
    assert m.decode_text(replies[0][2]) == (m.ERR_INTERNAL, "SENSOR: ZeroDivisionError: float division by zero")


# ------------------------------------------------------------------ no request stops the board
MALFORMED = [
    encode_packet(0x00, 1), encode_packet(0x7F, 2, b"x" * 10), encode_packet(m.HELLO, 3), encode_packet(m.ERROR, 4),
    encode_packet(0xFF, 5, bytes(MAX_PAYLOAD)),                                 # unknown types
    encode_packet(m.CONFIG, 6), encode_packet(m.CONFIG, 7, b"\x01\x05ab"),      # truncated
    encode_packet(m.CONFIG, 8, b"\x01\x03\xff\xfe\xfd" + struct.pack("<d", 1.0)),   # a key that is not UTF-8
    encode_packet(m.CONFIG, 9, b"\x01" + b"\xff" * 300), encode_packet(m.CONFIG, 10, b"\x01\x00" + b"\x00" * 8),
    encode_packet(m.MODE, 11), encode_packet(m.MODE, 12, b"\x09"), encode_packet(m.MODE, 13, b"\x01\x02"),
    encode_packet(m.SENSOR, 14), encode_packet(m.SENSOR, 15, bytes(MAX_PAYLOAD)),
    encode_packet(m.MAP_REQ, 16, b"\x01\xff\x00\x00\x00\x00"),
    encode_packet(m.MAP_REQ, 17, b"\x01\x00\xff\xff\xff\xff"),
    encode_packet(m.MAP_REQ, 18, b"\x07"), encode_packet(m.HELLO_REQ, 19, bytes(range(1, 256))),
]


def test_no_malformed_request_stops_the_board():
    server = BoardServer(Wire())
    chunks = []
    for packet in MALFORMED:
        chunks += [packet, encode_packet(m.HELLO_REQ, 1000 + len(chunks))]
    replies = exchange(server, *chunks)
    assert len(replies) == len(chunks)                       # one final reply each, in order
    for (kind, seq, _), packet in zip(replies[::2], MALFORMED):
        assert Deframer().feed(packet)[0][1] == seq and kind in (m.ERROR, m.ACK, m.HELLO, m.MAP_DATA), seq
    assert all(kind == m.HELLO for kind, _, _ in replies[1::2])


def test_garbage_huge_lengths_and_a_stream_without_delimiters_cost_nothing_but_themselves():
    server = BoardServer(Wire())
    noise = [b"\x05" * (3 * MAX_ENCODED), b"\xff" * 70000 + b"\x00", bytes(range(256)) * 40, b"\x00" * 5000,
             encode_packet(m.HELLO_REQ, 1)[:-3] + b"\x00",   # cut short
             b"\x02\x01" * 2000 + b"\x00"]
    replies = exchange(server, *noise, encode_packet(m.HELLO_REQ, 2), sensor(3))
    assert [(k, s) for k, s, _ in replies] == [(m.HELLO, 2), (m.TELEMETRY, 3), (m.ACTUATOR, 3)]
    assert server._deframer.bad_packets >= 4


# ------------------------------------------------------------------ the must-show: hil emulate on a pty
@pytest.mark.skipif(shutil.which("socat") is None, reason="socat not installed (.ci/run installs it)")
def test_hil_emulate_answers_malformed_requests_and_each_hostile_config_with_an_error_and_completes_a_scenario():
    frame = SensorFrame(10)
    frame.adc, frame.vbat_adc = [600] * 4 + [3600, 3600] + [600] * 4, 3000
    with pty_pair() as (rig, port, _), emulator(port) as proc:
        raw, deframer, got = SerialTransport(rig), Deframer(), []
        raw.write(b"".join(MALFORMED) + b"\x05" * 3000 + b"\x00" + encode_packet(m.HELLO_REQ, 999))
        deadline = time.monotonic() + 60                             # a hang guard only
        while (m.HELLO, 999) not in [(k, s) for k, s, _ in got] and time.monotonic() < deadline:
            got += deframer.feed(raw.read(0.2))
        assert [s for k, s, _ in got if s] == [Deframer().feed(p)[0][1] for p in MALFORMED] + [999]
        raw.close()
        link = BoardLink(SerialTransport(rig), timeout_s=2.0)
        link.hello()
        for key, value, says in HOSTILE:
            with pytest.raises(TargetError, match=rf"board error 2 .*: {re.escape(key)}: {re.escape(says)}"):
                link.configure(GOOD | {key: value})
            link.step(frame)                                          # a SENSOR frame right after: answered
            assert link.configure(GOOD).name == "firmware_ref"        # serving, and clean again
        link.close()
        assert proc.poll() is None
        report = run_plan(expand_runs(load_scenario(SHORT), f"serial:{rig}?timeout_ms=500")[0])
        assert proc.poll() is None
    assert report.outcome.completed and report.passed, [v.describe() for v in report.verdicts if not v.passed]
    assert report.outcome.identity.name == "firmware_ref"


def test_endless_config_packets_of_new_keys_cost_no_memory():
    server = BoardServer(Wire())
    entries = ({f"k{seq}_{i}": 1.0 for i in range(30)} for seq in range(1, 200))
    packets = [encode_packet(m.CONFIG, seq, b"\x00" + m.encode_config(e)[0][1:]) for seq, e in enumerate(entries, 1)]
    replies = exchange(server, *packets)
    assert len(replies) == len(packets) and {k for k, _, _ in replies} == {m.ACK}
    assert server._pending_config == {}
    assert configure(server, GOOD, 500)[0][0] == m.HELLO


def test_a_config_the_firmware_refuses_on_reset_is_an_error_and_the_old_config_stays():
    class Picky(FusedFirmware):
        def reset(self, config):
            if config.line_kp == 1.0:
                raise ValueError("line_kp 1.0 is unlucky")
            super().reset(config)

    server = BoardServer(Wire(), firmware=Picky())
    [(kind, _, payload)] = configure(server, GOOD | {"line_kp": 1.0}, 1)
    assert (kind, m.decode_text(payload)) == (m.ERROR, (m.ERR_BAD_CONFIG, "config: ValueError: line_kp 1.0 is unlucky"))
    assert server.firmware.config == FirmwareConfig()
    assert [k for k, _, _ in exchange(server, sensor(5))] == [m.TELEMETRY, m.ACTUATOR]


def test_a_map_budget_below_one_sample_is_no_map_not_a_crash():
    server = BoardServer(Wire())
    [(kind, _, _)] = configure(server, GOOD | {"map_budget_bytes": 0.0}, 1)
    assert kind == m.HELLO
    replies = exchange(server, encode_packet(m.MODE, 5, m.encode_mode("mapping")), sensor(6),
                       encode_packet(m.MAP_REQ, 7, m.MAP_REQ_STRUCT.pack(m.MAP_REQ_INFO, 0, 0)))
    assert [k for k, _, _ in replies] == [m.ACK, m.TELEMETRY, m.ACTUATOR, m.MAP_INFO]
    assert m.decode_map_info(replies[-1][2]).rows == 0


@pytest.mark.parametrize("text", ["delay@1:nan", "delay@1:inf", "delay@1:-5", "delay@1:1e308", "delay@1:soon"])
def test_a_fault_delay_that_would_end_the_board_is_refused_at_the_command_line(text):
    with pytest.raises(HilError, match=r"the delay must be a number of milliseconds in \[0, 60000\]"):
        Fault.parse(text)
    assert Fault.parse("delay@1:60000").arg == 60000.0


def test_a_value_outside_its_range_by_less_than_float32_rounding_is_taken_at_the_bound():
    """The C board stores float32(1 + 2⁻⁵²) = 1: in range. The emulator takes 1, never 1 + 2⁻⁵²
    (which its firmware would refuse: resync_gain must be in [0, 1])."""
    server = BoardServer(Wire())
    above, below = math.nextafter(1.0, 2.0), math.nextafter(1.0, 0.0)
    [(kind, _, _)] = configure(server, GOOD | {"resync_gain": above, "vbat_divider": below}, 1)
    assert kind == m.HELLO
    assert (server.firmware.config.resync_gain, server.firmware.config.vbat_divider) == (1.0, 1.0)
    assert config_keys.check("resync_gain", 1.0 + 1e-7) == "resync_gain: outside [0, 1]"   # beyond rounding
