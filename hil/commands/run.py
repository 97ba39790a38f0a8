"""``hil run SCENARIO``: run a scenario's offsets × seeds, print verdicts, write results."""

from __future__ import annotations

import sys
from pathlib import Path

from rich.console import Console
from rich.markup import escape

from hil import feasibility, numbers, terminal
from hil.api import RunInterrupted, RunReport, record_run, run_plan, with_track
from hil.commands import SUMMARIES
from hil.errors import HilError
from hil.output_paths import RESULTS_HEAD, RRD_HEAD, check_output, default_output
from hil.pass_rate import judge_seeds
from hil.plant import with_plant
from hil.results import write_results
from hil.runner import RunPlan, check_offsets, check_seed, expand_runs
from hil.scenario_loader import load_scenario
from hil.store import check_store, save
from hil.targets import make_target

VERDICT_STYLE = {"PASS": "[green]PASS[/]", "FAIL": "[red]FAIL[/]", "n/a": "[dim]n/a[/]"}


def register(sub) -> None:
    p = sub.add_parser("run", help=SUMMARIES["run"],
                       description="Run a scenario (one run per offset × seed) and print the verdicts. "
                                   "Exit 0 all specs pass, 1 a spec failed, 2 bad input.")
    p.add_argument("scenario", type=Path, help="scenario YAML file")
    p.add_argument("--target", default="ref", help="firmware target (default: ref, the reference firmware)")
    p.add_argument("--offset", type=float, metavar="MM", help="run only this sensor-bar offset (mm)")
    p.add_argument("--seed", type=int, metavar="N", help="run only this seed")
    p.add_argument("--track", type=Path, metavar="FILE", help="replace the track by a point file or a scenario's track")
    closure = p.add_mutually_exclusive_group()
    closure.add_argument("--closed", action="store_const", const=True, dest="closed",
                         help="--track point file: the course is a loop (default: found from its ends)")
    closure.add_argument("--open", action="store_const", const=False, dest="closed",
                         help="--track point file: the course is open")
    p.add_argument("--plant", metavar="python|fmu[:PATH]", help="replace the scenario's plant: python, "
                   "its plant.fmu, or the FMU at PATH (docs/fmu.md)")
    p.add_argument("--json", type=Path, metavar="FILE", help="write the results file")
    p.add_argument("--store", type=Path, metavar="DIR", help="also write each run into this results store")
    rec = p.add_mutually_exclusive_group()
    rec.add_argument("--rerun", type=Path, metavar="FILE", help="recording path (.rrd); several runs get a suffix")
    rec.add_argument("--no-rerun", action="store_true", help="do not write Rerun recordings")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="several runs: every run's verdict table (default: a line per run, tables of failing runs)")
    p.set_defaults(func=main)


def recording_path(plan: RunPlan, requested: Path | None, several: bool) -> Path:
    """Where a run's ``.rrd`` goes: the requested file, suffixed when several runs share it."""
    stem = f"l{plan.offset_mm:g}-s{plan.seed}"
    if requested is None:  # inside out/ whatever the scenario's name holds
        return default_output(plan.loaded.scenario.name, f"{stem}.rrd")
    return requested.with_name(f"{requested.stem}-{stem}{requested.suffix or '.rrd'}") if several else requested


def plans_from_args(args) -> list[RunPlan]:
    loaded = load_scenario(args.scenario)
    if args.closed is not None and args.track is None:
        raise HilError("--closed/--open: only with --track FILE")
    if args.track is not None:
        loaded, note = with_track(loaded, args.track, args.closed)
        print(note)
    if args.plant is not None:
        loaded = with_plant(loaded, args.plant)
    make_target(args.target).close()  # bad target text fails before any run
    offsets = [args.offset] if args.offset is not None else None
    check_offsets(loaded, offsets or (), "--offset")
    if args.seed is not None:
        check_seed(args.seed, "--seed")
    seeds = [args.seed] if args.seed is not None else None
    check_output("--json", args.json, RESULTS_HEAD)
    check_output("--rerun", args.rerun, RRD_HEAD)
    check_store(args.store)
    plans = expand_runs(loaded, args.target, offsets, seeds)
    if not args.no_rerun and (args.store is None or args.rerun is not None):
        for plan in plans:  # the default and the suffixed recordings replace only recordings
            check_output("--rerun" if args.rerun else "recording", recording_path(plan, args.rerun, len(plans) > 1),
                         RRD_HEAD)
    return plans


VERDICT_HEADERS = ("spec", "value", "limit", "where", "verdict")


def verdict_rows(report: RunReport) -> list[list[str]]:
    """One row per verdict: the value with its quantity's digits, the limit, where, PASS/FAIL/n/a."""
    rows = []
    for v in report.verdicts:
        unit = numbers.verdict_unit(v.measurement, v.unit)
        rows.append([escape(f"{v.name}.{v.measurement}"),
                     numbers.verdict_value(v.value, v.limit, unit, v.comparator) if v.applicable else "",
                     numbers.verdict_limit(v.limit, unit, v.comparator), numbers.where(v.where_s_m, v.where_t_s),
                     VERDICT_STYLE[v.result]])
    return rows


def verdict_title(report: RunReport) -> str:
    plan, outcome = report.outcome.plan, report.outcome
    status = "PASS" if report.passed else "FAIL"
    return f"{plan.label}  {status}  ({outcome.identity.name} {outcome.identity.version})"


def verdict_table(report: RunReport):
    """The run's verdict table as a rich table (``print_verdicts`` switches it to a vertical layout
    when the console is too narrow)."""
    return terminal.table(verdict_title(report), VERDICT_HEADERS, verdict_rows(report), right=("value", "limit"))


def print_verdicts(console: Console, report: RunReport) -> None:
    """The run's verdict table (vertical when the console is too narrow for it), then the details."""
    terminal.print_table(console, verdict_title(report), VERDICT_HEADERS, verdict_rows(report),
                         right=("value", "limit"), lead=VERDICT_HEADERS.index("verdict"),
                         bare=("value", "limit", "where"))
    for name, detail in dict.fromkeys((v.name, v.detail) for v in report.verdicts if v.detail):
        terminal.say(console, f"  {name}: {detail}")


def run_line(report: RunReport) -> str:
    """One line of a passing run among several: PASS, offset and seed, the verdict counts, sim and wall time."""
    verdicts, plan = report.verdicts, report.outcome.plan
    counts = [f"{sum(v.result == r for v in verdicts)} {word}" for r, word in
              (("PASS", "passed"), ("FAIL", "failed"), ("n/a", "n/a")) if any(v.result == r for v in verdicts)]
    timing = report.record["timing"]
    return (f"{'PASS' if report.passed else 'FAIL'}  l={plan.offset_mm:g} mm, seed {plan.seed}: "
            f"specs {', '.join(counts)}; {numbers.number(timing['sim_time_s'], 's')} s simulated, "
            f"{numbers.number(timing['wall_time_s'], 's')} s wall")


def main(args) -> int:
    plans = plans_from_args(args)
    for warning in feasibility.warnings(plans[0].loaded, [plan.offset_mm for plan in plans]):
        print(f"{args.scenario}: warning: {warning}", file=sys.stderr)
    console = terminal.console()
    several = len(plans) > 1
    if several:
        console.print(escape(f"{numbers.plural(len(plans), 'run')} of {plans[0].loaded.scenario.name} on "
                             f"{args.target}" + ("" if args.verbose else " (verdicts of failing runs; -v: of all)")))
    records = []
    recordings: list[Path] = []
    complete = False
    try:
        for plan in plans:
            recorded_in_store = args.store is not None and args.rerun is None
            rec = None if args.no_rerun or recorded_in_store else recording_path(plan, args.rerun, several)
            try:
                report = run_plan(plan)
            except RunInterrupted as stop:  # keep the interrupted run's record (and recording)
                report = stop.report
            records.append(report.record)  # before the recording: Ctrl-C while writing it keeps the run
            if rec is not None:
                try:
                    record_run(report, rec)
                except OSError as err:
                    raise HilError(f"--rerun: cannot write '{rec}': {err.strerror or err}") from None
            if args.store is not None and not report.outcome.interrupted:
                save(report, args.store, rerun=recorded_in_store and not args.no_rerun)
                rec = report.recording
            if rec:
                recordings.append(Path(rec))
            if several and report.passed and not args.verbose:
                console.print(escape(run_line(report)), style="green" if console.is_terminal else None)
            else:
                print_verdicts(console, report)
                timing = report.record["timing"]
                terminal.say(console, f"  {timing['steps']} steps, {numbers.number(timing['sim_time_s'], 's')} s "
                             f"simulated in {numbers.number(timing['wall_time_s'], 's')} s wall"
                             + (f", recording {rec}" if rec else ""))
            realtime = report.outcome.link_summary.get("realtime")
            if realtime:
                terminal.say(console, f"  real time: {realtime['replies']} replies to "
                             f"{report.outcome.link_summary['frames']} frames, {realtime['missed_deadlines']} missed "
                             f"deadlines, latency median {realtime['median_ms']:.2f} ms, p99 {realtime['p99_ms']:.2f} "
                             f"ms, max {realtime['max_ms']:.2f} ms")
            if report.outcome.interrupted:
                raise KeyboardInterrupt
        complete = True
    finally:
        if args.json is not None:
            try:
                write_results(args.json, records, complete)
            except OSError as err:
                raise HilError(f"--json: cannot write '{args.json}': {err.strerror or err}") from None
    ok = print_seed_verdicts(console, records, plans[0].loaded.scenario.run.min_pass_rate)
    if several and len(recordings) > 1:
        console.print(escape(f"recordings: {len(recordings)} in {_common_folder(recordings)}"))
    terminal.say(console, terminal.summary_line(records), style=None if ok else "red")
    return 0 if ok else 1


def _common_folder(paths: list[Path]) -> Path:
    import os

    return Path(os.path.commonpath([str(p.parent) for p in paths]))


def print_seed_verdicts(console: Console, records: list[dict], min_pass_rate: float) -> bool:
    """Judge each offset over its seeds (``run.min_pass_rate``); print it where there are several
    seeds or a rate below 1. True when every offset passes."""
    verdicts = judge_seeds(records, min_pass_rate)
    for v in verdicts:
        if len(v.seeds) > 1 or min_pass_rate < 1:
            terminal.say(console, v.describe(), style=None if v.ok else "red")
    return all(v.ok for v in verdicts)
