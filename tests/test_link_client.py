"""The rig's and the board's side of a link against crafted bytes: damage is a clear failure, never a traceback."""

import struct

import pytest

from hil.link import messages as m
from hil.link.board import BoardServer
from hil.link.client import BoardLink
from hil.link.framing import Deframer, encode_packet
from hil.targets.base import TargetError


class Scripted:
    """A transport that answers each write with the next scripted chunks of bytes."""

    name = "scripted"

    def __init__(self, *replies: list[bytes]) -> None:
        self.replies, self.pending, self.writes = list(replies), [], []

    def write(self, data: bytes) -> None:
        self.writes.append(data)
        if self.replies:
            self.pending += self.replies.pop(0)

    def read(self, timeout_s: float) -> bytes:
        return self.pending.pop(0) if self.pending else b""

    def close(self) -> None:
        pass


def hello(seq: int = 1, **fields) -> bytes:
    return encode_packet(m.HELLO, seq, m.encode_hello(m.Hello("b", "1", "x", **fields)))


@pytest.mark.parametrize("payload, message", [
    (b"\x01\x01\x0a", "malformed HELLO"),
    (b"\x02", "board speaks protocol version 2"),
])
def test_a_damaged_or_foreign_hello_is_a_target_error(payload, message):
    link = BoardLink(Scripted([encode_packet(m.HELLO, 1, payload)]), timeout_s=0.01)
    with pytest.raises(TargetError, match=message):
        link.hello()


def test_damaged_replies_with_valid_crcs_are_target_errors():
    link = BoardLink(Scripted([hello()]), timeout_s=0.01)
    link.hello()
    link.transport.replies = [[encode_packet(m.MAP_INFO, 2, struct.pack("<IIBBdd", 2**32 - 1, 0, 8, 0, 1.0, 0.1))]]
    with pytest.raises(TargetError, match=r"malformed MAP_INFO .* \(at most 10000000\)"):
        link.download_map()
    link.transport.replies = [[encode_packet(m.ACTUATOR, 3, b"\x01\x02")]]
    from device_models.frames import SensorFrame
    with pytest.raises(TargetError, match="malformed ACTUATOR at frame 1 .*2 B, expected 5"):
        link.step(SensorFrame(10))
    lying = struct.pack("<I", 0b111) + struct.pack("<f", 0.5)  # three fields announced, one sent
    link.transport.replies = [[encode_packet(m.TELEMETRY, 4, lying), encode_packet(m.ACTUATOR, 4, bytes(5))]]
    with pytest.raises(TargetError, match="malformed TELEMETRY"):
        link.step(SensorFrame(10))


def test_a_burst_of_noise_costs_one_resend_not_every_retry():
    noise = [b"\x07\x07\x00", b"\x09\x00", b"\x05\x05\x05\x00", b"\x03\x00", b"\x11\x00"]
    transport = Scripted([hello(1)], noise + [hello(2)])
    link = BoardLink(transport, timeout_s=0.05, retries=1)
    link.hello()  # first contact (its losses would be a board booting, test above)
    assert link.hello().name == "b"
    assert len(transport.writes) == 3 and [e.kind for e in link.events] == ["corrupt"]


def test_the_emulator_answers_a_malformed_request_with_error_and_keeps_serving():
    sent = []

    class Pipe:
        name = "pipe"

        def __init__(self, chunks):
            self.chunks = chunks

        def read(self, timeout_s):
            return self.chunks.pop(0) if self.chunks else b""

        def write(self, data):
            sent.append(data)

        def close(self):
            pass

    requests = [encode_packet(m.SENSOR, 1, b"short"), encode_packet(m.MAP_REQ, 2, b"\x00"),
                encode_packet(m.CONFIG, 3, b"\x01\x05ab"), encode_packet(m.HELLO_REQ, 4)]
    server = BoardServer(Pipe(list(requests)))
    calls = iter(range(10))
    server.serve(lambda: next(calls) >= len(requests))
    replies = Deframer().feed(b"".join(sent))
    assert [(kind, seq) for kind, seq, _ in replies] == [(m.ERROR, 1), (m.ERROR, 2), (m.ERROR, 3), (m.HELLO, 4)]


def test_resends_before_the_first_hello_are_not_link_faults():
    """A board still booting loses the first HELLO_REQs: counted apart, not as faults; later ones are faults."""
    link = BoardLink(Scripted([], [], [hello(1)], [], [hello(2)]), timeout_s=0.01)
    assert link.hello().name == "b"
    assert (link.handshake_resends, link.event_count, link.events) == (2, 0, [])
    link.hello()  # the board has answered before: a lost reply now is the link's fault
    assert link.handshake_resends == 2 and link.event_count == 1 and link.events[0].kind == "timeout"
