"""``--target serial:PORT`` against a board emulator in its own process, over a socat pty pair.

Every test talks real bytes through real ptys to a real ``hil emulate`` process.
"""

import json
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from support.ptys import HIL, emulator, pty_pair

from hil.api import run_plan
from hil.runner import RunPlan
from hil.scenario_loader import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "tests/data/e2e/short.yaml"
DEFAULT = ROOT / "scenarios/default.yaml"
PATIENT = "?timeout_ms=500"  # a loaded CI machine may stall a reply past the 100 ms default


def _run(path: Path, target: str):
    loaded = load_scenario(path)
    return run_plan(RunPlan(loaded, loaded.scenario.robot.offsets_mm[0], loaded.scenario.run.seed_list[0], target))


def _judged(report) -> tuple[list, dict]:
    """Verdicts and metrics, without the link's own verdict."""
    verdicts = [v.as_dict() for v in report.verdicts if v.name != "target_link"]
    return verdicts, report.metrics


def _link_verdict(report):
    [verdict] = [v for v in report.verdicts if v.name == "target_link"]
    return verdict


@pytest.fixture(scope="module")
def short_ref():
    return _run(SHORT, "ref")


def test_default_scenario_over_a_pty_is_identical_to_ref():
    ref = _run(DEFAULT, "ref")
    with pty_pair() as (rig, board, _), emulator(board):
        wire = _run(DEFAULT, f"serial:{rig}{PATIENT}")
    assert _judged(wire) == _judged(ref)
    assert _link_verdict(wire).passed and wire.passed == ref.passed
    assert wire.outcome.identity == ref.outcome.identity  # name, version and build id from the board's HELLO
    for name in ("robot_x", "robot_y", "line_x", "line_s", "profile_v"):
        np.testing.assert_array_equal(getattr(wire.outcome.trace.maps["firmware"], name),
                                      getattr(ref.outcome.trace.maps["firmware"], name))
    np.testing.assert_array_equal(wire.outcome.trace.command["duty_left"], ref.outcome.trace.command["duty_left"])
    np.testing.assert_array_equal(wire.outcome.trace.truth["x"], ref.outcome.trace.truth["x"])
    assert wire.outcome.link_summary["frames"] == len(ref.outcome.trace.truth["x"])


@pytest.mark.parametrize("fault, kind, frame", [("drop@700", "timeout", 700), ("crc@700", "corrupt", 700),
                                                ("garbage@700", "corrupt", 700),
                                                ("dup@700", "duplicate", 701),  # seen while awaiting the next
                                                ("delay@700:700", "timeout", 700)])
def test_a_recoverable_fault_fails_the_link_verdict_with_its_frame_and_the_run_stays_deterministic(
        fault, kind, frame, short_ref):
    with pty_pair() as (rig, board, _), emulator(board, "--fault", fault):
        wire = _run(SHORT, f"serial:{rig}{PATIENT}")
    verdict = _link_verdict(wire)
    assert not verdict.passed and verdict.value >= 1
    assert verdict.detail.startswith(f"{kind} at frame {frame} (")  # SENSOR number, calibration frames included
    assert verdict.where_t_s is not None
    assert _judged(wire) == _judged(short_ref)  # the resend got the cached reply: the firmware stepped once
    for name in ("h_m", "x_m", "s_m", "v_est_left_mps"):  # and no stale telemetry (it travels as float32)
        np.testing.assert_allclose(wire.outcome.trace.telemetry[name], short_ref.outcome.trace.telemetry[name],
                                   rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("fault, message", [
    ("reset@900", "board reset at frame 900"),
    ("silent@900", "no reply to SENSOR at frame 900"),
    ("exit@900", "no reply to SENSOR at frame 900"),  # the emulator is gone, socat keeps the pty
])
def test_a_fatal_fault_ends_the_run_as_failed_with_its_frame_and_time(fault, message):
    with pty_pair() as (rig, board, _), emulator(board, "--fault", fault):
        t0 = time.monotonic()
        wire = _run(SHORT, f"serial:{rig}")
        assert time.monotonic() - t0 < 10
    assert not wire.passed
    verdict = _link_verdict(wire)
    assert not verdict.passed and message in verdict.detail and "t = 0.899 s" in verdict.detail
    assert wire.outcome.laps[-1].stop_reason == "target_error"
    assert len(wire.outcome.trace.truth["x"]) == 899  # what ran before the fault is kept


def test_the_port_disappearing_mid_run_is_a_clear_failure():
    with pty_pair() as (rig, board, socat), emulator(board, "--fault", "delay@600:30000"):
        import threading
        threading.Timer(3.0, socat.kill).start()  # during the board's pause at frame 600: the "cable" is pulled
        wire = _run(SHORT, f"serial:{rig}?timeout_ms=20000")
    verdict = _link_verdict(wire)
    assert not verdict.passed and f"serial port {rig}" in verdict.detail and "at frame 600" in verdict.detail


def test_hil_run_over_serial_exits_1_on_a_fault_and_still_writes_the_results(tmp_path):
    out = tmp_path / "results.json"
    with pty_pair() as (rig, board, _), emulator(board, "--fault", "reset@500"):
        proc = subprocess.run([*HIL, "run", str(SHORT), "--target", f"serial:{rig}", "--no-rerun",
                               "--json", str(out)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1, proc.stderr
    assert "board reset at frame 500" in " ".join(proc.stdout.split()) and "Traceback" not in proc.stdout + proc.stderr
    [record] = json.loads(out.read_text())["runs"]
    assert record["target"] == f"serial:{rig}" and not record["passed"]
    assert any(spec["name"] == "target_link" and "board reset" in spec["detail"] for spec in record["specs"])


@pytest.mark.parametrize("target, message", [
    ("serial:/dev/no-such-port", "serial port /dev/no-such-port:"),
    ("serial:", "no port given"),
    ("serial:/dev/null?speed=9600", "unknown option 'speed'"),
    ("serial:/dev/null?baud=fast", "baud='fast' is not a number"),
    ("serial:/dev/null?mode=turbo", "mode='turbo' must be lockstep or realtime"),
    ("serial:/dev/null?timeout_ms=0", "option timeout_ms=0 is outside (0, 60000]"),
    ("serial:/dev/null?timeout_ms=nan", "option timeout_ms=nan is outside"),
    ("serial:/dev/null?timeout_ms=1e300", "option timeout_ms=1e300 is outside"),
    ("serial:/dev/null?baud=0", "option baud=0 is outside [50, 1e+08]"),
    ("serial:/dev/null?retries=1&retries=5", "option 'retries' given twice"),
    ("serial:loop://", "HELLO_REQ is no answer to HELLO_REQ"),  # a loopback echoes the rig's own request
])
def test_bad_serial_targets_are_one_line_errors(target, message):
    proc = subprocess.run([*HIL, "run", str(SHORT), "--target", target, "--no-rerun"],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_a_board_that_never_answers_is_an_error_not_a_hang():
    with pty_pair() as (rig, board, _):  # nothing on the board's end
        proc = subprocess.run([*HIL, "run", str(SHORT), "--target", f"serial:{rig}?timeout_ms=50", "--no-rerun"],
                              capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert "no reply to HELLO_REQ" in proc.stderr and "no board answered" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_the_link_budget_refuses_a_rate_the_baud_cannot_carry():
    for options, fits in (("baud=115200&telemetry=off", 171), ("baud=115200", 76)):
        with pty_pair() as (rig, board, _), emulator(board):
            proc = subprocess.run([*HIL, "run", str(SHORT), "--target", f"serial:{rig}?{options}", "--no-rerun"],
                                  capture_output=True, text=True, timeout=30)
        assert proc.returncode == 2
        assert f"at most {fits} Hz fit; the scenario runs at 1000 Hz" in proc.stderr, proc.stderr


def test_realtime_mode_holds_the_command_and_measures_latency(short_ref):
    with pty_pair() as (rig, board, _), emulator(board):
        t0 = time.monotonic()
        wire = _run(SHORT, f"serial:{rig}?mode=realtime&timeout_ms=2000")
        wall = time.monotonic() - t0
    stats = wire.outcome.link_summary["realtime"]
    simulated = wire.outcome.laps[-1].t_end_s
    assert wall >= 0.9 * simulated  # paced by the wall clock
    assert stats["replies"] > 0.5 * wire.outcome.link_summary["frames"]  # a slow board misses, it's measured
    assert 0 < stats["median_ms"] < 100 and stats["max_ms"] >= stats["p99_ms"] >= stats["median_ms"]
    assert wire.metrics["link_missed_deadlines"] == stats["missed_deadlines"]
    assert wire.outcome.completed


def test_pacing_makes_a_pty_carry_only_what_the_baud_rate_carries():
    """At 115 200 baud a 67 B lockstep cycle takes 5.8 ms: at most 172 round trips a second."""
    from device_models.frames import SensorFrame
    from firmware_ref.config import FirmwareConfig
    from hil.link import messages as m
    from hil.link.client import BoardLink
    from hil.link.transport import SerialTransport

    with pty_pair() as (rig, board, _), emulator(board, "--baud", "115200", "--pace"):
        link = BoardLink(SerialTransport(rig, 115200, pace=True))
        link.hello()
        link.configure(m.config_values(FirmwareConfig()) | {m.LINK_PREFIX + "telemetry": 0.0})
        frame = SensorFrame(10)
        t0 = time.perf_counter()
        for k in range(60):
            frame.t_us = k * 1000
            link.step(frame)
        rate = 60 / (time.perf_counter() - t0)
        link.close()
    assert rate <= 172  # unpaced, the same pty carries ~8000 a second (a busy machine only lowers the rate)


@pytest.mark.parametrize("args, message", [
    (["--port", "/dev/no-such-port"], "serial port /dev/no-such-port:"),
    (["--port", "/dev/null", "--fault", "explode@10"], "--fault 'explode@10': expected KIND@FRAME"),
    (["--port", "/dev/null", "--fault", "drop@0"], "FRAME ≥ 1"),
    (["--port", "/dev/null", "--fault", "delay@5:soon"], "the delay must be a number"),
])
def test_bad_emulator_arguments_are_one_line_errors(args, message):
    proc = subprocess.run([*HIL, "emulate", *args], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_a_board_that_goes_silent_in_realtime_mode_is_a_failure_not_a_held_command():
    with pty_pair() as (rig, board, _), emulator(board, "--fault", "silent@800"):
        wire = _run(SHORT, f"serial:{rig}?mode=realtime&timeout_ms=100")
    verdict = _link_verdict(wire)
    # found silent while streaming, or (on a loaded machine, when the held command took the robot off the
    # line first) at the next mode change: a failure either way, never a run on a held command
    assert not verdict.passed and "the board stopped answering" in verdict.detail
    assert "in real-time mode" in verdict.detail or "no reply to MODE" in verdict.detail, verdict.detail
    assert wire.outcome.laps[-1].stop_reason == "target_error" or "no reply to MODE" in verdict.detail
