"""The fast COBS paths of ``hil.link.framing`` give the bytes and the errors of the plain algorithm.

The reference below is the byte-by-block loop the framing module had before its hot paths were
tuned (regex runs over zeros, a walk that zeroes the codes in place); every input, valid or not,
must encode, decode and fail the same way.
"""

from __future__ import annotations

from binascii import crc_hqx

from hypothesis import given, settings
from hypothesis import strategies as st

from hil.link.framing import (
    MAX_PAYLOAD,
    Deframer,
    FrameError,
    cobs_decode,
    cobs_encode,
    decode_packet,
    encode_packet,
)


def ref_encode(data: bytes) -> bytes:
    out = bytearray()
    for block in data.split(b"\x00"):
        while len(block) >= 254:
            out.append(255)
            out += block[:254]
            block = block[254:]
        out.append(len(block) + 1)
        out += block
    return bytes(out)


def ref_decode(data: bytes) -> bytes:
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


def outcome(fn, data):
    try:
        return fn(data)
    except FrameError as err:
        return ("FrameError", str(err))


# bytes rich in what the fast paths branch on: zeros, runs of zeros, ones, 255s, long blocks
_BYTE = st.sampled_from([0, 0, 0, 1, 1, 2, 254, 255]) | st.integers(0, 255)
DATA = st.lists(_BYTE, max_size=600).map(bytes) | st.binary(max_size=600)
ZERO_RUNS = st.lists(st.tuples(st.integers(0, 12), st.binary(min_size=0, max_size=8)), max_size=40).map(
    lambda parts: b"".join(bytes(z) + b for z, b in parts))


@settings(max_examples=1500, deadline=None)
@given(DATA | ZERO_RUNS)
def test_encode_and_decode_match_the_plain_algorithm(data):
    encoded = cobs_encode(data)
    assert encoded == ref_encode(data)
    assert b"\x00" not in encoded
    assert cobs_decode(encoded) == data


@settings(max_examples=1500, deadline=None)
@given(DATA | ZERO_RUNS.map(ref_encode) | st.lists(st.sampled_from([1, 1, 1, 2, 3, 255, 0]), max_size=80).map(bytes))
def test_any_input_decodes_or_fails_as_the_plain_algorithm(data):
    assert outcome(cobs_decode, data) == outcome(ref_decode, data)


def ref_packet(msg_type: int, seq: int, payload: bytes) -> bytes:
    body = bytes((msg_type, seq & 0xFF, seq >> 8)) + payload
    crc = crc_hqx(body, 0xFFFF)
    return ref_encode(body + bytes((crc & 0xFF, crc >> 8))) + b"\x00"


@settings(max_examples=1500, deadline=None)
@given(st.integers(0, 255), st.integers(0, 0xFFFF), DATA.map(lambda b: b[:MAX_PAYLOAD]) | ZERO_RUNS)
def test_packets_are_the_plain_algorithm_s_bytes(msg_type, seq, payload):
    payload = payload[:MAX_PAYLOAD]
    packet = encode_packet(msg_type, seq, payload)
    assert packet == ref_packet(msg_type, seq, payload)
    assert decode_packet(packet[:-1]) == (msg_type, seq, payload)


@settings(max_examples=800, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 255), st.integers(0, 0xFFFF), ZERO_RUNS | st.binary(max_size=300)),
                max_size=6),
       st.lists(st.binary(max_size=12), max_size=4), st.lists(st.integers(1, 97), min_size=1, max_size=8))
def test_deframer_splits_any_chunking_alike(packets, garbage, cuts):
    stream = b"".join(encode_packet(t, s, p[:MAX_PAYLOAD]) + (garbage[i % len(garbage)] if garbage else b"")
                      for i, (t, s, p) in enumerate(packets))
    whole, pieces = Deframer(), Deframer()
    expected = whole.feed(stream)
    got, i, k = [], 0, 0
    while i < len(stream):
        got += pieces.feed(stream[i:i + cuts[k % len(cuts)]])
        i += cuts[k % len(cuts)]
        k += 1
    assert got == expected
    assert (pieces.bad_packets, pieces.last_error) == (whole.bad_packets, whole.last_error)
    for msg_type, seq, payload in packets:
        if not garbage:
            assert (msg_type, seq, payload[:MAX_PAYLOAD]) in expected
