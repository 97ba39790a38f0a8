"""``hil bench`` against the board emulator on a pty, and ``hil ports``."""

import subprocess

from support.ptys import HIL, emulator, pty_pair
from test_serial_target import SHORT


def test_bench_reports_identity_latency_deadlines_budget_then_runs_the_scenario():
    with pty_pair() as (rig, board, _), emulator(board):
        proc = subprocess.run([*HIL, "bench", "--port", rig, "--rounds", "300", "--realtime-s", "0.5", str(SHORT)],
                              capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = proc.stdout
    assert "board    firmware_ref 0.1.0  build 0.1.0+" in out and "protocol 1" in out
    assert "round trips/s; median" in out and "(300 samples)" in out
    assert "realtime 1000 Hz for 0.5 s:" in out and "missed deadlines; latency median" in out
    assert "55 B down + 12 B up a cycle" in out and "at 115200 baud lockstep fits 171 Hz" in out
    assert "short[l=125mm,seed=1,serial:" in out and "PASS" in out


def test_bench_without_a_board_is_a_one_line_error():
    with pty_pair() as (rig, board, _):
        proc = subprocess.run([*HIL, "bench", "--port", rig, "--rounds", "10"], capture_output=True, text=True,
                              timeout=30)
    assert proc.returncode == 2 and "no reply to HELLO_REQ" in proc.stderr and "Traceback" not in proc.stderr
    proc = subprocess.run([*HIL, "bench", "--port", "/dev/no-such-port"], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2 and proc.stderr.strip() == (
        "hil: error: serial port /dev/no-such-port: [Errno 2] could not open port /dev/no-such-port: "
        "[Errno 2] No such file or directory: '/dev/no-such-port'")


def test_ports_lists_or_says_none():
    proc = subprocess.run([*HIL, "ports"], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0 and proc.stdout.strip()


def test_bench_over_can_with_the_emulator_in_its_own_process():
    import os

    from support.ptys import process

    group = f"239.76.{os.getpid() % 250}.1"
    with process([*HIL, "emulate", "--can", f"udp_multicast:{group}"], ready="hil emulate:"):
        proc = subprocess.run([*HIL, "bench", "--can", f"udp_multicast:{group}", "--rounds", "200",
                               "--realtime-s", "0.2", str(SHORT)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "board    firmware_ref" in proc.stdout and "(200 samples)" in proc.stdout
    assert "CAN at 1 Mbit/s fits 858 Hz" in proc.stdout and f"can:udp_multicast:{group}]  PASS" in proc.stdout
