"""`hil sweep`: offsets × seeds on 1 or 2 local processes or a Dask LocalCluster, identical results."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from support.dask_cluster import dask_cluster

from hil import cli
from hil.errors import HilError
from hil.store import load_runs, load_trace
from hil.sweep import parse_offsets

SHORT = Path(__file__).parent / "data" / "e2e" / "short.yaml"
SWEEP = ("--offsets", "50,125,200", "--seeds", "2")    # 6 runs of the 1.7 m course
VARYING = ("timing", "recording", "trace")             # wall time and file paths


def hil(*args) -> int:
    return cli.main([str(a) for a in args])


def sweep(tmp_path: Path, name: str, *extra) -> tuple[list[dict], dict]:
    """Run the sweep into its own store; its results file's runs and the traces by run."""
    store, results = tmp_path / name, tmp_path / f"{name}.json"
    assert hil("sweep", SHORT, *SWEEP, "--store", store, "--json", results, "--no-rerun", *extra) == 0
    runs = json.loads(results.read_text())["runs"]
    traces = {(r["offset_mm"], r["seed"]): load_trace(r) for r in load_runs(store)}
    return [{k: v for k, v in r.items() if k not in VARYING} for r in runs], traces


@pytest.fixture(scope="module")
def cluster():
    pytest.importorskip("distributed")
    with dask_cluster() as address:
        yield address


def test_one_worker_two_workers_and_dask_give_identical_results(tmp_path, cluster, capsys):
    one, one_traces = sweep(tmp_path, "one", "--workers", "1")
    two, two_traces = sweep(tmp_path, "two", "--workers", "2")
    dask, dask_traces = sweep(tmp_path, "dask", "--scheduler", cluster)
    assert [(r["offset_mm"], r["seed"]) for r in one] == [(o, s) for o in (50.0, 125.0, 200.0) for s in (1, 2)]
    assert one == two == dask
    assert len({json.dumps(r["metrics"], sort_keys=True) for r in one}) == 6   # every run is its own
    for key, trace in one_traces.items():
        for other in (two_traces[key], dask_traces[key]):
            assert trace.keys() == other.keys()
            assert all(np.array_equal(trace[k], other[k]) for k in trace)
    out = capsys.readouterr().out
    assert "per offset" in out and "Dask scheduler" in out and "6 runs: 6 passed, 0 failed in " in out


def test_sweep_defaults_to_the_scenario_lists_and_stores_recordings(tmp_path, capsys):
    assert hil("sweep", SHORT, "--store", tmp_path / "s", "--workers", "1") == 0
    assert len(list((tmp_path / "s").rglob("l125-s1.rrd"))) == 1


def test_parse_offsets():
    assert parse_offsets("50,75, 100") == [50.0, 75.0, 100.0]
    assert parse_offsets("50:200:25") == [50.0, 75.0, 100.0, 125.0, 150.0, 175.0, 200.0]
    assert parse_offsets("50:60:25") == [50.0]
    for bad in ("50,abc", "", "50:200", "50:200:0", "200:50:25", "a:b:c", "1:1e9:1e-9", "nan:200:25",
                "50:inf:25", ",".join(["100"] * 1001)):
        with pytest.raises(HilError, match="--offsets"):
            parse_offsets(bad)


@pytest.mark.parametrize("args, words", [
    (("--offsets", "50,x"), "--offsets: 'x' is not a number"),
    (("--offsets", "5000"), "outside the bar's rail"),
    (("--seeds", "0"), "--seeds: 0"),
    (("--workers", "0"), "--workers: 0"),
    (("--target", "nope"), "unknown target"),
])
def test_bad_arguments_are_one_line_exit_2(tmp_path, capsys, args, words):
    assert hil("sweep", SHORT, "--store", tmp_path / "s", *args) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and not (tmp_path / "s").exists()


def test_unreachable_scheduler_is_one_line_exit_2(tmp_path):
    """In a process of its own, as a user runs it: a Dask client in a test worker that has run a LocalCluster
    before can wait forever on that cluster's event loop (seen once in CI), which says nothing of `hil`."""
    run = subprocess.run([sys.executable, "-m", "hil.cli", "sweep", str(SHORT), "--offsets", "100", "--store",
                          str(tmp_path / "s"), "--scheduler", "tcp://127.0.0.1:9"],
                         capture_output=True, text=True, timeout=120)  # a hang guard (the client's timeout is 5 s)
    assert run.returncode == 2, run.stderr
    assert "--scheduler: cannot reach 'tcp://127.0.0.1:9'" in run.stderr and run.stderr.count("\n") == 1


@pytest.mark.parametrize("workers", ["1", "2"])
def test_ctrl_c_stops_a_sweep_at_once_and_keeps_the_finished_runs(tmp_path, workers):
    """SIGINT to the process group (a terminal's Ctrl-C) mid-sweep: exit 130 within seconds, the runs
    that finished in the results file marked incomplete, no worker left behind."""
    import os
    import signal
    import subprocess
    import sys

    out = tmp_path / "r.json"
    p = subprocess.Popen([sys.executable, "-m", "hil.cli", "sweep", str(SHORT), "--offsets", "50:200:25",
                          "--seeds", "20", "--workers", workers, "--store", str(tmp_path / "s"), "--json", str(out),
                          "--no-rerun"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while len(list((tmp_path / "s").rglob("*.json"))) < 6 and time.monotonic() < deadline:
            time.sleep(0.05)  # until a few runs are stored
        assert p.poll() is None, "the sweep ended before it could be interrupted"
        os.killpg(p.pid, signal.SIGINT)
        stored = len(list((tmp_path / "s").rglob("*.json")))
        t0 = time.monotonic()
        _, stderr = p.communicate(timeout=30)
        stopped_in = time.monotonic() - t0
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert p.returncode == 130 and "Traceback" not in stderr and "interrupted" in stderr, (p.returncode, stderr)
    assert stopped_in < 15, stopped_in
    doc = json.loads(out.read_text())
    # every run whose record reached the rig; a worker's last run may be stored but not yet reported
    assert doc["complete"] is False and stored - int(workers) <= len(doc["runs"]) < 140, (stored, len(doc["runs"]))
    assert {(r["offset_mm"], r["seed"]) for r in doc["runs"]} <= {(r["offset_mm"], r["seed"])
                                                                  for r in load_runs(tmp_path / "s")}
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:  # the whole group goes: no worker outlives the sweep
        try:
            os.killpg(p.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail(f"processes of the sweep's group still run 10 s after it ended: {_group(p.pid)}")


def _group(pgid: int) -> list[str]:
    """Command lines of the live processes in a process group."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[2]) == pgid:
                out.append((stat.parent / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace"))
        except (OSError, IndexError, ValueError):
            continue
    return out


@pytest.mark.parametrize("args, message", [
    (("--scheduler", "bogus"), "--scheduler: 'bogus' is not a scheduler address"),
    (("--scheduler", "http://127.0.0.1:8786"), "--scheduler: 'http://127.0.0.1:8786' is not a scheduler address"),
    (("--scheduler", ""), "--scheduler: '' is not a scheduler address"),
    (("--scheduler", "tcp://127.0.0.1:9", "--workers", "2"), "--workers and --scheduler: give one"),
])
def test_bad_scheduler_options_are_one_line_at_once(tmp_path, capsys, args, message):
    t0 = time.monotonic()
    assert hil("sweep", SHORT, "--offsets", "100", "--store", tmp_path / "s", *args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and time.monotonic() - t0 < 2


def test_the_summary_says_how_many_runs_a_mean_is_over():
    """A lap that did not finish has no lap time: the mean of the others says it is 1 of 2."""
    from rich.console import Console

    from hil.commands.sweep import summary_table

    def record(seed, lap_time):
        return {"scenario": "s", "offset_mm": 125.0, "seed": seed, "passed": lap_time is not None,
                "completed": lap_time is not None,
                "specs": [] if lap_time else [{"name": "lap_completed", "measurement": "time_limit", "passed": False}],
                "metrics": {"mapping_error_mean_mm": 10.0 + seed, "shape_error_mean_mm": 2.0, "lap_time_s": lap_time}}

    console = Console(width=200, record=True)
    console.print(summary_table([record(1, None), record(2, 26.77)]))
    text = console.export_text()
    row = next(line for line in text.splitlines() if "125" in line)
    assert "26.77 (1 of 2)" in row and "11.5 ± 0.5 " in row and "1/2 seeds FAIL" in row   # n = 1: no ±
    assert "± 0 " not in row and "mean ± SEM, n = 2" in text
