"""What the report pages say and mark (issue 19 item 5): failed points marked, never dropped; captions with
scenario, date, seeds and what the bars are; links to the recordings; the demo's traces found again."""

from __future__ import annotations

import json
from datetime import date
from pathlib import Path

import numpy as np
import pytest

from hil import report
from hil import report_figures as rf
from hil.commands.report import _located
from hil.experiments import summary_caption


def _run(offset: float, seed: int, fast_ok: bool = True, **extra) -> dict:
    laps = [{"phase": "mapping", "completed": True, "stop_reason": "lap_done", "time_s": 5.0 + seed / 10},
            {"phase": "fast", "completed": fast_ok, "stop_reason": "lap_done" if fast_ok else "off_line",
             "time_s": 2.5 + offset / 1e3}]
    return {"scenario": "synthetic", "scenario_file": "/nonexistent/synthetic.yaml", "scenario_hash": "h",
            "target": "ref", "firmware": {"name": "fw", "version": "1", "build_id": "b"}, "seed": seed,
            "offset_mm": offset, "completed": True, "passed": fast_ok, "laps": laps, "specs": [],
            "metrics": {"mapping_error_mean_mm": 3.0 + seed, "lap_time_s": 2.5 if fast_ok else None},
            "recording": None, "trace": None, **extra}


def _trace(length: float) -> dict:
    n = 200
    s = np.linspace(0.0, length, n)
    return {"phase": np.full(n, 2, np.int8), "progress_m": s, "x_m": s, "y_m": np.zeros(n),
            "v_mps": np.full(n, 1.0), "profile_s_m": np.linspace(0.0, 2.0, 50), "profile_v_mps": np.full(50, 1.2)}


@pytest.fixture
def figures(monkeypatch):
    """The figures ``hil.report`` would save, kept open for inspection."""
    kept = []

    def keep(fig, path, layout=True):
        kept.append(fig)
        return Path(path)

    monkeypatch.setattr(report, "save", keep)
    yield kept
    for fig in kept:
        report.pyplot().close(fig)


def test_a_failed_lap_is_drawn_with_a_cross_where_it_stopped_not_averaged_away(figures, tmp_path):
    runs = [_run(100, 1), _run(100, 2, fast_ok=False)]
    traces = {id(runs[0]): _trace(2.0), id(runs[1]): _trace(0.8)}
    s = report.Series("fw 1 (ref)", runs)
    assert report.plot_curves([s], traces, report.velocity_curve, "s_r", "v", "t", tmp_path / "v.png",
                              planned=report.planned_curve)
    [ax] = figures[0].axes
    marks = [c for c in ax.collections if c.get_gid() == "failed-lap" and c.get_offsets().size]
    assert len(marks) == 1 and np.allclose(marks[0].get_offsets()[0], [0.8, 1.0])  # at the failed run's end
    labels = ax.get_legend_handles_labels()[1]
    assert "l = 100 mm, mean of 1" in labels and "l = 100 mm, seed 2: lap FAILED" in labels
    assert "l = 100 mm planned" in labels and "× where a failed lap stopped" in labels
    mean = next(line for line in ax.lines if line.get_label() == "l = 100 mm, mean of 1")
    assert mean.get_xdata()[-1] == pytest.approx(2.0)  # the mean is not cut short at the failed lap


def test_the_lap_time_plot_marks_a_failed_fast_lap_and_keeps_the_mapping_lap_clean(figures, tmp_path):
    runs = [_run(100, 1), _run(100, 2), _run(200, 1, fast_ok=False), _run(200, 2)]
    for r in runs:  # the lap-time plot reads the lap's own time
        r["laps"][1]["time_s"] = r["laps"][1]["time_s"] if r["laps"][1]["completed"] else None
    assert report.plot_lap_times([report.Series("fw", runs)], tmp_path / "laps.png")
    [ax] = figures[0].axes
    marks = [c for c in ax.collections if c.get_gid() == "failed-lap" and c.get_offsets().size]
    assert [float(c.get_offsets()[0][0]) for c in marks] == [200.0]  # one, the fast lap's; not the mapping lap
    assert "1 of 2 failed" in [t.get_text() for t in ax.texts]
    assert rf.FAILED_LABEL in ax.get_legend_handles_labels()[1]


def test_captions_name_the_scenario_date_seeds_and_the_error_bars(tmp_path):
    runs = [_run(off, seed) for off in (100, 150) for seed in (1, 2, 3)]
    md = report.write_report(runs, tmp_path / "out", ["r.json"]).read_text()
    today = date.today().isoformat()
    assert f"*synthetic · {today} · seeds 1–3 (3) · bars: ± SEM over seeds, n per point · red ×: a failed lap*" in md
    assert "error bars: ± SEM (SD/√n, ddof 1), n beside each point, no bar for n = 1" in md
    assert "6 runs (0 with a compact trace for the curves), 0 with a failed lap" in md

    text = summary_caption(runs, date(2026, 12, 22))
    assert text.startswith("2026-12-22 · synthetic (6 runs, seeds 1–3 (3))")
    assert "± SEM (SD/√n, ddof 1), n beside each point; no bar for n = 1" in text and "Red ×" in text


def test_the_report_links_the_recordings_relative_to_itself(tmp_path):
    rec = tmp_path / "demo" / "thesis" / "run.rrd"
    rec.parent.mkdir(parents=True)
    rec.write_bytes(b"RRF2")
    runs = [_run(100, 1, recording=str(rec)), _run(100, 2, fast_ok=False, recording=str(rec)), _run(150, 1)]
    md = report.write_report(runs, tmp_path / "demo" / "report", ["r.json"]).read_text()
    assert ("Recordings (open with `rerun FILE`; ✘ failed): [l = 100 mm, seed 1](../thesis/run.rrd) · "
            "[l = 100 mm, seed 2 ✘](../thesis/run.rrd)") in md


def test_relative_trace_paths_of_a_results_file_are_found_from_where_the_demo_ran(tmp_path, monkeypatch):
    demo = tmp_path / "out" / "demo"
    npz = demo / "traces" / "x.npz"
    npz.parent.mkdir(parents=True)
    np.savez(npz, a=np.zeros(1))
    results = demo / "results.json"
    results.write_text(json.dumps({"runs": []}))
    monkeypatch.chdir(demo)  # not where the demo ran: the path "out/demo/traces/x.npz" does not resolve here
    run = _located({"trace": "out/demo/traces/x.npz", "recording": None}, Path("results.json"))
    assert Path(run["trace"]) == npz.resolve()
    assert _located({"trace": "gone.npz"}, Path("results.json"))["trace"] == "gone.npz"


def test_the_demo_keeps_the_traces_its_report_and_summary_need(tmp_path):
    """``hil demo`` on tiny stand-ins for its scenarios: the results name compact traces, the report of its
    results file has the per-run curves and the summary its six panels."""
    import subprocess
    import sys

    short = Path(__file__).parent / "data" / "e2e" / "short-both.yaml"
    folder = tmp_path / "scenarios"
    (folder / "thesis").mkdir(parents=True)
    one = f"schema_version: 1\nextends: {short}\nrobot: {{offset_mm: [100]}}\nrun: {{seeds: 1}}\n"
    for name in ("default", "thesis/right-angle-unscheduled", "thesis/right-angle-scheduled",
                 "thesis/offset-sweep", "thesis/velocity-profile"):
        (folder / f"{name}.yaml").write_text(one + f"name: {Path(name).name}\n")
    out = tmp_path / "out" / "demo"
    r = subprocess.run([sys.executable, "-m", "hil.cli", "demo", "--out", "out/demo", "--workers", "1",
                        "--scenarios", str(folder)], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode in (0, 1), r.stderr  # 1: the stand-in right angles do not fail as 5.1 expects
    runs = json.loads((out / "results.json").read_text())["runs"]
    assert len(runs) == 5 and all(run["trace"] and run["trace"].startswith("out/demo/traces/") for run in runs)
    assert (out / "summary.png").stat().st_size > 10_000
    r = subprocess.run([sys.executable, "-m", "hil.cli", "report", str(out / "results.json"), "--out",
                        str(tmp_path / "report")], cwd=out, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    md = (tmp_path / "report" / "report.md").read_text()
    assert "no compact trace" not in md
    assert "![velocity-profile-velocity](velocity-profile-velocity.png)" in md  # a per-run curve figure
    assert "![offset-sweep-paths](offset-sweep-paths.png)" in md
