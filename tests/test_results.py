"""Results files: atomic writes, interrupted batches (Ctrl-C), JSON-safe records."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hil import cli
from hil.results import RESULTS_FORMAT_VERSION, write_results

DATA = Path(__file__).parent / "data" / "e2e"
SHORT = DATA / "short.yaml"
BOTH = DATA / "short-both.yaml"        # 4 runs
MANY = DATA / "many-seeds.yaml"        # 60 runs of the short course: ~10 s wall, long enough to interrupt


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith((".tmp", ".part")) or p.name.startswith("."))


# --------------------------------------------------------------------------- write_results
def test_write_results_writes_the_documented_layout(tmp_path):
    out = tmp_path / "a" / "b" / "r.json"
    write_results(out, [{"x": 1}], complete=True)
    doc = json.loads(out.read_text())
    assert doc == {"format_version": RESULTS_FORMAT_VERSION, "complete": True, "runs": [{"x": 1}]}
    assert _leftovers(out.parent) == []


def test_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    out = tmp_path / "r.json"
    write_results(out, [{"run": 1}], complete=True)
    before = out.read_text()
    with pytest.raises(TypeError):
        write_results(out, [{"run": object()}], complete=True)  # not serialisable, half written
    assert out.read_text() == before
    assert _leftovers(tmp_path) == []


def test_ctrl_c_during_the_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path, monkeypatch):
    out = tmp_path / "r.json"
    write_results(out, [{"run": 1}], complete=True)
    before = out.read_text()

    def interrupted_dump(doc, fh, **kw):
        fh.write('{"format_version": 1, "comp')
        raise KeyboardInterrupt

    monkeypatch.setattr("hil.results.json.dump", interrupted_dump)
    with pytest.raises(KeyboardInterrupt):
        write_results(out, [{"run": 2}], complete=False)
    assert out.read_text() == before
    assert _leftovers(tmp_path) == []


def test_a_reader_never_sees_half_a_file(tmp_path):
    """Many rewrites while another process reads: every read is whole JSON (or no file yet)."""
    out = tmp_path / "r.json"
    reader = subprocess.Popen([sys.executable, "-c", f"""
import json, pathlib, time
p = pathlib.Path({str(out)!r}); seen = bad = 0; end = time.time() + 1.5
while time.time() < end:
    try:
        text = p.read_text()
    except FileNotFoundError:
        continue
    seen += 1
    try:
        json.loads(text)
    except ValueError:
        bad += 1
print(seen, bad)
"""], stdout=subprocess.PIPE, text=True)
    runs = [{"i": i, "payload": "x" * 2000} for i in range(200)]
    deadline = time.time() + 1.2
    while time.time() < deadline:
        write_results(out, runs, complete=True)
    seen, bad = map(int, reader.communicate(timeout=30)[0].split())
    assert seen > 0 and bad == 0
    assert _leftovers(tmp_path) == []


def test_run_record_is_json_safe():
    from hil.results import _clean

    doc = _clean({"a": np.float64(1.5), "b": np.int64(3), "c": float("nan"), "d": [np.float32(np.inf), None],
                  "e": (np.bool_(True),)})
    assert doc == {"a": 1.5, "b": 3, "c": None, "d": [None, None], "e": [True]}
    assert type(doc["b"]) is int and type(doc["e"][0]) is bool
    json.dumps(doc, allow_nan=False)


# --------------------------------------------------------------------------- interrupted batches, in process
class _InterruptingTarget:
    """The reference target, with Ctrl-C arriving after ``after`` steps of a chosen run."""

    def __init__(self, inner, after: int):
        self._inner, self._left = inner, after
        self.name = inner.name

    def __getattr__(self, name):
        return getattr(self._inner, name)

    def step(self, frame):
        self._left -= 1
        if self._left < 0:
            raise KeyboardInterrupt
        return self._inner.step(frame)


def _interrupt_run(monkeypatch, run_index: int, after_steps: int) -> None:
    """Ctrl-C in run number ``run_index`` (0-based) of the batch, ``after_steps`` steps into it."""
    import hil.runner
    from hil.targets import make_target

    made = []

    def fake_make_target(spec):
        target = make_target(spec)
        made.append(target)
        return _InterruptingTarget(target, after_steps) if len(made) == run_index + 1 else target

    monkeypatch.setattr(hil.runner, "make_target", fake_make_target)


@pytest.mark.parametrize("run_index, after_steps, phase", [
    (0, 50, "calibrate"),      # during calibration of the first run: no lap at all yet
    (0, 1500, "mapping"),      # in the first run's mapping lap
    (2, 4500, "fast"),         # in the third run's fast lap
])
def test_ctrl_c_mid_run_exits_130_and_writes_an_incomplete_file(tmp_path, monkeypatch, capsys, run_index,
                                                                after_steps, phase):
    _interrupt_run(monkeypatch, run_index, after_steps)
    out = tmp_path / "r.json"
    code = cli.main(["run", str(BOTH), "--json", str(out), "--rerun", str(tmp_path / "rec.rrd")])
    assert code == 130
    assert "interrupted" in capsys.readouterr().err
    doc = json.loads(out.read_text())
    assert doc["complete"] is False
    runs = doc["runs"]
    assert len(runs) == run_index + 1  # the runs that finished and the interrupted one
    assert all(r["completed"] and r["passed"] for r in runs[:-1])
    last = runs[-1]
    assert last["completed"] is False and last["passed"] is False
    assert (last["offset_mm"], last["seed"]) == [(100.0, 1), (100.0, 2), (150.0, 1)][run_index]
    assert last["timing"]["steps"] == after_steps
    phases = [(lap["phase"], lap["stop_reason"]) for lap in last["laps"]]
    done = {"calibrate": [], "mapping": [], "fast": [("mapping", "lap_done")]}[phase]
    assert phases == done + [(phase, "interrupted")]
    failed = [s for s in last["specs"] if not s["passed"]]
    assert failed and json.dumps(doc, allow_nan=False)
    # every run that finished has its recording, the interrupted one too (what it did so far)
    for r in runs:
        assert r["recording"] and Path(r["recording"]).is_file()
    assert _leftovers(tmp_path) == []


def test_ctrl_c_while_a_recording_is_written_keeps_the_finished_run(tmp_path, monkeypatch, capsys):
    import hil.recording

    real = hil.recording.write_recording
    calls = []

    def interrupted_write(outcome, evaluation, verdicts, path):
        calls.append(path)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(outcome, evaluation, verdicts, path)

    monkeypatch.setattr(hil.recording, "write_recording", interrupted_write)
    out = tmp_path / "r.json"
    code = cli.main(["run", str(BOTH), "--json", str(out), "--rerun", str(tmp_path / "rec.rrd")])
    assert code == 130
    doc = json.loads(out.read_text())
    assert doc["complete"] is False
    first, second = doc["runs"]  # the second run finished: its record stays, without a recording
    assert first["completed"] and second["completed"] and second["passed"]
    assert first["recording"] and second["recording"] is None
    assert sorted(p.name for p in tmp_path.glob("*.rrd")) == ["rec-l100-s1.rrd"]


def test_run_plan_raises_on_ctrl_c_with_the_report_of_what_ran(tmp_path, monkeypatch):
    """Callers (demo, pytest items, the hil_run fixture) stop instead of going on to the next run."""
    from hil.api import RunInterrupted, run_plan
    from hil.runner import expand_runs
    from hil.scenario_loader import load_scenario

    _interrupt_run(monkeypatch, 0, 1000)
    [plan] = expand_runs(load_scenario(SHORT))
    with pytest.raises(KeyboardInterrupt) as info:
        run_plan(plan, tmp_path / "never.rrd")
    assert isinstance(info.value, RunInterrupted)
    report = info.value.report
    assert report.outcome.interrupted and not report.passed
    assert report.record["completed"] is False and report.record["timing"]["steps"] == 1000
    assert not list(tmp_path.iterdir())  # no recording of a run the user stopped
    import pickle

    back = pickle.loads(pickle.dumps(info.value))  # e.g. from a process-pool worker of the demo
    assert type(back) is KeyboardInterrupt and back.args == (plan.label,)


def test_ctrl_c_before_the_first_step_exits_130(tmp_path, monkeypatch, capsys):
    _interrupt_run(monkeypatch, 0, 0)  # Ctrl-C at the very first step, before anything is recorded
    out = tmp_path / "r.json"
    assert cli.main(["run", str(SHORT), "--json", str(out), "--no-rerun"]) == 130
    [run] = json.loads(out.read_text())["runs"]
    assert run["completed"] is False and run["timing"]["steps"] == 0


class _InterruptingTelemetry(_InterruptingTarget):
    """Ctrl-C while the trace recorder reads the telemetry of step ``after``: mid-record."""

    @property
    def telemetry(self):
        self._left -= 1
        if self._left < 0:
            raise KeyboardInterrupt
        return self._inner.telemetry

    def step(self, frame):
        return self._inner.step(frame)


def test_ctrl_c_while_a_step_is_recorded_exits_130(tmp_path, monkeypatch, capsys):
    import hil.runner
    from hil.targets import make_target

    monkeypatch.setattr(hil.runner, "make_target", lambda spec: _InterruptingTelemetry(make_target(spec), 700))
    out = tmp_path / "r.json"
    assert cli.main(["run", str(SHORT), "--json", str(out), "--no-rerun"]) == 130
    [run] = json.loads(out.read_text())["runs"]
    assert run["completed"] is False and run["timing"]["steps"] == 700


def test_ctrl_c_before_the_first_run_ends_leaves_no_half_file(tmp_path, monkeypatch):
    _interrupt_run(monkeypatch, 0, 10)
    out = tmp_path / "r.json"
    assert cli.main(["run", str(SHORT), "--json", str(out), "--no-rerun"]) == 130
    doc = json.loads(out.read_text())
    assert doc["complete"] is False and len(doc["runs"]) == 1
    assert [(lap["phase"], lap["stop_reason"]) for lap in doc["runs"][0]["laps"]] == [("calibrate", "interrupted")]


# --------------------------------------------------------------------------- interrupted batches, a real Ctrl-C
@pytest.mark.parametrize("rerun", [False, True], ids=["no-rerun", "rerun"])
def test_sigint_to_hil_run_leaves_no_file_or_a_valid_incomplete_one(tmp_path, rerun):
    out = tmp_path / "results.json"
    rec = ["--rerun", str(tmp_path / "rec.rrd")] if rerun else ["--no-rerun"]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, "-m", "hil.cli", "run", str(MANY), "--json", str(out), *rec],
                         cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        # wait until it simulates: the first run's line is printed, then let it go on a little
        deadline = time.monotonic() + 60
        for line in p.stdout:
            if " s simulated" in line or time.monotonic() > deadline:
                break
        time.sleep(0.3)
        assert p.poll() is None, "the batch ended before it could be interrupted"
        p.send_signal(signal.SIGINT)
        stdout, stderr = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted" in stderr
    if out.exists():
        doc = json.loads(out.read_text())
        assert doc["complete"] is False
        runs = doc["runs"]
        assert 1 <= len(runs) < 60
        assert all(r["completed"] for r in runs[:-1])
        assert [r["seed"] for r in runs] == list(range(1, len(runs) + 1))
    assert _leftovers(tmp_path) == []


def test_sigint_during_start_up_is_an_interruption_not_a_traceback(tmp_path):
    """Ctrl-C in the first second, while the command modules import (``-X importtime`` shows when)."""
    out = tmp_path / "results.json"
    p = subprocess.Popen([sys.executable, "-X", "importtime", "-m", "hil.cli", "run", str(MANY), "--json", str(out),
                          "--no-rerun"], cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        for line in p.stderr:
            if line.rsplit("|", 1)[-1].strip() == "hil.scenario_loader":  # imported by a command module, in main()
                break
        p.send_signal(signal.SIGINT)
        _, stderr = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    # 130, or death by SIGINT (what a shell also reports as 130): when the signal lands inside a C
    # extension's module init (scipy's, numpy's), CPython ends the process by SIGINT after the handler ran
    assert p.returncode in (130, -signal.SIGINT), stderr[-2000:]
    assert "Traceback" not in stderr and stderr.rstrip().endswith("hil: interrupted")
    assert not out.exists() or json.loads(out.read_text())["complete"] is False
    assert _leftovers(tmp_path) == []


def test_record_of_a_finished_run_round_trips_through_json(tmp_path):
    from hil.api import run_plan
    from hil.runner import expand_runs
    from hil.scenario_loader import load_scenario

    [plan] = expand_runs(load_scenario(SHORT))
    report = run_plan(plan)
    out = tmp_path / "r.json"
    write_results(out, [report.record], complete=True)
    [run] = json.loads(out.read_text())["runs"]
    assert run == json.loads(json.dumps(report.record))
    assert run["passed"] is report.passed is True
    assert all(v is None or math.isfinite(v) for v in run["metrics"].values())


def test_results_file_has_the_mode_of_a_new_file(tmp_path):
    """Not mkstemp's 0600: CI jobs and colleagues read these files."""
    old = os.umask(0o022)
    try:
        write_results(tmp_path / "r.json", [], complete=True)
    finally:
        os.umask(old)
    assert (tmp_path / "r.json").stat().st_mode & 0o777 == 0o644
