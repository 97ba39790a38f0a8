"""``hil demo``: the main job — the default scenario and the thesis experiments.

1. ``scenarios/default.yaml`` on the reference firmware, with its recording.
2. Experiment 5.1: gains tuned at 200 mm run at 50 mm through right angles,
   without and with offset scheduling (eq. 2.20).
3. Experiment 5.2: offsets 50…200 mm × 7 seeds, mapping and shape error.
4. Experiment 5.4: corner speed (eq. 4.1) per offset on an arc-heavy track.
Then a summary plot and a results file.
"""

from __future__ import annotations

import os
import shlex
import shutil
import sys
from pathlib import Path

from rich.markup import escape

from hil import numbers, terminal
from hil.api import run_plan
from hil.commands import SUMMARIES
from hil.commands.run import print_verdicts
from hil.commands.sweep import where_text
from hil.errors import HilError
from hil.experiments import TRACES, by_offset, keep_trace, summary_plot
from hil.results import write_results
from hil.runner import RunPlan, expand_runs
from hil.scenario_loader import load_scenario
from hil.sweep import Job, run_jobs

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def register(sub) -> None:
    p = sub.add_parser("demo", help=SUMMARIES["demo"],
                       description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder (default out/demo)")
    p.add_argument("--workers", type=int, default=None, help="processes for the sweeps (default: all cores)")
    p.add_argument("--scenarios", type=Path, default=SCENARIOS, help="scenario folder (default: the shipped one)")
    p.set_defaults(func=main)


def _load(folder: Path, name: str):
    path = folder / name
    if not path.is_file():
        raise HilError(f"demo: missing scenario '{path}'")
    return load_scenario(path)


def _fast_lap(record: dict) -> str:
    """How a run's fast lap ended: its time, or why and where it stopped."""
    lap = next((lap for lap in record.get("laps", []) if lap["phase"] == "fast"), None)
    if lap is None:
        return "not run"
    if lap["completed"]:
        return f"{lap['time_s']:.2f} s"
    stop: dict = next((v for v in record["specs"] if v["name"] == "lap_completed"), {})
    where = stop.get("where_s_m")
    return f"{lap['stop_reason'].replace('_', ' ')}" + (f" at {numbers.where(where)}" if where is not None else "")


def _verdict_words(v) -> str:
    """``right_angle_oscillation.sign_changes 2 > 1 at s = 2.80 m`` (``≤ 1`` when it passed)."""
    if v.passed is not False:
        unit = numbers.verdict_unit(v.measurement, v.unit)
        where = numbers.where(v.where_s_m)
        return (f"{v.name}.{v.measurement} {numbers.verdict_value(v.value, v.limit, unit, v.comparator)} "
                f"{numbers.verdict_limit(v.limit, unit, v.comparator)}" + (f" at {where}" if where else ""))
    return terminal.verdict_failure(v.as_dict())


def _batch(label: str, plans: list[RunPlan], recordings: list[Path | None], workers: int | None,
           store: Path) -> list[dict]:
    """The runs of one experiment on the process pool, with a progress bar (lines when piped); each
    run's compact trace is kept in ``store`` (its recording stays where ``recordings`` says)."""
    jobs = [Job(plan, rec, store, rerun=False) for plan, rec in zip(plans, recordings)]
    with terminal.Progress(label, len(plans), where_text(None, workers, len(plans))) as progress:
        return run_jobs(jobs, workers, on_done=progress.advance)


def viewer_command(recording: Path) -> str:
    """The command that opens ``recording`` in the Rerun viewer, as a user types it here: the ``rerun``
    script installed beside this interpreter (``.venv/bin/rerun``), else one on PATH, else ``python -m rerun``."""
    beside = Path(sys.executable).parent / "rerun"
    if beside.is_file():
        program = _relative(beside)
    elif shutil.which("rerun"):
        program = "rerun"
    else:
        program = f"{shlex.quote(_relative(Path(sys.executable)))} -m rerun"
    return f"{shlex.quote(program) if ' ' not in program else program} {shlex.quote(_relative(recording))}"


def _relative(path: Path) -> str:
    """``path`` relative to the working folder when it lies inside it (``.venv/bin/rerun``), else absolute."""
    absolute = Path(os.path.abspath(path))
    try:
        return str(absolute.relative_to(Path.cwd()))
    except ValueError:
        return str(absolute)


def main(args) -> int:
    console = terminal.console()
    out: Path = args.out
    folder: Path = args.scenarios
    records: list[dict] = []

    console.rule("default scenario")
    plan = expand_runs(_load(folder, "default.yaml"))[0]
    default_rrd = out / "default" / f"l{plan.offset_mm:g}-s{plan.seed}.rrd"
    report = run_plan(plan, default_rrd)
    records.append(keep_trace(report, out / TRACES))
    print_verdicts(console, report)

    console.rule("experiment 5.1: right angles at 50 mm, gains tuned at 200 mm")
    expected = {"right-angle-unscheduled.yaml": False, "right-angle-scheduled.yaml": True}
    ok = True
    for name, should_pass in expected.items():
        plan = expand_runs(_load(folder / "thesis", name))[0]
        rep = run_plan(plan, out / "thesis" / f"{Path(name).stem}.rrd")
        records.append(keep_trace(rep, out / TRACES))
        osc = [v for v in rep.verdicts if v.name == "right_angle_oscillation"]
        print_verdicts(console, rep)
        as_expected = rep.passed == should_pass
        ok &= as_expected
        terminal.say(console, f"  expected {'PASS' if should_pass else 'FAIL'}, got {'PASS' if rep.passed else 'FAIL'}"
                     f" {'✓' if as_expected else '✗'}" + (f" ({_verdict_words(osc[0])})" if osc else ""))

    sweep_plans = expand_runs(_load(folder / "thesis", "offset-sweep.yaml"))
    seeds = len({p.seed for p in sweep_plans})
    offsets = len({p.offset_mm for p in sweep_plans})
    console.rule(f"experiment 5.2: mapping error vs offset ({offsets} offsets × {numbers.plural(seeds, 'seed')})")
    sweep = _batch("5.2", sweep_plans, [None] * len(sweep_plans), args.workers, out / TRACES)
    records += sweep
    off, mean, sem = by_offset(sweep, "mapping_error_mean_mm")
    _, shape, shape_sem = by_offset(sweep, "shape_error_mean_mm")
    count = {o: sum(r["offset_mm"] == o and r["metrics"].get("mapping_error_mean_mm") is not None for r in sweep)
             for o in off}
    console.print(f"  mean {numbers.SEM_NOTE} over seeds, n = {seeds}" if len(set(count.values())) <= 1
                  and seeds > 1 else "  mean over seeds (n per offset)")
    for o, m, e, s, se in zip(off, mean, sem, shape, shape_sem):
        n = count[o]
        note = "" if n == seeds else f" (n = {n})"
        console.print(f"  l = {o:3.0f} mm   mapping error {numbers.mean_sem(m, e, n, 'mm', say_n=False):>14}   "
                      f"shape error {numbers.mean_sem(s, se, n, 'mm', say_n=False):>13}{note}")

    console.rule("experiment 5.4: corner speed vs offset (eq. 4.1)")
    prof_plans = expand_runs(_load(folder / "thesis", "velocity-profile.yaml"))
    profile = _batch("5.4", prof_plans, [out / "thesis" / f"profile-l{p.offset_mm:g}.rrd" for p in prof_plans],
                     args.workers, out / TRACES)
    records += profile
    off_v, v_corner, _ = by_offset(profile, "corner_speed_mps")
    fast = {rec["offset_mm"]: _fast_lap(rec) for rec in profile}
    for o, v in zip(off_v, v_corner):
        console.print(escape(f"  l = {o:3.0f} mm   v_z,max = {numbers.quantity(v, 'm/s')}   "
                             f"fast lap: {fast.get(o, 'not run')}"))

    plot = summary_plot(sweep, profile, out / "summary.png", records)
    results = out / "results.json"
    write_results(results, records, complete=True)
    console.rule("written")
    console.print(escape(f"  recordings: {out}/**/*.rrd; open one with"))
    console.print(escape(f"    {viewer_command(default_rrd)}"))
    console.print(escape(f"  results:    {results}"))
    console.print(escape(f"  summary:    {plot}"))
    unexpected = [] if ok else ["an experiment did not give its expected verdict"]
    line = terminal.summary_line(records)
    if any(not r["passed"] for r in records):
        line += "; experiment 5.1 expects the unscheduled run to fail" + (f" ({unexpected[0]})" if unexpected else "")
    terminal.say(console, line, style=None if ok else "red")
    return 0 if ok else 1
