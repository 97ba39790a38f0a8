"""``--target can:INTERFACE:CHANNEL``: the protocol cut into CAN frames, with python-can.

SocketCAN/vcan is not available on these machines (no kernel module), so the tests
use the python-can interfaces that work here: ``virtual`` (within one process, the
board in a thread) and ``udp_multicast`` (across processes on loopback, the board
in a ``hil emulate --can`` process).
"""

import json
import os
import subprocess
import threading
import time
from contextlib import contextmanager

import pytest
from support.ptys import HIL, process
from test_serial_target import SHORT, _judged, _link_verdict, _run

from hil.link.board import BoardServer
from hil.link.transport import CanTransport
from hil.targets.can import CAN_REPLY_ID, CAN_REQUEST_ID


@pytest.fixture(scope="module")
def short_ref():
    return _run(SHORT, "ref")


@contextmanager
def virtual_board(channel: str, fd: bool = False):
    """The reference firmware behind the protocol on a python-can ``virtual`` bus, in a thread."""
    board_bus = CanTransport("virtual", channel, tx_id=CAN_REPLY_ID, rx_id=CAN_REQUEST_ID, fd=fd)
    done = threading.Event()
    server = threading.Thread(target=BoardServer(board_bus).serve, args=(done.is_set,), daemon=True)
    server.start()
    try:
        yield
    finally:
        done.set()
        server.join(5)
        board_bus.close()


@pytest.mark.parametrize("fd", [False, True])
def test_a_scenario_over_a_virtual_can_bus_is_identical_to_ref(fd, short_ref):
    channel = f"hil-test-{os.getpid()}-{fd}"
    with virtual_board(channel, fd):
        wire = _run(SHORT, f"can:virtual:{channel}?timeout_ms=500" + ("&fd=on" if fd else ""))
    assert _link_verdict(wire).passed
    assert _judged(wire) == _judged(short_ref)


def test_realtime_mode_over_can_streams_at_the_wall_clock_and_measures_latency(tmp_path, capsys, monkeypatch):
    from hil import cli

    monkeypatch.setenv("COLUMNS", "200")  # the real-time line unwrapped (piped output is COLUMNS wide)

    channel = f"hil-test-{os.getpid()}-realtime"
    results = tmp_path / "r.json"
    with virtual_board(channel, fd=True):
        t0 = time.monotonic()
        code = cli.main(["run", str(SHORT), "--target", f"can:virtual:{channel}?fd=on&mode=realtime&timeout_ms=2000",
                         "--no-rerun", "--json", str(results)])
        wall = time.monotonic() - t0
    out = capsys.readouterr().out
    (run,) = json.loads(results.read_text())["runs"]
    assert code in (0, 1) and run["completed"] and wall >= 0.9 * run["timing"]["sim_time_s"]
    m = run["metrics"]
    assert 0 < m["link_median_ms"] < 100 and m["link_max_ms"] >= m["link_p99_ms"] >= m["link_median_ms"]
    assert m["link_replies"] > 0.5 * run["timing"]["steps"]
    assert f"{m['link_missed_deadlines']} missed deadlines, latency median {m['link_median_ms']:.2f} ms" in out


def test_a_scenario_over_udp_multicast_with_the_emulator_in_its_own_process(short_ref):
    group = f"239.74.{os.getpid() % 250}.{(os.getpid() // 250) % 250 + 1}"
    with process([*HIL, "emulate", "--can", f"udp_multicast:{group}"], ready="hil emulate:"):
        proc = subprocess.run([*HIL, "run", str(SHORT), "--target", f"can:udp_multicast:{group}?timeout_ms=500",
                               "--no-rerun"],
                              capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "target_link.faults" in proc.stdout and "PASS" in proc.stdout


def test_the_can_budget_refuses_classic_can_at_1_kHz():
    from hil.errors import HilError

    channel = f"hil-budget-{os.getpid()}"
    with virtual_board(channel), pytest.raises(HilError, match=r"\(CAN at 500000 bit/s\).*at most 429 Hz fit; "
                                                              r"the scenario runs at 1000 Hz"):
        _run(SHORT, f"can:virtual:{channel}?bitrate=500000&telemetry=off")


@pytest.mark.parametrize("target, message", [
    ("can:virtual", "expected can:INTERFACE:CHANNEL"),
    ("can:virtual:x?tx=0x900", "outside 0…0x7FF"),
    ("can:no-such-interface:x", "CAN bus can:no-such-interface:x:"),
])
def test_bad_can_targets_are_one_line_errors(target, message):
    proc = subprocess.run([*HIL, "run", str(SHORT), "--target", target, "--no-rerun"],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
