"""``hil run --rerun``: a real short run writes an ``.rrd`` that reads back with every stream."""

from __future__ import annotations

import json
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest
from rerun.chunk import RrdReader

DATA = Path(__file__).parent / "data" / "e2e"
SHORT = DATA / "short.yaml"
BOTH = DATA / "short-both.yaml"  # offsets [100, 150] × seeds [1, 2], mapping + fast lap

# what issue 5 asks a recording to show, by entity path (see hil/recording.py)
ENTITIES = {
    "track": "/world/track/centreline",
    "track markers": "/world/track/markers",
    "robot path": "/world/path/wheel_axis",
    "sensor-bar path": "/world/path/sensor_bar",
    "robot pose": "/world/robot",
    "robot outline": "/world/robot/outline",
    "sensor positions and readings": "/world/robot/sensors",
    "h": "/plots/line",
    "wheel speeds": "/plots/wheel_speed",
    "pwm": "/plots/pwm",
    "adc": "/plots/adc",
    "speed": "/plots/speed/v_mps",
    "mapped line": "/world/map/mapped_line",
    "mapping error": "/plots/mapping",
    "velocity profile": "/plots/profile/v_measured_mps",
    "verdicts": "/verdicts",
}
PER_STEP = ("/plots/line", "/plots/wheel_speed", "/plots/pwm", "/plots/adc", "/plots/speed/v_mps")


def hil(*args, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hil.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=120)


def _chunks(path: Path):
    return RrdReader(path).stream().to_chunks()


def _rows(chunks) -> Counter:
    rows = Counter()
    for c in chunks:
        if not c.is_static:
            rows[c.entity_path] += c.num_rows
    return rows


def test_short_run_writes_an_rrd_with_every_stream(tmp_path):
    rrd = tmp_path / "rec" / "short.rrd"
    out = tmp_path / "r.json"
    r = hil("run", SHORT, "--rerun", rrd, "--json", out, cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert rrd.is_file() and not list(rrd.parent.glob("*.part"))
    assert f"recording {rrd}" in " ".join(r.stdout.split())  # printed where it went (wrapped at COLUMNS)
    [run] = json.loads(out.read_text())["runs"]
    assert run["recording"] == str(rrd)

    chunks = _chunks(rrd)
    entities = {c.entity_path for c in chunks}
    missing = {what: path for what, path in ENTITIES.items() if path not in entities}
    assert not missing, missing
    timelines = {name for c in chunks for name in c.timeline_names}
    assert {"sim_time", "step"} <= timelines
    rows = _rows(chunks)
    steps = run["timing"]["steps"]
    for entity in PER_STEP:
        assert rows[entity] == steps, entity  # one row per step of the run, in columns
    # a handful of chunks per entity, not one per step (send_columns)
    per_entity = Counter(c.entity_path for c in chunks)
    assert max(per_entity.values()) < 50, per_entity.most_common(3)

    reader = RrdReader(rrd)
    [entry] = reader.recordings()
    assert entry.application_id == "lf-hil"
    assert reader.blueprints()


def test_the_recorded_signals_are_the_run(tmp_path):
    """The h curve in the file matches the run's own trace, step for step."""
    import numpy as np

    from hil.api import run_plan
    from hil.runner import expand_runs
    from hil.scenario_loader import load_scenario

    [plan] = expand_runs(load_scenario(SHORT))
    report = run_plan(plan, tmp_path / "api.rrd")
    assert report.recording == tmp_path / "api.rrd" and report.record["recording"] == str(tmp_path / "api.rrd")
    chunk = next(c for c in _chunks(report.recording) if c.entity_path == "/plots/line" and not c.is_static)
    batch = chunk.to_record_batch()
    names = batch.schema.names
    scalars = np.array(batch.column(next(i for i, n in enumerate(names) if n.endswith("Scalars:scalars"))).to_pylist())
    trace = report.outcome.trace
    assert scalars.shape == (len(trace), 2)
    assert np.allclose(scalars[:, 0], 1e3 * trace.telemetry["h_m"])  # mm
    assert np.array_equal(batch.column(names.index("step")).to_numpy(), trace.step)


def test_several_runs_get_one_suffixed_file_each(tmp_path):
    out = tmp_path / "r.json"
    r = hil("run", BOTH, "--rerun", tmp_path / "batch.rrd", "--json", out, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    expected = {f"batch-l{off}-s{seed}.rrd" for off in (100, 150) for seed in (1, 2)}
    assert {p.name for p in tmp_path.glob("*.rrd")} == expected
    runs = json.loads(out.read_text())["runs"]
    assert {Path(run["recording"]).name for run in runs} == expected
    ids = set()
    for run in runs:
        path = Path(run["recording"])
        assert path.name == f"batch-l{run['offset_mm']:g}-s{run['seed']}.rrd"
        [entry] = RrdReader(path).recordings()
        ids.add(entry.recording_id)
        chunks = _chunks(path)
        assert {"/plots/line", "/world/map/mapped_line", "/plots/profile/v_planned_mps"} <= {
            c.entity_path for c in chunks}
        assert _rows(chunks)["/plots/line"] == run["timing"]["steps"]
    assert len(ids) == 4  # runs never share a recording id


def test_default_recording_goes_under_out_and_a_failing_run_records_its_fail(tmp_path):
    r = hil("run", DATA / "short-fail.yaml", cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    rrds = [p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.rrd")]
    assert rrds == ["out/short-fail/l125-s1.rrd"]
    chunk = next(c for c in _chunks(tmp_path / rrds[0]) if c.entity_path == "/verdicts")
    text = str(chunk.to_record_batch().to_pylist())
    assert "# ✘ FAIL" in text and "**✘ FAIL**" in text and "mapping_error" in text


def test_no_rerun_writes_no_recording(tmp_path, monkeypatch, capsys):
    from hil import cli

    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", str(SHORT), "--no-rerun"]) == 0
    assert "recording" not in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("option", ["--rerun", "--json"])
@pytest.mark.parametrize("bad", ["dir", "file", "pseudo_fs"])
def test_unwritable_output_path_is_a_one_line_error_before_any_run(tmp_path, monkeypatch, capsys, bad, option):
    from hil import cli

    blocker = tmp_path / "blocker"
    if bad == "file":
        blocker.write_text("a file, not a folder")
        target = blocker / "x.out"
    elif bad == "dir":
        blocker.mkdir()
        target = blocker  # a folder where the file should go
    else:
        target = Path("/proc/x.out")  # a folder that exists, where no file can be made
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", str(SHORT), option, str(target)]) == 2
    out = capsys.readouterr()
    assert out.err.startswith(f"hil: error: {option}:") and len(out.err.strip().splitlines()) == 1
    assert str(target) in out.err and "simulated" not in out.out
