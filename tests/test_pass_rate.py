"""``run.min_pass_rate``: a scenario passes at an offset when enough of its seeds pass, in ``hil run``,
``hil sweep`` and the pytest plugin (the ``-seeds-`` item, in process and under ``-n 2``), and
``--hil-baseline`` compares a scenario's seeds over seeds. Real runs of the 1.7 m course."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

import hil.api  # noqa: F401  (pytester in-process runs: import extension modules once)
from hil import cli
from hil.pass_rate import judge_seeds, required, seed_failures

pytest_plugins = ["pytester"]

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "tests" / "data" / "e2e" / "short.yaml"
VARIANTS = ROOT / "tests" / "data" / "stats" / "variants.py"


def hil(*args) -> int:
    return cli.main([str(a) for a in args])


def scenario(folder: Path, min_pass_rate: float, limit_mm: float | None = None, seeds: int = 10) -> Path:
    path = folder / "noisy.yaml"
    specs = f"specs:\n  mapping_error: {{max_mean_mm: {limit_mm}, max_max_mm: 150}}\n" if limit_mm else ""
    path.write_text(f"schema_version: 1\nname: noisy\nextends: {SHORT}\n"
                    f"run: {{seeds: {seeds}, min_pass_rate: {min_pass_rate}}}\n{specs}")
    return path


@pytest.fixture(scope="module")
def split(tmp_path_factory) -> tuple[float, list[int]]:
    """A mapping-error limit that 2 of seeds 1–10 fail (between the 8th and 9th value: measured, so it
    holds for any firmware), and those two seeds."""
    folder = tmp_path_factory.mktemp("measure")
    out = folder / "runs.json"
    assert hil("run", scenario(folder, 1.0), "--no-rerun", "--json", out) == 0
    runs = json.loads(out.read_text())["runs"]
    errors = sorted((r["metrics"]["mapping_error_mean_mm"], r["seed"]) for r in runs)
    assert errors[7][0] < errors[8][0]
    return (errors[7][0] + errors[8][0]) / 2, sorted(seed for _, seed in errors[8:])


def test_required_seeds_and_failures():
    assert [required(r, 10) for r in (1.0, 0.9, 0.85, 0.8, 0.0)] == [10, 9, 9, 8, 0]
    assert required(0.7, 10) == 7 and required(1 / 3, 3) == 1
    record = {"completed": False, "specs": [{"name": "lap_time", "measurement": "s", "passed": None},
                                            {"name": "lap_completed", "measurement": "off_line", "passed": False}]}
    assert seed_failures(record) == ["lap_completed.off_line"]     # n/a (null) is no failure
    assert seed_failures({"completed": False, "specs": []}) == ["run did not complete"]
    [v] = judge_seeds([{"scenario": "s", "offset_mm": 1, "seed": s, "completed": True, "specs": []}
                       for s in (1, 2)], 1.0)
    assert v.ok and v.passed == 2


@pytest.mark.parametrize("rate, code", [(0.8, 0), (0.9, 1)])
def test_hil_run_passes_an_offset_on_enough_seeds(split, tmp_path, capsys, monkeypatch, rate, code):
    limit, failing = split
    monkeypatch.setenv("COLUMNS", "200")  # the seeds' line unwrapped (piped output is COLUMNS wide)
    assert hil("run", scenario(tmp_path, rate, limit), "--no-rerun") == code
    out = capsys.readouterr().out
    a, b = failing
    verdict = "PASS" if code == 0 else "FAIL"
    needs = 8 if rate == 0.8 else 9
    assert (f"l=125 mm: 8/10 seeds pass (min_pass_rate {rate:g}: ≥ {needs}) {verdict}; failing: "
            f"seed {a} (mapping_error.mean_mm), seed {b} (mapping_error.mean_mm)") in out


def test_hil_sweep_table_shows_the_seeds_that_pass(split, tmp_path, capsys, monkeypatch):
    limit, failing = split
    monkeypatch.setenv("COLUMNS", "200")  # the table and the seeds' line as a wide terminal shows them
    assert hil("sweep", scenario(tmp_path, 0.8, limit), "--workers", "2", "--no-rerun", "--store", tmp_path / "s") == 0
    out = capsys.readouterr().out
    assert re.search(r"│ +125 │.*│ +8/10 seeds │", out), out
    assert f"failing: seed {failing[0]} (mapping_error.mean_mm)" in out
    assert hil("sweep", scenario(tmp_path, 0.9, limit), "--workers", "2", "--no-rerun", "--store", tmp_path / "s") == 1
    assert "8/10 seeds FAIL" in capsys.readouterr().out


# --------------------------------------------------------------------------- pytest plugin
def _pytest(pytester, *args, xdist: bool = False):
    common = ("-p", "no:cacheprovider", "-o", "addopts=", "--hil-scenarios", "scen", "-rfx")
    if xdist:
        return pytester.runpytest_subprocess(*args, *common, "-n", "2", timeout=300)
    return pytester.runpytest_inprocess(*args, *common)


@pytest.mark.parametrize("xdist", [False, True], ids=["in-process", "xdist-2"])
def test_plugin_judges_the_seeds_together(split, pytester, xdist):
    limit, failing = split
    scen = pytester.mkdir("scen")
    scenario(scen, 0.8, limit)
    r = _pytest(pytester, xdist=xdist)
    r.assert_outcomes(passed=9, xfailed=2)          # 8 seeds + the -seeds- item; 2 seeds allowed to fail
    text = r.stdout.str()
    assert f"seed {failing[0]} failed (mapping_error.mean_mm" in text and "judges the seeds together" in text
    scenario(scen, 0.9, limit)
    r = _pytest(pytester, xdist=xdist)
    r.assert_outcomes(passed=8, xfailed=2, failed=1)
    r.stdout.fnmatch_lines([f"*noisy l=125 mm: 8/10 seeds pass (min_pass_rate 0.9: ≥ 9) FAIL; failing: seed "
                            f"{failing[0]} (mapping_error.mean_mm), seed {failing[1]} (mapping_error.mean_mm)*"])
    assert "FAILED scen/noisy.yaml::l125-seeds-ref" in r.stdout.str()


def test_a_rate_of_one_keeps_todays_items(split, pytester):
    limit, _ = split
    scenario(pytester.mkdir("scen"), 1.0, limit)
    r = _pytest(pytester, "--collect-only", "-q")
    assert "l125-seeds-ref" not in r.stdout.str()
    _pytest(pytester).assert_outcomes(passed=8, failed=2)


def test_plugin_baseline_compares_over_seeds(pytester, tmp_path):
    scen = pytester.mkdir("scen")
    path = scenario(scen, 1.0, seeds=5)
    store = tmp_path / "baseline"
    assert hil("sweep", path, "--workers", "2", "--no-rerun", "--store", store) == 0
    r = _pytest(pytester, "--hil-baseline", str(store), "--hil-target", f"python:{VARIANTS}:NudgedKp", xdist=True)
    r.assert_outcomes(passed=6)                      # a no-op change: 5 seeds and the -seeds- item pass
    r = _pytest(pytester, "--hil-baseline", str(store), "--hil-target", f"python:{VARIANTS}:LineKp08", xdist=True)
    r.assert_outcomes(passed=5, failed=1)            # the seeds pass their specs; over seeds, a regression
    text = r.stdout.str()
    assert "regressed against the baseline in" in text and "5 paired seeds (1–5), paired t-test" in text
    assert re.search(r"noisy l=125 mm max_lateral_error_mm: .* Δ \+[\d.]+ \[\+[\d.]+, \+[\d.]+\] \(95 % CI\), "
                     r"p = [\d.e-]+ \(paired t, 5 seeds\)", text), text
