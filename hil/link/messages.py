"""Message types and payload layouts of protocol version 1 (``docs/protocol.md``).

Little-endian, packed. Every rig request carries a fresh sequence number and gets
exactly one final reply with the same number (a SENSOR's ACTUATOR may be preceded
by a TELEMETRY with it too). A request repeated with the same number is answered
again from the board's cache, without running the firmware twice.
"""

from __future__ import annotations

import math
import struct
from collections import deque
from dataclasses import asdict, dataclass, fields
from itertools import repeat
from operator import attrgetter
from typing import Any

import numpy as np

from device_models.frames import FRAME_LAYOUT_VERSION, ActuatorFrame, SensorFrame
from firmware_ref.config import FirmwareConfig
from firmware_ref.interface import MODES, MapDump, Telemetry
from hil.link.framing import MAX_PAYLOAD

PROTOCOL_VERSION = 1

# rig → board requests
HELLO_REQ, CONFIG, MODE, SENSOR, MAP_REQ = 0x01, 0x02, 0x03, 0x04, 0x05
# board → rig replies (and LOG/ERROR, which a board may send at any time)
HELLO, ACK, ACTUATOR, TELEMETRY, MAP_INFO, MAP_DATA = 0x81, 0x82, 0x84, 0x85, 0x86, 0x87
LOG, ERROR = 0xE0, 0xE1
NAMES = {HELLO_REQ: "HELLO_REQ", CONFIG: "CONFIG", MODE: "MODE", SENSOR: "SENSOR", MAP_REQ: "MAP_REQ",
         HELLO: "HELLO", ACK: "ACK", ACTUATOR: "ACTUATOR", TELEMETRY: "TELEMETRY", MAP_INFO: "MAP_INFO",
         MAP_DATA: "MAP_DATA", LOG: "LOG", ERROR: "ERROR"}

# HELLO capability bits
CAP_TELEMETRY, CAP_MAP, CAP_FAST_LAP = 0x1, 0x2, 0x4
# CONFIG flags
CONFIG_APPLY = 0x1           # last CONFIG of a set: apply it, answer HELLO (else ACK)
LINK_PREFIX = "link."        # CONFIG keys for the protocol layer, not the firmware
# ERROR codes
ERR_BAD_MESSAGE, ERR_BAD_CONFIG, ERR_BAD_MODE, ERR_UNSUPPORTED, ERR_INTERNAL = 1, 2, 3, 4, 5

# HELLO byte 3: SensorFrame fields the board does not read, left out of every SENSOR (0: the full frame)
OMIT_GYRO, OMIT_ACCEL, OMIT_MAG = 0x1, 0x2, 0x4

# --------------------------------------------------------------------------- HELLO
_HELLO_HEAD = struct.Struct("<BBBBI")


@dataclass(frozen=True)
class Hello:
    name: str
    version: str
    build_id: str
    capabilities: int = CAP_TELEMETRY | CAP_MAP | CAP_FAST_LAP
    sensor_count: int = 10
    protocol_version: int = PROTOCOL_VERSION
    frame_layout_version: int = FRAME_LAYOUT_VERSION
    sensor_omit: int = 0      # OMIT_* bits


def encode_hello(h: Hello) -> bytes:
    out = _HELLO_HEAD.pack(h.protocol_version, h.frame_layout_version, h.sensor_count, h.sensor_omit,
                           h.capabilities)
    for text in (h.name, h.version, h.build_id):
        raw = text.encode()[:255]
        out += bytes((len(raw),)) + raw
    return out


def decode_hello(payload: bytes) -> Hello:
    if payload and payload[0] != PROTOCOL_VERSION:  # the rest is laid out by that other version
        return Hello("?", "?", "?", protocol_version=payload[0])
    proto, layout, n, omit, caps = _HELLO_HEAD.unpack_from(payload)
    texts, i = [], _HELLO_HEAD.size
    for _ in range(3):
        size = payload[i]
        texts.append(payload[i + 1:i + 1 + size].decode(errors="replace"))
        i += 1 + size
    if i > len(payload):
        raise ValueError("HELLO strings run past the payload")
    name, version, build_id = texts
    return Hello(name, version, build_id, capabilities=caps, sensor_count=n, protocol_version=proto,
                 frame_layout_version=layout, sensor_omit=omit)


# --------------------------------------------------------------------------- CONFIG
_ENTRY_VALUE = struct.Struct("<d")
ENUMS = {"line_color": ("black", "white"), "odometry": ("thesis", "midpoint"), "profile": ("global", "per_corner"),
         "line_vertex_at": ("darkest", "centroid")}
_FIELD_TYPES = {f.name: f.type for f in fields(FirmwareConfig)}


def config_values(config: FirmwareConfig) -> dict[str, float]:
    """Every firmware constant as a float; enumerations as their index in ``ENUMS``."""
    return {key: float(ENUMS[key].index(value) if key in ENUMS else value) for key, value in asdict(config).items()}


def config_from_values(values: dict[str, float]) -> FirmwareConfig:
    """The board's view of ``config_values``: unknown keys are ignored."""
    kwargs: dict[str, Any] = {}
    for key, value in values.items():
        kind = _FIELD_TYPES.get(key)
        if kind is None:
            continue
        if key in ENUMS:
            kwargs[key] = ENUMS[key][int(value)]
        elif kind == "bool":
            kwargs[key] = bool(value)
        elif kind == "int":
            kwargs[key] = int(value)
        else:
            kwargs[key] = value
    return FirmwareConfig(**kwargs)


def encode_config(values: dict[str, float]) -> list[bytes]:
    """CONFIG payloads, each ``flags u8`` + entries ``key_len u8 · key · value f64``."""
    payloads, current = [], bytearray((0,))
    for key, value in values.items():
        raw = key.encode()
        entry = bytes((len(raw),)) + raw + _ENTRY_VALUE.pack(value)
        if len(current) + len(entry) > MAX_PAYLOAD:
            payloads.append(current)
            current = bytearray((0,))
        current += entry
    current[0] = CONFIG_APPLY
    return [bytes(p) for p in payloads + [current]]


def decode_config(payload: bytes) -> tuple[int, dict[str, float]]:
    """``(flags, {key: value})``; a key that is not UTF-8 comes out with U+FFFD in it (a key no board
    knows, so ignored); a truncated entry is a ``struct.error``."""
    flags, values, i = payload[0], {}, 1
    while i < len(payload):
        size = payload[i]
        key = payload[i + 1:i + 1 + size].decode(errors="replace")
        (values[key],) = _ENTRY_VALUE.unpack_from(payload, i + 1 + size)
        i += 1 + size + _ENTRY_VALUE.size
    return flags, values


# --------------------------------------------------------------------------- MODE, SENSOR, ACTUATOR
def encode_mode(mode: str) -> bytes:
    return bytes((MODES.index(mode),))


def decode_mode(payload: bytes) -> str:
    return MODES[payload[0]]


_IMU_PARTS = ((OMIT_GYRO, "gyro"), (OMIT_ACCEL, "accel"), (OMIT_MAG, "mag"))


def sensor_struct(n_sensors: int, omit: int = 0) -> struct.Struct:
    """SENSOR payload: the ``SensorFrame`` fields in order (48 B for 10 sensors, docs/frames.md),
    less the IMU vectors in ``omit`` (6 B each)."""
    imu = "".join("3h" for bit, _ in _IMU_PARTS if not omit & bit)
    return struct.Struct(f"<I{n_sensors}H2H{imu}H")


def sensor_packer(n_sensors: int, omit: int = 0):
    """``pack(frame) -> bytes`` for the hot path."""
    pack = sensor_struct(n_sensors, omit).pack
    if not omit:
        def pack_frame(f: SensorFrame) -> bytes:
            return pack(f.t_us, *f.adc, f.enc_left, f.enc_right, *f.gyro, *f.accel, *f.mag, f.vbat_adc)
        return pack_frame
    kept = [name for bit, name in _IMU_PARTS if not omit & bit]

    def pack_some(f: SensorFrame) -> bytes:
        return pack(f.t_us, *f.adc, f.enc_left, f.enc_right, *(v for name in kept for v in getattr(f, name)),
                    f.vbat_adc)
    return pack_some


def sensor_unpacker(n_sensors: int, omit: int = 0):
    """``unpack(payload, frame)``: refills ``frame`` in place (omitted IMU vectors read 0)."""
    unpack, n = sensor_struct(n_sensors, omit).unpack, n_sensors
    kept = [name for bit, name in _IMU_PARTS if not omit & bit]
    if not omit:  # the hot path: no loop over the IMU parts
        a = 1 + n

        def unpack_full(payload: bytes, f: SensorFrame) -> None:
            v = unpack(payload)
            f.t_us, f.adc = v[0], list(v[1:a])
            f.enc_left, f.enc_right = v[a], v[a + 1]
            f.gyro, f.accel, f.mag = list(v[a + 2:a + 5]), list(v[a + 5:a + 8]), list(v[a + 8:a + 11])
            f.vbat_adc = v[a + 11]
        return unpack_full

    def unpack_frame(payload: bytes, f: SensorFrame) -> None:
        v = unpack(payload)
        f.t_us, f.adc = v[0], list(v[1:1 + n])
        f.enc_left, f.enc_right = v[1 + n], v[2 + n]
        i = 3 + n
        for _, name in _IMU_PARTS:
            if name in kept:
                setattr(f, name, list(v[i:i + 3]))
                i += 3
            else:
                setattr(f, name, [0, 0, 0])
        f.vbat_adc = v[i]
    return unpack_frame


ACTUATOR_STRUCT = struct.Struct("<hhB")    # duty_left, duty_right, flags (bit 0 brake)


def encode_actuator(cmd: ActuatorFrame) -> bytes:
    return ACTUATOR_STRUCT.pack(cmd.duty_left, cmd.duty_right, 1 if cmd.brake else 0)


# --------------------------------------------------------------------------- TELEMETRY
TELEMETRY_FIELDS = ("t_s", "h_m", "line_found", "crossing", "x_m", "y_m", "theta_rad", "s_m", "line_x_m",
                    "line_y_m", "v_base_mps", "u_line_mps", "v_target_left_mps", "v_target_right_mps",
                    "v_est_left_mps", "v_est_right_mps", "vbat_v", "stop_reason")
STOP_REASONS = ("", "line_lost", "map_end", "no_map")
_BOOLEAN = {"line_found", "crossing"}
_MASK = struct.Struct("<I")
_ALL = (1 << len(TELEMETRY_FIELDS)) - 1
_FULL = struct.Struct(f"<I{len(TELEMETRY_FIELDS)}f")
_F32 = struct.Struct("<f")
_TELEMETRY_VALUES = attrgetter(*TELEMETRY_FIELDS[:-1])


def encode_telemetry(tel: Telemetry) -> bytes:
    """All fields (mask + f32 each); a board may send any subset by its mask.

    Never fails: a value beyond float32's range is sent as ±inf (as C's ``(float)`` rounds it), one
    that is not a number at all, or a stop reason not in ``STOP_REASONS``, as NaN (the rig reads "?")."""
    values = _TELEMETRY_VALUES(tel)
    reason = STOP_REASONS.index(tel.stop_reason) if tel.stop_reason in STOP_REASONS else math.nan
    try:
        return _FULL.pack(_ALL, *values, reason)
    except (OverflowError, struct.error, TypeError, ValueError):
        return _FULL.pack(_ALL, *map(_saturated_f32, values), reason)


def _saturated_f32(value) -> float:
    try:
        value = float(value)
        _F32.pack(value)
    except OverflowError:                       # a float beyond float32, or an int beyond float
        return math.inf if value > 0 else -math.inf
    except (TypeError, ValueError, struct.error):
        return math.nan
    return value


def decode_telemetry(payload: bytes, tel: Telemetry) -> None:
    """Refill ``tel`` with the fields the mask names; the others keep their value."""
    (mask,) = _MASK.unpack_from(payload)
    values_of, names, booleans, stop = _LAYOUTS.get(mask) or _layout(mask)
    values = list(values_of.unpack_from(payload, _MASK.size))
    for i in booleans:
        values[i] = values[i] != 0.0
    if stop is not None:
        value = values[stop]
        values[stop] = STOP_REASONS[int(value)] if 0 <= value < len(STOP_REASONS) else "?"  # NaN: "?"
    deque(map(setattr, repeat(tel), names, values), 0)   # setattr of each, in order, in one C loop


_LAYOUTS: dict[int, tuple[struct.Struct, tuple[str, ...], tuple[int, ...], int | None]] = {}


def _layout(mask: int) -> tuple[struct.Struct, tuple[str, ...], tuple[int, ...], int | None]:
    """The values' struct, field names, indices of the booleans and of the stop reason of one mask
    (a board sends the same mask every step)."""
    names = tuple(name for bit, name in enumerate(TELEMETRY_FIELDS) if mask >> bit & 1)
    booleans = tuple(i for i, name in enumerate(names) if name in _BOOLEAN)
    stop = names.index("stop_reason") if "stop_reason" in names else None
    _LAYOUTS[mask] = layout = (struct.Struct(f"<{len(names)}f"), names, booleans, stop)
    return layout


# --------------------------------------------------------------------------- map dump
MAP_COLUMNS = ("t_s", "line_x", "line_y", "line_s", "line_k", "line_found", "robot_x", "robot_y",
               "robot_theta", "robot_s", "robot_k", "profile_s", "profile_k", "profile_v")
PROFILE_COLUMNS = frozenset(("profile_s", "profile_k", "profile_v"))
MAP_REQ_INFO, MAP_REQ_COLUMN = 0, 1
MAP_REQ_STRUCT = struct.Struct("<BBI")      # what (info | column), column index, first row
MAP_INFO_STRUCT = struct.Struct("<IIBBdd")  # rows, profile rows, value size (4|8), flags (bit 0 truncated), v_corner, l
MAP_DATA_HEAD = struct.Struct("<BIH")       # column index, first row, count; then count values
MAX_MAP_ROWS = 10_000_000                   # far beyond any board's memory: a larger count is a damaged reply


@dataclass(frozen=True)
class MapInfo:
    rows: int
    profile_rows: int
    value_size: int
    truncated: bool
    v_corner_mps: float
    offset_m: float

    def rows_of(self, column: str) -> int:
        return self.profile_rows if column in PROFILE_COLUMNS else self.rows

    def chunk_rows(self) -> int:
        return (MAX_PAYLOAD - MAP_DATA_HEAD.size) // self.value_size


def encode_map_info(dump: MapDump, value_size: int = 8) -> bytes:
    return MAP_INFO_STRUCT.pack(len(dump.robot_s), len(dump.profile_s), value_size, int(dump.truncated),
                                dump.v_corner_mps, dump.offset_m)


def decode_map_info(payload: bytes) -> MapInfo:
    rows, prows, size, flags, v_corner, offset = MAP_INFO_STRUCT.unpack(payload)
    if size not in (4, 8):
        raise ValueError(f"MAP_INFO value size {size} (must be 4 or 8)")
    if max(rows, prows) > MAX_MAP_ROWS:
        raise ValueError(f"MAP_INFO announces {max(rows, prows)} rows (at most {MAX_MAP_ROWS})")
    return MapInfo(rows, prows, size, bool(flags & 1), v_corner, offset)


def encode_map_data(dump: MapDump, column: int, start: int, value_size: int = 8) -> bytes:
    name = MAP_COLUMNS[column]
    values = np.asarray(getattr(dump, name), dtype="<f8" if value_size == 8 else "<f4")
    chunk = values[start:start + (MAX_PAYLOAD - MAP_DATA_HEAD.size) // value_size]
    return MAP_DATA_HEAD.pack(column, start, len(chunk)) + chunk.tobytes()


def decode_map_data(payload: bytes, value_size: int) -> tuple[int, int, np.ndarray]:
    column, start, count = MAP_DATA_HEAD.unpack_from(payload)
    values = np.frombuffer(payload, "<f8" if value_size == 8 else "<f4", count, MAP_DATA_HEAD.size)
    return column, start, values.astype(float)


# --------------------------------------------------------------------------- LOG, ERROR
def encode_text(code: int, text: str) -> bytes:
    return bytes((code,)) + text.encode()[:MAX_PAYLOAD - 1]


def decode_text(payload: bytes) -> tuple[int, str]:
    return (payload[0] if payload else 0), payload[1:].decode(errors="replace")
