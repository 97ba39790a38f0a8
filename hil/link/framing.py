"""Packets on a byte stream: ``COBS(type u8 · seq u16 · payload · crc16) · 0x00``.

The zero byte ends every packet, so a receiver resynchronises at the next zero
after garbage or a lost byte. CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, as
``binascii.crc_hqx``) covers type, seq and payload and is sent little-endian.
"""

from __future__ import annotations

import re
from binascii import crc_hqx

MAX_PAYLOAD = 1024           # bytes; a board needs one such buffer each way
HEADER_SIZE = 3              # type u8, seq u16 (little-endian)
CRC_SIZE = 2
DELIMITER = b"\x00"
MAX_ENCODED = HEADER_SIZE + MAX_PAYLOAD + CRC_SIZE + (HEADER_SIZE + MAX_PAYLOAD + CRC_SIZE) // 254 + 1


class FrameError(ValueError):
    """A packet between two delimiters that is not a valid packet."""


def crc16(data: bytes) -> int:
    return crc_hqx(data, 0xFFFF)


def cobs_encode(data: bytes) -> bytes:
    """Consistent Overhead Byte Stuffing: ``data`` without any zero byte, +1 byte per 254."""
    if len(data) < 254:  # no block of 254: the hot path (every packet but long CONFIG and MAP_DATA)
        return bytes(_stuff_short(data))
    out = bytearray()
    for block in data.split(b"\x00"):
        while len(block) >= 254:
            out.append(255)
            out += block[:254]
            block = block[254:]
        out.append(len(block) + 1)
        out += block
    return bytes(out)


_ZERO_TO_ONE = bytes((1,)) + bytes(range(1, 256))
_ZEROS_AT = re.compile(b"\x00*").match
_ONE_RUNS = re.compile(b"\x01+")
_MANY_ONES = b"\x01" * 8


def _stuff_short(data: bytes) -> bytearray:
    """``cobs_encode`` of fewer than 254 bytes, as a bytearray. Where zeros are many (a frame of zero
    readings, zero floats: a Python step per zero would cost 4-8 µs), every zero becomes a code of 1
    (a zero follows at once) and only the code before each block of other bytes is set, a run of
    zeros skipped by one regex match; where they are few, a split visits each block."""
    if data.count(0) < 24:
        out = bytearray()
        for block in data.split(b"\x00"):
            out.append(len(block) + 1)
            out += block
        return out
    out = bytearray(b"\x01")
    out += data.translate(_ZERO_TO_ONE)
    find, n = data.find, len(data)
    i = _ZEROS_AT(data, 0).end()  # type: ignore[union-attr]  # x00* always matches; out[i]: code of data[i:]
    while i < n:
        end = find(0, i)
        if end < 0:
            out[i] = n - i + 1
            break
        out[i] = end - i + 1
        i = _ZEROS_AT(data, end).end()  # type: ignore[union-attr]  # always matches
    return out


def cobs_decode(data: bytes) -> bytes:
    out = _zero_codes(data)
    if out is None:
        return _unstuff(data)
    del out[:1]
    return bytes(out)


def _zero_codes(data: bytes) -> bytearray | None:
    """``data`` with each code replaced by the zero it stands for (the first one too, a leading zero
    that is not data), or ``None`` where a code is 0 or 255 (``_unstuff`` decodes those)."""
    n = len(data)
    out = bytearray(data)
    i = 0
    if _MANY_ONES in data:   # many zeros in a row: a run of 1 codes is zeroed at once
        match = _ONE_RUNS.match
        while i < n:
            code = data[i]
            if code == 1:
                end = match(data, i).end()  # type: ignore[union-attr]  # data[i] is 1
                out[i:end] = bytes(end - i)
                i = end
                continue
            if code == 0 or code == 255:
                return None
            out[i] = 0
            i += code
    else:
        while i < n:
            code = data[i]
            if code == 0 or code == 255:
                return None
            out[i] = 0
            i += code
    if i > n:
        raise FrameError("bad COBS code")
    return out


def _unstuff(data: bytes) -> bytes:
    """``cobs_decode`` of any input, codes of 255 (blocks of 254 bytes, no zero after them) included."""
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        code = data[i]
        end = i + code
        if code == 0 or end > n:
            raise FrameError("bad COBS code")
        out += data[i + 1:end]
        i = end
        if code != 255 and i < n:
            out.append(0)
    return bytes(out)


def encode_packet(msg_type: int, seq: int, payload: bytes = b"") -> bytes:
    """One packet, delimiter included, ready to write."""
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f"payload of {len(payload)} B exceeds {MAX_PAYLOAD} B")
    body = bytes((msg_type, seq & 0xFF, seq >> 8)) + payload
    crc = crc_hqx(body, 0xFFFF)
    body += bytes((crc & 0xFF, crc >> 8))
    if len(body) < 254:
        out = _stuff_short(body)
        out.append(0)
        return bytes(out)
    return cobs_encode(body) + DELIMITER


def decode_packet(encoded: bytes) -> tuple[int, int, bytes]:
    """``(type, seq, payload)`` of one packet without its delimiter."""
    out = _zero_codes(encoded)
    if out is not None and HEADER_SIZE + CRC_SIZE < len(out) <= HEADER_SIZE + MAX_PAYLOAD + CRC_SIZE + 1:
        # the hot path: the body is out[1:], checked and read in place
        if crc_hqx(out[1:-CRC_SIZE], 0xFFFF) != out[-2] | out[-1] << 8:
            raise FrameError("CRC mismatch")
        return out[1], out[2] | out[3] << 8, bytes(out[1 + HEADER_SIZE:-CRC_SIZE])
    body = cobs_decode(encoded)
    if not HEADER_SIZE + CRC_SIZE <= len(body) <= HEADER_SIZE + MAX_PAYLOAD + CRC_SIZE:
        raise FrameError(f"packet of {len(body)} B is too short or too long")
    if crc_hqx(body[:-CRC_SIZE], 0xFFFF) != body[-2] | body[-1] << 8:
        raise FrameError("CRC mismatch")
    return body[0], body[1] | body[2] << 8, body[HEADER_SIZE:-CRC_SIZE]


class Deframer:
    """Splits a byte stream into packets; bad packets are counted and skipped."""

    def __init__(self) -> None:
        self._pending = b""
        self.bad_packets = 0     # failed COBS/CRC/length checks
        self.last_error = ""

    def feed(self, data: bytes) -> list[tuple[int, int, bytes]]:
        """The complete, valid packets that ``data`` finishes, in order."""
        parts = (self._pending + data if self._pending else data).split(DELIMITER)
        self._pending = parts.pop()
        if len(self._pending) > MAX_ENCODED:  # no delimiter for too long: garbage
            self._pending = b""
            self._reject("no delimiter within the longest packet")
        packets = []
        for part in parts:
            if not part:
                continue
            try:
                packets.append(decode_packet(part))
            except FrameError as err:
                self._reject(str(err))
        return packets

    def _reject(self, why: str) -> None:
        self.bad_packets += 1
        self.last_error = why
