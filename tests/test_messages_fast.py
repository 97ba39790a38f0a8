"""The hot-path codecs of ``hil.link.messages`` fill frames and telemetry as the plain loops did.

The references below are the per-field loops the module had before its decoders were tuned
(one ``setattr`` per field in a Python loop, the IMU parts in a loop); any payload, valid or not,
must give the same values, in the same fields, or the same error.
"""

from __future__ import annotations

import math
import struct

from hypothesis import given, settings
from hypothesis import strategies as st

from device_models.frames import SensorFrame
from firmware_ref.interface import Telemetry
from hil.link import messages as m


def ref_decode_telemetry(payload: bytes, tel: Telemetry) -> None:
    (mask,) = struct.unpack_from("<I", payload)
    names = tuple(name for bit, name in enumerate(m.TELEMETRY_FIELDS) if mask >> bit & 1)
    for name, value in zip(names, struct.unpack_from(f"<{len(names)}f", payload, 4)):
        if name == "stop_reason":
            value = m.STOP_REASONS[int(value)] if 0 <= value < len(m.STOP_REASONS) else "?"
        elif name in ("line_found", "crossing"):
            value = value != 0.0
        setattr(tel, name, value)


def ref_unpack(n: int, omit: int, payload: bytes, f: SensorFrame) -> None:
    v = m.sensor_struct(n, omit).unpack(payload)
    f.t_us, f.adc = v[0], list(v[1:1 + n])
    f.enc_left, f.enc_right = v[1 + n], v[2 + n]
    i = 3 + n
    for bit, name in ((m.OMIT_GYRO, "gyro"), (m.OMIT_ACCEL, "accel"), (m.OMIT_MAG, "mag")):
        if not omit & bit:
            setattr(f, name, list(v[i:i + 3]))
            i += 3
        else:
            setattr(f, name, [0, 0, 0])
    f.vbat_adc = v[i]


def state(obj, slots) -> tuple:
    return tuple(repr(getattr(obj, name)) for name in slots)


def outcome(fn, *args) -> str | None:
    try:
        fn(*args)
    except Exception as err:  # the same exception type and text
        return f"{type(err).__name__}: {err}"
    return None


_F32 = st.sampled_from([0.0, 1.0, 2.0, 2.5, 3.0, 3.99, 4.0, -1.0, math.nan, math.inf, -math.inf]) | st.floats(
    width=32, allow_nan=True, allow_infinity=True)


@settings(max_examples=1500, deadline=None)
@given(st.integers(0, 2**32 - 1) | st.sampled_from([(1 << 18) - 1, 1 << 17, (1 << 17) | 0b1100]), st.data())
def test_telemetry_decodes_as_the_plain_loop(mask, data):
    count = bin(mask & ((1 << len(m.TELEMETRY_FIELDS)) - 1)).count("1")
    values = data.draw(st.lists(_F32, min_size=count, max_size=count))
    payload = struct.pack(f"<I{count}f", mask, *values)
    payload = payload[:data.draw(st.integers(0, len(payload)))] if data.draw(st.booleans()) else payload
    got, want = Telemetry(), Telemetry()
    assert outcome(m.decode_telemetry, payload, got) == outcome(ref_decode_telemetry, payload, want)
    assert state(got, Telemetry.__slots__) == state(want, Telemetry.__slots__)


@settings(max_examples=1500, deadline=None)
@given(st.integers(1, 16), st.integers(0, 7), st.data())
def test_sensor_frames_unpack_as_the_plain_loop(n, omit, data):
    size = m.sensor_struct(n, omit).size
    payload = data.draw(st.binary(min_size=size, max_size=size) | st.binary(max_size=size + 2))
    got, want = SensorFrame(n), SensorFrame(n)
    unpack = m.sensor_unpacker(n, omit)
    assert outcome(unpack, payload, got) == outcome(ref_unpack, n, omit, payload, want)
    assert state(got, SensorFrame.__slots__) == state(want, SensorFrame.__slots__)
