"""Processor-in-the-loop: the C controller on an emulated STM32F405 (QEMU netduinoplus2),
driven by ``--target qemu`` (hil/targets/qemu.py, docs/qemu.md) over either channel: its USART1
(``channel=usart``) or semihosting on QEMU's stdin/stdout (``channel=semihost``). The tests that
are about the rig's handling of QEMU run on both.

Needs qemu-system-arm and gcc-arm-none-eabi (CI's .ci/run installs both). Each QEMU run
here is short: the 1.7 m course (~5 200 control steps) takes 8–60 s through QEMU's UART (the
machine's load decides), 1.5–3 s over semihosting.
"""

from __future__ import annotations

import json
import os
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from test_c_controller import CLOSED_LOOP_TOL, CControllerTarget, build_host, load_library, recorded_frames

from hil.errors import HilError
from hil.runner import execute, expand_runs
from hil.scenario_loader import load_scenario
from hil.targets import make_target
from hil.targets.base import TargetError
from hil.targets.qemu import MACHINE, QEMU, QemuProcess, QemuTarget, describe_step_cost, parse_step_cost

ROOT = Path(__file__).resolve().parent.parent
SHORT = ROOT / "tests" / "data" / "qemu" / "short.yaml"
SILENT_AFTER = 500
CRASH_AFTER = 300
CLI_TIMEOUT_S = 180
CHANNELS = ("usart", "semihost")

pytestmark = pytest.mark.skipif(
    shutil.which(QEMU) is None or shutil.which("arm-none-eabi-gcc") is None,
    reason="qemu-system-arm or gcc-arm-none-eabi not installed (CI installs them: .ci/run)")


@pytest.fixture(scope="module")
def builds(tmp_path_factory) -> dict[str, Path]:
    """The board built into tmp folders: as shipped, hanging after SILENT_AFTER frames, and
    executing an undefined instruction (a HardFault) after CRASH_AFTER frames; each for USART1
    (``board``, …) and for semihosting (``board/semihost``, …)."""
    from hil.commands.firmware import build

    normal = build(tmp_path_factory.mktemp("fw"), "qemu")
    silent = build(tmp_path_factory.mktemp("fw-silent"), "qemu", {"LF_FAULT_SILENT_AFTER": SILENT_AFTER})
    crash = build(tmp_path_factory.mktemp("fw-crash"), "qemu", {"LF_FAULT_CRASH_AFTER": CRASH_AFTER})
    elfs = {"board": normal[0], "echo": normal[1], "silent": silent[0], "crash": crash[0]}
    elfs.update({f"{name}/semihost": elf.with_name(elf.stem + "_semihost.elf") for name, elf in list(elfs.items())})
    assert all(elf.is_file() for elf in elfs.values())
    return elfs


def elf_and_spec(builds, name: str, channel: str, options: str = "") -> tuple[Path, str]:
    """The ELF of build ``name`` for ``channel`` and its ``--target qemu:…`` text."""
    elf = builds[name if channel == "usart" else f"{name}/semihost"]
    return elf, f"{elf}?channel={channel}" + (f"&{options}" if options else "")


def hil(*args) -> tuple[subprocess.CompletedProcess, float]:
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "hil.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=CLI_TIMEOUT_S, env=dict(os.environ, COLUMNS="200"), cwd=ROOT)
    return done, time.perf_counter() - t0


def test_echo_firmware_boots_and_echoes(builds):
    """Smoke test: the bare-metal echo ELF boots on netduinoplus2 and echoes USART1 over a FIFO pair."""
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "uart"
        for end in ("in", "out"):
            os.mkfifo(f"{path}.{end}")
        proc = subprocess.Popen([QEMU, "-M", MACHINE, "-nographic", "-monitor", "none", "-nodefaults",
                                 "-chardev", f"pipe,id=s0,path={path}", "-serial", "chardev:s0",
                                 "-kernel", str(builds["echo"])], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        w, r = os.open(f"{path}.in", os.O_RDWR), os.open(f"{path}.out", os.O_RDWR)
        try:
            got, msg, deadline = b"", bytes(range(1, 61)), time.monotonic() + 10
            while b"\x55" not in got:           # bytes before the USART is enabled are dropped
                assert time.monotonic() < deadline, "no echo within 10 s"
                os.write(w, b"\x55")
                if select.select([r], [], [], 0.1)[0]:
                    got += os.read(r, 100)
            while select.select([r], [], [], 0.05)[0]:
                os.read(r, 100)
            os.write(w, msg)
            got = b""
            while len(got) < len(msg) and select.select([r], [], [], 2)[0]:
                got += os.read(r, 100)
            assert got == msg
        finally:
            os.close(w)
            os.close(r)
            proc.kill()
            proc.wait(5)


def test_semihost_echo_takes_any_chunking(builds):
    """The semihosting echo ELF over QEMU's stdin/stdout: bytes written in chunks of any size
    (one byte, a frame, several frames at once) come back whole and in order, whatever chunks
    the firmware's SYS_READ returns; closing the stream ends the firmware (QEMU exits 0)."""
    qemu = QemuProcess(builds["echo/semihost"], "pipe", channel="semihost", wait_for_board=False)
    port = qemu.transport
    try:
        sent = bytes(range(256)) * 12
        got, k = b"", 0
        for size in (1, 2, 43, 1, 300, 7, 1024, 1, 255, 1):
            port.write(sent[k:k + size])
            k += size
        while len(got) < k:
            data = port.read(5.0)
            assert data, f"echo stopped after {len(got)} of {k} bytes"
            got += data
        assert got == sent[:k]
    finally:
        qemu.stop()
    assert qemu.proc.returncode == 0


@pytest.mark.parametrize("channel", CHANNELS)
def test_run_on_qemu_matches_ref(tmp_path, channel):
    """``hil run`` on ``--target qemu`` (the default ELF, built on demand) over each channel: the
    verdicts of ``--target ref``, a clean link, metrics within the float32-vs-float64 tolerance.
    (2 s per reply: a loaded CI machine must not turn a scheduling stall into a link fault.)"""
    results = {}
    for name, target in (("ref", "ref"), ("qemu", f"qemu:?timeout_ms=2000&channel={channel}")):
        done, _ = hil("run", SHORT, "--target", target, "--no-rerun", "--json", tmp_path / f"{name}.json")
        assert done.returncode == 0, done.stdout[-3000:] + done.stderr
        results[name] = json.loads((tmp_path / f"{name}.json").read_text())["runs"][0]
    ref, qemu = results["ref"], results["qemu"]
    assert qemu["firmware"]["name"] == "lf_controller_c"
    assert qemu["firmware"]["build_id"].endswith("-f405sh" if channel == "semihost" else "-f405")
    specs = {(s["name"], s["measurement"]): s["passed"] for s in qemu["specs"]}
    assert specs.pop(("target_link", "faults")) is True
    assert specs == {(s["name"], s["measurement"]): s["passed"] for s in ref["specs"]}
    assert [lap["completed"] for lap in qemu["laps"]] == [True, True]
    for name, (abs_tol, rel_tol) in CLOSED_LOOP_TOL.items():
        a, b = ref["metrics"][name], qemu["metrics"][name]
        assert abs(a - b) <= abs_tol + rel_tol * abs(a), (name, a, b)


@pytest.mark.parametrize("channel", CHANNELS)
def test_qemu_is_bit_identical_to_the_host_build(builds, tmp_path, channel):
    """The same C on the Cortex-M4 (QEMU, over each channel) and on the host (ctypes): identical
    commands for the same frames — calibration and 1 000 steps of a mapping lap, open loop. Only
    x, y (and the line points) may differ, by an ulp of newlib's vs glibc's cosf/sinf."""
    config, frames = recorded_frames()
    frames = frames[:1200]
    host = CControllerTarget(load_library(build_host(tmp_path)))
    qemu = QemuTarget(elf_and_spec(builds, "board", channel)[1])
    try:
        assert qemu.open(config).name == host.open(config).name
        worst = 0.0
        for k, frame in enumerate(frames):
            if k in (0, 200):
                mode = "calibrate" if k == 0 else "mapping"
                host.set_mode(mode)
                qemu.set_mode(mode)
            a, b = host.step(frame), qemu.step(frame)
            assert (a.duty_left, a.duty_right, a.brake) == (b.duty_left, b.duty_right, b.brake), f"step {k}"
            for name in ("h_m", "theta_rad", "s_m", "v_est_left_mps", "v_est_right_mps", "u_line_mps"):
                assert getattr(host.telemetry, name) == getattr(qemu.telemetry, name), f"step {k}: {name}"
            worst = max(worst, abs(host.telemetry.x_m - qemu.telemetry.x_m),
                        abs(host.telemetry.y_m - qemu.telemetry.y_m))
        assert worst <= 1e-6
        a, b = host.export_map(), qemu.export_map()
        assert len(a) == len(b) > 50 and np.array_equal(a.t_s, b.t_s) and np.array_equal(a.robot_s, b.robot_s)
        assert np.max(np.abs(a.line_x - b.line_x)) <= 1e-6
    finally:
        qemu.close()


@pytest.mark.parametrize("channel", CHANNELS)
def test_silent_firmware_fails_clearly(builds, channel):
    """A firmware built to stop answering after 500 frames: the run fails at frame 501 with
    the reason, in seconds, and QEMU is gone afterwards."""
    elf, spec = elf_and_spec(builds, "silent", channel, "timeout_ms=200&retries=2")
    done, wall = hil("run", SHORT, "--target", f"qemu:{spec}", "--no-rerun")
    assert done.returncode == 1, done.stdout[-2000:] + done.stderr
    assert "no reply to SENSOR at frame 501" in done.stdout and "stopped answering" in done.stdout
    assert "FAIL" in done.stdout and wall < 60
    assert not _qemu_running(elf)


@pytest.mark.parametrize("channel", CHANNELS)
def test_qemu_exit_mid_run_is_reported_at_once(builds, channel):
    """QEMU dies mid-run (here: killed): the next step fails at once, naming QEMU."""
    config, frames = recorded_frames(n_cal=20)
    target = QemuTarget(elf_and_spec(builds, "board", channel)[1])
    try:
        target.open(config)
        target.set_mode("calibrate")
        for frame in frames[:10]:
            target.step(frame)
        proc = target.qemu.proc
        os.kill(proc.pid, signal.SIGKILL)
        with pytest.raises(TargetError, match="QEMU exited with code -9"):
            target.step(frames[10])
        assert target.link.event_count == 0     # seen at once, not after a timeout and resends
    finally:
        target.close()
    assert proc.poll() is not None and target.qemu is None


@pytest.mark.parametrize("channel", CHANNELS)
def test_firmware_hardfault_is_reported_at_once(builds, channel):
    """The firmware faults (undefined instruction → HardFault handler → semihosting exit 86):
    the frame it never answers fails at once with the reason, not after the timeouts."""
    config, frames = recorded_frames(n_cal=CRASH_AFTER + 20)
    target = QemuTarget(elf_and_spec(builds, "crash", channel)[1])
    try:
        target.open(config)
        target.set_mode("calibrate")
        for frame in frames[:CRASH_AFTER]:
            target.step(frame)
        with pytest.raises(TargetError, match=f"code 86: the firmware faulted .* at frame {CRASH_AFTER + 1} "):
            target.step(frames[CRASH_AFTER])
        assert target.link.event_count == 0     # seen at once, not after a timeout and resends
    finally:
        target.close()


class _Interrupting(QemuTarget):
    """Ctrl-C in the middle of the mapping lap."""

    def open(self, config):
        identity = super().open(config)
        link_step = self.step

        def step(frame):
            if self.link.frames == 300:
                raise KeyboardInterrupt
            return link_step(frame)

        self.step = step
        return identity


@pytest.mark.parametrize("channel", CHANNELS)
def test_ctrl_c_stops_qemu(builds, channel):
    plan = expand_runs(load_scenario(SHORT), "qemu")[0]
    target = _Interrupting(elf_and_spec(builds, "board", channel)[1])
    outcome = execute(plan, target=target)
    assert outcome.interrupted and outcome.laps[-1].stop_reason == "interrupted"
    assert target.qemu is None


def test_bad_target_text_and_wrong_elf_are_one_line_errors(builds, monkeypatch):
    with pytest.raises(HilError, match="no such ELF"):
        make_target("qemu:/no/such.elf")
    with pytest.raises(HilError, match="chardev"):
        make_target("qemu:?chardev=usb")
    assert make_target("qemu?chardev=unix&channel=usart").chardev == "unix"  # qemu[:ELF][?…] without an ELF
    assert make_target("qemu").channel == "semihost"            # the rig's own board: the fast channel
    assert make_target(f"qemu:{builds['board']}").channel == "usart"   # an ELF of yours: USART1, as on silicon
    with pytest.raises(HilError, match="channel='uart' must be one of usart, semihost"):
        make_target("qemu:?channel=uart")
    with pytest.raises(HilError, match="chardev applies to channel=usart only"):
        make_target("qemu:?chardev=unix")
    with pytest.raises(HilError, match="cost='maybe' must be on or off"):
        make_target("qemu:?cost=maybe")
    with pytest.raises(HilError, match="unknown option"):
        make_target("qemu:?baud=9600")
    with pytest.raises(HilError, match="not a 32-bit little-endian ARM ELF"):
        make_target(f"qemu:{sys.executable}")   # an ELF, but for this host
    with pytest.raises(HilError, match="not a 32-bit little-endian ARM ELF"):
        make_target(f"qemu:{Path(__file__)}")   # not an ELF at all
    monkeypatch.setattr("hil.targets.qemu.BOOT_TIMEOUT_S", 1.5)
    target = QemuTarget(str(builds["echo"]))   # boots, but echoes instead of answering
    with pytest.raises(HilError, match="did not answer HELLO"):
        target.open(recorded_frames(n_cal=1)[0])
    target.close()


def _qemu_running(elf: Path) -> bool:
    """A QEMU runs ``elf`` (its command line read from /proc: ps truncates)."""
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            args = cmdline.read_bytes().split(b"\0")
        except OSError:
            continue
        if args[0].endswith(QEMU.encode()) and str(elf).encode() in args:
            return True
    return False


@pytest.mark.parametrize("channel", CHANNELS)
def test_ctrl_c_in_hil_run_stops_qemu(builds, channel):
    """SIGINT to ``hil run`` mid-lap (as Ctrl-C in a terminal): exit 130, QEMU gone. (On the
    semihosting channel QEMU's vCPU sits in a blocking SYS_READ: the rig closes its stdin.)"""
    elf, spec = elf_and_spec(builds, "board", channel)
    long_run = ROOT / "scenarios" / "default.yaml"   # 32 s simulated: still running when the signal comes
    proc = subprocess.Popen([sys.executable, "-m", "hil.cli", "run", str(long_run), "--target", f"qemu:{spec}",
                             "--no-rerun"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        deadline = time.monotonic() + 30
        while not _qemu_running(elf):
            assert proc.poll() is None and time.monotonic() < deadline, "QEMU did not start"
            time.sleep(0.1)
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130 and "interrupted" in err
    assert not _qemu_running(elf)


COST_LOG = """lf_cost cal insns=1000000 ticks=168000
lf_cost set_mode mode=2 ticks=15
lf_cost step mode=2 n=1024 sum=210000 max=270
lf_cost step mode=2 n=1500 sum=300000 max=280
lf_cost set_mode mode=0 ticks=15
lf_cost set_mode mode=3 ticks=16800
lf_cost step mode=3 n=800 sum=168000 max=210
lf_cost step mode=9 n=1 sum=1 max=1
"""


def test_step_cost_lines_become_instructions_per_mode():
    """The board's lf_cost lines (board/qemu/step_cost.h): SysTick ticks → instructions by the
    boot calibration (168 000 ticks per 10⁶ instructions), the last cumulative line per mode."""
    cost = parse_step_cost("qemu: noise\n" + COST_LOG)
    mapping = cost["steps"]["mapping"]
    assert mapping["steps"] == 1500
    assert mapping["instructions_mean"] == pytest.approx(300000 / 0.168 / 1500)
    assert mapping["instructions_max"] == pytest.approx(280 / 0.168)
    assert cost["steps"]["fast"]["steps"] == 800 and set(cost["steps"]) == {"mapping", "fast"}
    assert cost["set_mode_instructions_max"]["fast"] == pytest.approx(100000)
    text = describe_step_cost(cost)
    assert "mapping 1,190 mean, 1,667 max (1500 steps" in text and "planning the fast lap" in text
    assert parse_step_cost("lf_cost step mode=2 n=3 sum=3 max=1") == {}     # no calibration: no figures


@pytest.mark.parametrize("channel", CHANNELS)
def test_step_cost_build_reports_each_mode(tmp_path, channel):
    """A -DLF_STEP_COST board under -icount shift=0 (``cost=on``): instructions per step for each
    mode the run drove, in the link summary and on stderr; its commands are those of the board
    without the timer (the wrapper only reads SysTick around the real calls)."""
    from hil.commands.firmware import build

    elf = build(tmp_path, "qemu", {"LF_STEP_COST": 1})[0]
    config, frames = recorded_frames()
    plain = QemuTarget(elf_and_spec({"board": elf, "board/semihost": elf.with_name("lf_board_semihost.elf")},
                                    "board", channel)[1])
    timed = QemuTarget(f"{plain.elf}?channel={channel}&cost=on")
    try:
        for target in (plain, timed):
            target.open(config)
        for k, frame in enumerate(frames[:400]):
            if k in (0, 200):
                for target in (plain, timed):
                    target.set_mode("calibrate" if k == 0 else "mapping")
            a, b = plain.step(frame), timed.step(frame)
            assert (a.duty_left, a.duty_right, a.brake) == (b.duty_left, b.duty_right, b.brake), f"step {k}"
        timed.set_mode("idle")                   # a mode change reports the lap that ends
    finally:
        plain.close()
        timed.close()
    steps = timed.link_summary()["step_cost"]["steps"]
    assert steps["mapping"]["steps"] == 200 and sum(s["steps"] for s in steps.values()) == 400
    assert 0 < steps["mapping"]["instructions_mean"] <= steps["mapping"]["instructions_max"]
