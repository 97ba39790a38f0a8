"""What a person sees: tables that fit the terminal, the closing summary line, piped progress lines,
and one number format (``hil/terminal.py``, ``hil/numbers.py``).

The CLI runs are subprocesses of ``tests/data/e2e/short*.yaml`` (a 1.7 m course, ~0.2 s a run).
"""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from rich.console import Console

from hil import numbers, terminal

DATA = Path(__file__).parent / "data" / "e2e"
SHORT = DATA / "short.yaml"            # passes, one run
FAIL = DATA / "short-fail.yaml"        # mapping_error.max_mean_mm = 0.001: fails
TIMEOUT_S = 120                        # a hang guard
SPECS = ("right_angle_oscillation.sign_changes", "mapping_error.mean_mm", "mapping_error.max_mm",
         "shape_error.mean_mm", "map_length_error.pct", "stays_on_line.max_lateral_mm", "lap_completed.laps")


def hil(*args, cwd: Path, columns: str | None) -> subprocess.CompletedProcess:
    """``python -m hil.cli ARGS``, piped, with ``COLUMNS`` set (or unset: None)."""
    env = dict(os.environ)
    env.pop("COLUMNS", None)
    if columns is not None:
        env["COLUMNS"] = columns
    return subprocess.run([sys.executable, "-m", "hil.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=TIMEOUT_S, env=env)


def summary(lines: list[str]) -> str:
    """The closing summary, its wrapped lines joined again."""
    start = max(i for i, line in enumerate(lines) if re.match(r"\d+ (of \d+ )?runs?: ", line))
    return " ".join(" ".join(lines[start:]).split())


# --------------------------------------------------------------------------- width rules
@pytest.mark.parametrize("columns, width", [(None, 80), ("80", 80), ("60", 60), ("200", 200)])
def test_piped_run_output_follows_columns_and_cuts_nothing(tmp_path, columns, width):
    r = hil("run", FAIL, "--no-rerun", cwd=tmp_path, columns=columns)
    assert r.returncode == 1, r.stderr
    lines = r.stdout.splitlines()
    assert max(len(line) for line in lines) <= width, max(lines, key=len)
    assert "…" not in r.stdout
    for spec in SPECS:  # every spec name in full, its verdict on its line
        line = next(line for line in lines if spec in line)
        assert re.search(r"PASS|FAIL|n/a", line), line
    failing = next(line for line in lines if "mapping_error.mean_mm" in line)
    assert "FAIL" in failing and "≤ 0.001 mm" in failing and "1.1 mm" in failing
    if width >= 120:  # wide: the table, its headers whole
        assert "┃ spec" in r.stdout and "verdict" in r.stdout
    else:              # narrow: one block per spec, the verdict first
        assert "┃" not in r.stdout and failing.startswith("FAIL  mapping_error.mean_mm")
    assert summary(lines) == "1 run: 0 passed, 1 failed (l=125 mm: mapping_error.mean_mm 1.1 mm > 0.001 mm)"


def test_columns_default_and_bad_values(monkeypatch):
    monkeypatch.delenv("COLUMNS", raising=False)
    assert terminal.columns(io.StringIO()) == 80
    for text, width in (("132", 132), ("abc", 80), ("0", 80), ("", 80)):
        monkeypatch.setenv("COLUMNS", text)
        assert terminal.columns(io.StringIO()) == width


def _printed(width: int, headers, rows, **kw) -> str:
    con = Console(width=width, record=True, file=io.StringIO())
    terminal.print_table(con, "a title", headers, rows, **kw)
    return con.export_text()


def test_a_table_that_fits_is_a_table_and_one_that_does_not_is_vertical():
    headers = ("quantity", "baseline", "candidate", "allowed", "")
    rows = [["mapping_error_mean_mm", "17.9 ± 4.6", "18.2 ± 4.1", "2.0", "~"],
            ["lap_time_s", "13.03 ± 0.01", "13.04 ± 0.02", "0.10", "REGRESSED"]]
    wide = _printed(200, headers, rows, right=headers[1:4], lead=4)
    assert "┃ quantity" in wide and "13.04 ± 0.02" in wide
    for width in (60, 40):
        text = _printed(width, headers, rows, right=headers[1:4], lead=4)
        assert "┃" not in text and "…" not in text
        flat = " ".join(text.split())
        for cell in ("mapping_error_mean_mm", "17.9 ± 4.6", "18.2 ± 4.1", "13.03 ± 0.01", "REGRESSED"):
            assert cell in flat, (cell, text)
        assert all(len(line) <= width for line in text.splitlines()), text
        assert "REGRESSED  lap_time_s" in text                 # the lead column before the row's name
    narrow = _printed(12, headers, rows, right=headers[1:4], lead=4)   # narrower than a name: folded, not cut
    assert "…" not in narrow and "".join(narrow.split()).count("mapping_error_mean_mm") == 1


def test_vertical_breaks_between_pairs_only():
    lines = terminal.vertical(None, ("spec", "value", "limit", "where"),
                              [["stays_on_line.max_lateral_mm", "60.04 mm", "≤ 63.5 mm", "s = 0.87 m, t = 6.18 s"]],
                              40, bare=("value", "limit"))
    text = [line.plain for line in lines]
    assert text == ["stays_on_line.max_lateral_mm   60.04 mm", "  ≤ 63.5 mm", "  where: s = 0.87 m, t = 6.18 s"]


def test_wrap_never_splits_a_quantity():
    text = ("1 run: 0 passed, 1 failed (l=50 mm: right_angle_oscillation.sign_changes 2 > 1 at s = 2.80 m, "
            "right_angle_oscillation.overshoot_mm 53.6 mm > 15 mm at s = 2.80 m)")
    for width in (80, 60, 40):
        lines = terminal.wrap(text, width)
        assert all(len(line) <= width for line in lines) and len(lines) > 1, lines
        assert " ".join(" ".join(lines).split()) == " ".join(text.split())
        assert "\n".join(lines).count("s = 2.80 m") == 2 and "53.6 mm" in "\n".join(lines), lines


# --------------------------------------------------------------------------- the summary line
def _record(offset: float, seed: int = 1, passed: bool = True, **extra) -> dict:
    return {"scenario": "s", "offset_mm": offset, "seed": seed, "passed": passed, "specs": [], "laps": [], **extra}


OFF_LINE = {"specs": [{"name": "lap_completed", "measurement": "laps", "passed": False, "value": 1.0, "limit": 2.0,
                       "unit": "lap", "comparator": "eq", "where_s_m": 0.8749}],
            "laps": [{"phase": "mapping", "completed": True, "stop_reason": "lap_done"},
                     {"phase": "fast", "completed": False, "stop_reason": "off_line"}]}
TOO_BIG = {"specs": [{"name": "mapping_error", "measurement": "mean_mm", "passed": False, "value": 60.04,
                      "limit": 60.0, "unit": "mm", "comparator": "le", "where_s_m": None}]}


def test_summary_line_counts_runs_in_the_singular_and_the_plural():
    assert terminal.summary_line([_record(125)]) == "1 run: 1 passed, 0 failed"
    assert terminal.summary_line([_record(50), _record(75)]) == "2 runs: 2 passed, 0 failed"
    assert terminal.summary_line([]) == "0 runs: 0 passed, 0 failed"
    assert terminal.summary_line([_record(50)], of=7) == "1 of 7 runs: 1 passed, 0 failed"   # interrupted


def test_summary_line_names_each_failing_run_and_what_failed():
    records = [_record(150), _record(175, passed=False, **OFF_LINE), _record(200, passed=False, **TOO_BIG)]
    assert terminal.summary_line(records) == (
        "3 runs: 1 passed, 2 failed (l=175 mm: lap_completed off_line at s = 0.87 m; "
        "l=200 mm: mapping_error.mean_mm 60.04 mm > 60 mm)")
    seeds = [_record(125, 1), _record(125, 2, passed=False, **TOO_BIG)]
    assert "(l=125 mm seed 2: mapping_error" in terminal.summary_line(seeds)
    assert terminal.summary_line([_record(125, passed=False)]).endswith("(l=125 mm: run did not complete)")
    many = [_record(float(o), passed=False, **TOO_BIG) for o in range(10)]
    assert terminal.summary_line(many).endswith(f"; {10 - terminal.SUMMARY_FAILURES} more)")


def test_run_of_several_offsets_prints_failing_runs_in_full_and_names_them_in_the_summary(tmp_path):
    two = tmp_path / "two.yaml"
    two.write_text(f"schema_version: 1\nextends: {FAIL}\nrobot: {{offset_mm: [100, 150]}}\n", encoding="utf-8")
    r = hil("run", two, "--no-rerun", cwd=tmp_path, columns="80")
    assert r.returncode == 1, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "2 runs of short-fail on ref (verdicts of failing runs; -v: of all)"
    assert sum(line.startswith("FAIL  mapping_error.mean_mm") for line in lines) == 2   # each failing run in full
    assert re.fullmatch(r"2 runs: 0 passed, 2 failed \(l=100 mm: mapping_error.mean_mm [\d.]+ mm > 0.001 mm; "
                        r"l=150 mm: mapping_error.mean_mm [\d.]+ mm > 0.001 mm\)", summary(lines)), summary(lines)
    assert max(len(line) for line in lines) <= 80


def test_run_of_several_passing_runs_prints_a_line_each(tmp_path):
    r = hil("run", DATA / "short-both.yaml", "--no-rerun", "--offset", "100", cwd=tmp_path, columns="80")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert [line.split(":")[0] for line in lines if line.startswith("PASS  l=")] == [
        "PASS  l=100 mm, seed 1", "PASS  l=100 mm, seed 2"]
    assert "┃" not in r.stdout and lines[-1] == "2 runs: 2 passed, 0 failed"
    verbose = hil("run", DATA / "short-both.yaml", "--no-rerun", "--offset", "100", "-v", cwd=tmp_path, columns="80")
    assert verbose.stdout.count("short-both[l=100mm,seed=") == 2 and "lap_completed.laps" in verbose.stdout


# --------------------------------------------------------------------------- progress
class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


LINE = re.compile(r"sweep: (\d+)/(\d+) done \((\d+) passed, (\d+) failed\)(, ETA [\d.]+ (s|min \d+ s)| in .+)?$")


def test_piped_progress_prints_a_line_per_tenth_not_per_run():
    out, clock = io.StringIO(), Clock()
    with terminal.Progress("sweep", 1000, "2 local workers", stream=out, clock=clock) as progress:
        for i in range(1000):
            clock.t += 1 / 64
            progress.advance({"passed": i % 10 != 0})
    lines = out.getvalue().splitlines()
    assert len(lines) == 10 and all(LINE.match(line) for line in lines), lines
    assert lines[0] == "sweep: 100/1000 done (90 passed, 10 failed), ETA 14 s"
    assert lines[-1] == "sweep: 1000/1000 done (900 passed, 100 failed) in 16 s"
    assert "" not in lines


def test_piped_progress_of_slow_runs_says_something_every_half_minute():
    out, clock = io.StringIO(), Clock()
    with terminal.Progress("sweep", 100, stream=out, clock=clock) as progress:
        for _ in range(5):
            clock.t += terminal.PIPED_EVERY_S + 1   # each run slower than the interval
            progress.advance({"passed": True})
    lines = out.getvalue().splitlines()
    assert [LINE.match(line).group(1) for line in lines] == ["1", "2", "3", "4", "5"]
    assert lines[-1].endswith(f"ETA {numbers.duration(95 * (terminal.PIPED_EVERY_S + 1))}")


def test_skipped_work_counts_as_done_but_not_in_the_eta():
    out, clock = io.StringIO(), Clock()
    progress = terminal.Progress("tune", 20, stream=out, clock=clock)
    progress.skip(10)                      # a resumed study: 10 trials done before
    assert out.getvalue() == "" and progress.eta_s() is None
    clock.t = 5.0
    progress.advance({"passed": True})     # 1 trial in 5 s: 9 left
    assert progress.eta_s() == pytest.approx(45.0)


def test_piped_sweep_prints_progress_lines_and_a_summary(tmp_path):
    r = hil("sweep", SHORT, "--offsets", "50,125,200", "--seeds", "1", "--workers", "1", "--no-rerun",
            "--store", tmp_path / "s", cwd=tmp_path, columns="80")
    assert r.returncode == 0, r.stderr
    lines = r.stderr.splitlines()
    assert lines and all(LINE.match(line) for line in lines), r.stderr   # no blank line where a bar would be
    assert [LINE.match(line).group(1) for line in lines] == ["1", "2", "3"]
    assert lines[-1].startswith("sweep: 3/3 done (3 passed, 0 failed) in ")
    last = r.stdout.splitlines()[-1]
    assert re.fullmatch(r"3 runs: 3 passed, 0 failed in [\d.]+ s wall, [\d.]+ runs/s", last), last
    assert r.stdout.splitlines()[0] == "3 runs of short on 1 local worker"
    assert max(len(line) for line in r.stdout.splitlines()) <= 80


# --------------------------------------------------------------------------- numbers
@pytest.mark.parametrize("x, unit, text", [
    (0.81193, "mm", "0.8"), (129.04, "mm", "129.0"), (-0.04, "mm", "0.0"), (13.0341, "s", "13.03"),
    (0.04864, "%", "0.05"), (0.94012, "m/s", "0.940"), (0.97614, "", "0.976"), (2.0, "#", "2"), (1.5, "lap", "1.5"),
    (12345.678, "furlong", "1.235e+04"), (None, "mm", "—"), (float("inf"), "mm", "∞"),
])
def test_number_digits_per_quantity(x, unit, text):
    assert numbers.number(x, unit) == text


def test_quantities_means_and_plurals():
    assert numbers.quantity(1, "lap") == "1 lap" and numbers.quantity(2, "lap") == "2 laps"
    assert numbers.quantity(60.04, "mm") == "60.0 mm" and numbers.quantity(0.976, "") == "0.976"
    assert numbers.mean_sem(12.04, 0.31, 7, "mm") == "12.0 ± 0.3 mm (± SEM, n = 7)"
    assert numbers.mean_sem(12.04, 0.31, 7, "mm", say_n=False) == "12.0 ± 0.3 mm"
    assert numbers.mean_sem(26.77, 0.0, 1, "s") == "26.77 s (n = 1)"          # n = 1: no ±
    assert numbers.mean_sem(None, None, 0, "s") == "—"
    assert numbers.sem_header(7) == "mean ± SEM, n = 7" and "no ±" in numbers.sem_header(1)
    assert numbers.plural(1, "run") == "1 run" and numbers.plural(0, "run") == "0 runs"
    assert numbers.signed(1.23, "mm") == "+1.2" and numbers.signed(-0.31, "mm") == "−0.3"
    assert numbers.signed(-0.01, "mm") == "0.0" and numbers.signed(float("nan")) == "—"
    assert [numbers.duration(s) for s in (0.42, 12.4, 185, 3720)] == ["0.4 s", "12 s", "3 min 5 s", "1 h 2 min"]


def test_metric_units_from_names():
    assert [numbers.metric_unit(m) for m in ("mapping_error_mean_mm", "lap_time_s", "corner_speed_mps",
                                             "max_lateral_accel_mps2", "map_length_error_pct", "lap_time.s",
                                             "velocity_profile.corner_ratio", "target_link.faults")] == [
        "mm", "s", "m/s", "m/s²", "%", "s", "", numbers.UNKNOWN]


def test_a_value_beside_its_limit_gets_the_digits_that_tell_them_apart():
    assert numbers.verdict_value(60.04, 60.0, "mm") == "60.04 mm"        # not "60.0 mm" beside "≤ 60 mm"
    assert numbers.verdict_value(59.99, 60.0, "mm") == "59.99 mm"
    assert numbers.verdict_value(60.0, 60.0, "mm") == "60.0 mm"
    assert numbers.verdict_value(10.17, 63.5, "mm") == "10.2 mm"
    assert numbers.verdict_value(1.27, 1.28722, "mm") == "1.27 mm"       # not "1.3 mm" beside "≤ 1.28722 mm"
    assert numbers.verdict_value(1.2873, 1.28722, "mm") == "1.3 mm"        # above it either way
    assert numbers.verdict_value(1.0, 2.0, "lap", "eq") == "1 of 2 laps"
    assert numbers.verdict_value(1.0, 1.0, "lap", "eq") == "1 of 1 laps"       # as Verdict.value_text says
    assert numbers.verdict_value(None, 2.0, "lap", "eq") == ""
    assert numbers.verdict_limit(2.0, "lap", "eq") == "= 2 laps"
    assert numbers.verdict_limit(1.0, "lap", "eq") == "= 1 lap"
    assert numbers.verdict_limit(63.49999999, "mm") == "≤ 63.5 mm"
    assert numbers.verdict_limit(0.001, "mm") == "≤ 0.001 mm"
    assert numbers.verdict_limit((0.5, 1.5), "", "range") == "in [0.5, 1.5]"
    assert numbers.broken_limit(150, "mm") == "> 150 mm" and numbers.broken_limit(2, "lap", "eq") == "≠ 2 laps"
    assert numbers.verdict_unit("sign_changes", "") == numbers.COUNT
    assert numbers.verdict_unit("corner_ratio", "") == "" and numbers.verdict_unit("mean_mm", "mm") == "mm"


# --------------------------------------------------------------------------- the demo's viewer command
def test_the_demo_prints_a_viewer_command_that_runs_as_written(tmp_path, monkeypatch):
    from hil.commands import demo

    bin_dir = tmp_path / ".venv" / "bin"
    bin_dir.mkdir(parents=True)
    (bin_dir / "rerun").write_text("#!/bin/sh\n")
    monkeypatch.setattr(sys, "executable", str(bin_dir / "python"))
    monkeypatch.chdir(tmp_path)
    assert demo.viewer_command(Path("out/demo/default/l125-s1.rrd")) == ".venv/bin/rerun out/demo/default/l125-s1.rrd"
    (bin_dir / "rerun").unlink()
    monkeypatch.setenv("PATH", str(tmp_path / "nowhere"))
    assert demo.viewer_command(tmp_path / "my recs" / "a.rrd") == ".venv/bin/python -m rerun 'my recs/a.rrd'"
