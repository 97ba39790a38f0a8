"""`hil compare` over seeds on real runs (docs/regression.md): the default scenario at l = 125 mm,
seeds 1–10, the reference firmware against a no-op change and against a real defect; the C
controller against the Python reference; null, n/a and missing values; one seed."""

from __future__ import annotations

import fcntl
import json
import os
import re
import shutil
import warnings
from pathlib import Path

import pytest

from hil import cli
from hil.results import write_results

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "scenarios" / "default.yaml"
SHORT = ROOT / "tests" / "data" / "qemu" / "short.yaml"     # 1.7 m, mapping + fast lap
VARIANTS = ROOT / "tests" / "data" / "stats" / "variants.py"
ROW = re.compile(r"REGRESSED default l=125 mm (\S+): .* Δ (\S+) \[(\S+), (\S+)\] \(95 % CI\), p = (\S+) \(paired t, "
                 r"10 seeds\)")


@pytest.fixture(autouse=True)
def wide_console(monkeypatch):
    """The tables as a wide terminal shows them (at 80 columns they go vertical: tests/test_terminal.py)."""
    monkeypatch.setenv("COLUMNS", "200")


def hil(*args) -> int:
    return cli.main([str(a) for a in args])


@pytest.fixture(scope="module")
def default_runs(tmp_path_factory) -> dict[str, Path]:
    """Results files of the default scenario at l = 125 mm, seeds 1–10: the reference firmware, the
    line_kp × (1 + 1e-9) subclass and the 0.5 %-wider-wheel-base subclass (30 runs).

    Under pytest-xdist the workers share one set (in the session's base folder, under a lock),
    so the 30 runs are made once per session however the tests are distributed."""
    shared = os.environ.get("PYTEST_XDIST_WORKER") is not None
    out = tmp_path_factory.getbasetemp().parent / "default-runs" if shared else tmp_path_factory.mktemp("runs")
    out.mkdir(exist_ok=True)
    files = {name: out / f"{name}.json" for name in ("ref", "nudged", "wide")}
    with open(out / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        for name, target in (("ref", "ref"), ("nudged", f"python:{VARIANTS}:NudgedKp"),
                             ("wide", f"python:{VARIANTS}:WideWheelBase")):
            if not files[name].is_file():
                code = hil("sweep", DEFAULT, "--offsets", "125", "--seeds", "10", "--target", target, "--workers",
                           "2", "--no-rerun", "--store", out / "store", "--json", files[name])
                assert code in (0, 1)
    return files


def edited(runs_file: Path, tmp_path: Path, edit) -> Path:
    """A copy of a results file with ``edit(run)`` applied to every run."""
    runs = json.loads(runs_file.read_text())["runs"]
    for run in runs:
        edit(run)
    path = tmp_path / f"edited-{len(list(tmp_path.iterdir()))}.json"
    write_results(path, runs, complete=True)
    return path


def spec(run: dict, name: str) -> dict:
    return next(s for s in run["specs"] if f"{s['name']}.{s['measurement']}" == name)


# --------------------------------------------------------------------------- the must-show pair
def test_a_no_op_change_is_not_a_regression(default_runs, tmp_path, capsys):
    md = tmp_path / "comment.md"
    assert hil("compare", default_runs["ref"], default_runs["nudged"], "--markdown", md) == 0
    out = capsys.readouterr().out
    assert "default l=125 mm: 10 paired seeds (1–10), paired t-test" in out
    assert "REGRESSED" not in out and "no regression in 1 scenario/offset group(s), alpha 0.01" in out
    row = next(line for line in out.splitlines() if "mapping_error_mean_mm" in line)
    assert row.rstrip().endswith("~ │") and " ± " in row
    assert "✅ no regression" in md.read_text()


def test_a_wider_wheel_base_regresses_mapping_error_with_its_interval_and_p_value(default_runs, tmp_path, capsys):
    md = tmp_path / "comment.md"
    assert hil("compare", default_runs["ref"], default_runs["wide"], "--markdown", md) == 1
    out = capsys.readouterr().out
    found = {m.group(1): [float(x) for x in m.groups()[1:]] for m in ROW.finditer(out)}
    delta, low, high, p = found["mapping_error_mean_mm"]
    assert 0 < low < delta < high and p < 0.01 and low > 1.0   # a clear rise, beyond its 10 % tolerance
    assert "shape_error.mean_mm: passed 10/10 → 0/10 seeds" in out   # the spec's pass rate collapsed
    text = md.read_text()
    assert "❌ **" in text and "`mapping_error_mean_mm`" in text and "❌ REGRESSED" in text
    # the rank test agrees: 10 seeds, every difference positive, p = 2/2¹⁰
    assert hil("compare", default_runs["ref"], default_runs["wide"], "--test", "rank") == 1
    assert "Wilcoxon signed-rank" in capsys.readouterr().out


def test_identical_runs_are_identical_on_every_quantity(default_runs, capsys):
    assert hil("compare", default_runs["ref"], default_runs["ref"]) == 0
    out = capsys.readouterr().out
    assert "quantities identical on every seed" in out and "pass rates" not in out


def test_unpaired_seeds_use_welch(default_runs, tmp_path, capsys):
    runs = json.loads(default_runs["ref"].read_text())["runs"]
    first, second = tmp_path / "a.json", tmp_path / "b.json"
    write_results(first, [r for r in runs if r["seed"] <= 5], complete=True)
    write_results(second, [r for r in runs if r["seed"] > 5], complete=True)
    assert hil("compare", first, second) == 0
    assert "unpaired: baseline seeds 1–5, candidate seeds 6–10, Welch t-test" in capsys.readouterr().out


# --------------------------------------------------------------------------- null, n/a, missing
def test_null_lap_times_na_and_missing_verdicts_are_absent_not_errors(default_runs, tmp_path, capsys):
    def edit(run):
        if run["seed"] == 3:   # the lap did not finish: no lap time, and the laps helper's "n/a" verdict
            run["metrics"]["lap_time_s"] = None
            spec(run, "lap_time.s").update(passed=None, value=None, detail="the lap did not finish")
        if run["seed"] == 4:   # a verdict the candidate does not give at all
            run["specs"] = [s for s in run["specs"] if s["name"] != "shape_error"]
    cand = edited(default_runs["ref"], tmp_path, edit)
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # nothing from scipy reaches the user
        assert hil("compare", default_runs["ref"], cand) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("│ lap_time_s"))
    assert "no value on seed(s) 3; a value on 9/10 seeds, was 10/10, Fisher p = 1" in row and "~" in row
    assert "lap_time.s" not in out and "shape_error.mean_mm" not in out   # 10/10 → 9/9: no change in the rates


def test_a_value_lost_on_every_seed_is_a_regression(default_runs, tmp_path, capsys):
    cand = edited(default_runs["ref"], tmp_path, lambda run: run["metrics"].update(lap_time_s=None))
    assert hil("compare", default_runs["ref"], cand) == 1
    out = capsys.readouterr().out
    assert re.search(r"REGRESSED default l=125 mm lap_time_s: [\d.]+ ± [\d.]+ → —; no value on seed\(s\) 1–10; "
                     r"a value on 0/10 seeds, was 10/10, Fisher p = 1.1e-05", out), out


def test_one_flipped_seed_is_reported_five_are_a_regression(default_runs, tmp_path, capsys):
    def flip(seeds):
        def edit(run):
            if run["seed"] in seeds:
                spec(run, "mapping_error.mean_mm")["passed"] = False
        return edited(default_runs["ref"], tmp_path, edit)

    assert hil("compare", default_runs["ref"], flip({7})) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if "mapping_error.mean_mm" in line)
    assert re.search(r"│ +10/10 │ +9/10 │ +1 │ +7 │", row) and "REGRESSED" not in row
    assert hil("compare", default_runs["ref"], flip({3, 4, 5, 6, 7})) == 1
    assert ("REGRESSED default l=125 mm mapping_error.mean_mm: passed 10/10 → 5/10 seeds (Fisher p = 0.033), "
            "flipped on seed(s) 3–7") in capsys.readouterr().out


# --------------------------------------------------------------------------- few seeds
def test_a_single_seed_compares_per_seed_as_before_with_a_warning(default_runs, tmp_path, capsys):
    one = {name: edited(path, tmp_path, lambda run: None) for name, path in default_runs.items()}
    for path in one.values():
        runs = json.loads(path.read_text())["runs"]
        write_results(path, [r for r in runs if r["seed"] == 1], complete=True)
    from hil.compare import compare_run, load_tolerances
    from hil.store import load_runs

    [base], [cand] = load_runs(one["ref"]), load_runs(one["wide"])
    deltas, changes = compare_run(base, cand, load_tolerances())
    expected = len([d for d in deltas if d.regressed] + [c for c in changes if c.regressed])
    assert expected > 0
    assert hil("compare", one["ref"], one["wide"]) == 1
    captured = capsys.readouterr()
    assert f"{expected} regression(s)" in captured.out and "1 seed(s) in common (1), compared per seed" in captured.out
    assert ("hil: warning: default l=125 mm: 1 seed(s): no noise estimate, compared per seed with today's "
            "tolerance bands; run ≥ 5 seeds per side") in captured.err


@pytest.mark.parametrize("args, message", [(["--alpha", "0"], "--alpha: 0 is not a significance level"),
                                           (["--alpha", "1.5"], "--alpha: 1.5 is not a significance level")])
def test_bad_alpha_is_one_line_exit_2(default_runs, capsys, args, message):
    assert hil("compare", default_runs["ref"], default_runs["nudged"], *args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


# --------------------------------------------------------------------------- the C controller
def test_the_c_controller_is_no_regression_of_the_python_reference_over_5_seeds(tmp_path, capsys):
    """The host build of the C controller (float32) over a socat pty against the Python reference
    (float64), 5 seeds of the short course with both laps: nothing is REGRESSED that is not significant."""
    if shutil.which("socat") is None or shutil.which("gcc") is None:
        pytest.skip("socat and gcc are needed (tools/system-deps.sh installs them)")
    from support.ptys import process, pty_pair

    from hil.commands.firmware import build
    from hil.compare import compare_runs, load_tolerances
    from hil.store import load_runs

    board = build(tmp_path / "board", "host")[1]
    files = {"ref": tmp_path / "ref.json", "c": tmp_path / "c.json"}
    common = ("--seeds", "5", "--workers", "1", "--no-rerun", "--store", tmp_path / "store")
    assert hil("sweep", SHORT, *common, "--json", files["ref"]) == 0
    with pty_pair() as (rig, port, _), process([str(board), port], ready="lf_board:"):
        # a busy machine can delay a reply past the link timeout: a resend (a target_link fault, the run's
        # own verdict), the same results in lockstep; the comparison is what is tested here
        assert hil("sweep", SHORT, *common, "--target", f"serial:{rig}?timeout_ms=2000", "--json", files["c"]) in (0, 1)
    assert all(run["completed"] for run in load_runs(files["c"]))
    capsys.readouterr()
    assert hil("compare", files["ref"], files["c"]) == 0
    assert "qemu-short l=125 mm: 5 paired seeds (1–5), paired t-test" in capsys.readouterr().out
    comp = compare_runs(load_runs(files["ref"]), load_runs(files["c"]), load_tolerances())
    [group] = comp.groups
    assert group.statistical and group.paired and {r["firmware"]["name"] for r in load_runs(files["c"])} == {
        "lf_controller_c"}
    assert all(q.diff.p < comp.alpha for q in group.quantities if q.regressed)
