"""``hil sweep SCENARIO``: offsets × seeds on a process pool or a Dask cluster, into the results store."""

from __future__ import annotations

import os
import time
from pathlib import Path

from rich.console import Console
from rich.markup import escape

from hil import numbers, terminal
from hil.commands import SUMMARIES
from hil.errors import HilError
from hil.experiments import by_offset, over_how_many
from hil.limits import MAX_SEEDS
from hil.output_paths import RESULTS_HEAD, check_output
from hil.pass_rate import judge_seeds
from hil.plant import with_plant
from hil.results import write_results
from hil.runner import check_offsets, expand_runs
from hil.scenario_loader import load_scenario
from hil.store import check_store
from hil.sweep import Job, SweepInterrupted, add_pool_options, check_pool_options, connect, parse_offsets, run_jobs
from hil.targets import make_target

DEFAULT_STORE = Path("out/store")
SUMMARY_METRICS = (("mapping_error_mean_mm", "mapping error [mm]"), ("shape_error_mean_mm", "shape error [mm]"),
                   ("lap_time_s", "lap time [s]"))
SUMMARY_HEADERS = ("l [mm]", *(label for _, label in SUMMARY_METRICS), "passed")


def register(sub) -> None:
    p = sub.add_parser("sweep", help=SUMMARIES["sweep"],
                       description="Run a scenario at every offset × seed into the results store, on a local "
                                   "process pool or on a Dask cluster. Exit 0 all specs pass, 1 a spec failed, "
                                   "2 bad input.")
    p.add_argument("scenario", type=Path, help="scenario YAML file")
    p.add_argument("--offsets", metavar="MM", help="offsets, '50,75,100' or '50:200:25' (default: the scenario's)")
    p.add_argument("--seeds", type=int, metavar="N", help="seeds 1..N (default: the scenario's)")
    p.add_argument("--target", default="ref", help="firmware target (default: ref)")
    p.add_argument("--plant", metavar="python|fmu[:PATH]", help="replace the scenario's plant (as hil run --plant)")
    add_pool_options(p)
    p.add_argument("--store", type=Path, default=DEFAULT_STORE, metavar="DIR",
                   help=f"results store folder (default {DEFAULT_STORE})")
    p.add_argument("--json", type=Path, metavar="FILE", help="also write one results file of every run")
    p.add_argument("--no-rerun", action="store_true", help="do not write Rerun recordings into the store")
    p.set_defaults(func=main)


def _jobs(args) -> list[Job]:
    loaded = load_scenario(args.scenario)
    if args.plant is not None:
        loaded = with_plant(loaded, args.plant)
    make_target(args.target).close()  # bad target text fails before any run
    offsets = parse_offsets(args.offsets) if args.offsets is not None else None
    check_offsets(loaded, offsets or (), "--offsets")
    if args.seeds is not None and not 1 <= args.seeds <= MAX_SEEDS:
        raise HilError(f"--seeds: {args.seeds} is not a count ≥ 1 and ≤ {MAX_SEEDS}")
    check_pool_options(args.workers, args.scheduler)
    check_store(args.store)
    check_output("--json", args.json, RESULTS_HEAD)
    if args.scheduler is not None:
        connect(args.scheduler).close()  # an unreachable scheduler fails before any run
    seeds = list(range(1, args.seeds + 1)) if args.seeds is not None else None
    plans = expand_runs(loaded, args.target, offsets, seeds)
    return [Job(plan, store=args.store, rerun=not args.no_rerun) for plan in plans]


def summary_rows(records: list[dict], min_pass_rate: float = 1.0) -> tuple[str, list[list[str]]]:
    """The title and rows of the per-offset summary: mean ± SEM over seeds (n in the title, or in a cell
    whose n differs: a lap that did not finish has no time), and the seeds that pass (``run.min_pass_rate``)."""
    at: dict[float, list[dict]] = {}
    for r in records:
        at.setdefault(float(r["offset_mm"]), []).append(r)
    seeds = {len(runs) for runs in at.values()}
    n_text: int | str = seeds.pop() if len(seeds) == 1 else "the seeds of the offset"
    cells: dict[float, list[str]] = {off: [] for off in at}
    for metric, _ in SUMMARY_METRICS:
        unit = numbers.metric_unit(metric)
        stats = {float(o): (m, e) for o, m, e in zip(*by_offset(records, metric))}
        for off, row in cells.items():
            have = sum(r["metrics"].get(metric) is not None for r in at[off])
            row.append(numbers.mean_sem(*stats[off], have, unit, say_n=False).removesuffix(f" {unit}")
                       + over_how_many(at[off], metric) if off in stats else "—")
    passed = {v.offset_mm: v for v in judge_seeds(records, min_pass_rate)}
    rows = []
    for off in sorted(cells):
        v = passed[off]
        rows.append([f"{off:g}", *cells[off], f"{v.passed}/{len(v.seeds)} seeds" + ("" if v.ok else " [red]FAIL[/]")])
    return f"per offset l, over seeds: {numbers.sem_header(n_text)}", rows


def summary_table(records: list[dict], min_pass_rate: float = 1.0):
    """The per-offset summary as a rich table (:func:`print_summary` goes vertical when it does not fit)."""
    title, rows = summary_rows(records, min_pass_rate)
    return terminal.table(title, SUMMARY_HEADERS, rows, right=SUMMARY_HEADERS)


def print_summary(console: Console, records: list[dict], min_pass_rate: float = 1.0) -> None:
    title, rows = summary_rows(records, min_pass_rate)
    terminal.print_table(console, title, SUMMARY_HEADERS, rows, right=SUMMARY_HEADERS)


def where_text(scheduler: str | None, workers: int | None, jobs: int) -> str:
    """``2 local workers``, ``Dask scheduler tcp://...``: where a batch runs."""
    if scheduler:
        return f"Dask scheduler {scheduler}"
    return numbers.plural(workers or min(jobs, os.cpu_count() or 1), "local worker")


def main(args) -> int:
    jobs = _jobs(args)
    console = terminal.console()
    where = where_text(args.scheduler, args.workers, len(jobs))
    console.print(escape(f"{numbers.plural(len(jobs), 'run')} of {jobs[0].plan.loaded.scenario.name} on {where}"))
    wall0 = time.perf_counter()
    with terminal.Progress("sweep", len(jobs), where) as progress:
        try:
            records = run_jobs(jobs, args.workers, args.scheduler, progress.advance)
        except SweepInterrupted as stop:
            records, complete = stop.records, False
        else:
            complete = True
    wall = time.perf_counter() - wall0
    min_pass_rate = jobs[0].plan.loaded.scenario.run.min_pass_rate
    if records:
        print_summary(console, records, min_pass_rate)
        for v in judge_seeds(records, min_pass_rate):
            if v.failing:
                terminal.say(console, v.describe())
    if args.json is not None:
        write_results(args.json, records, complete=complete)  # after Ctrl-C: the finished runs, marked incomplete
    console.print(escape(f"store: {args.store}" + (f"; results: {args.json}" if args.json else "")))
    ok = all(v.ok for v in judge_seeds(records, min_pass_rate))
    rate = f", {len(records) / wall:.2f} runs/s" if wall > 0 and records else ""
    terminal.say(console, terminal.summary_line(records, of=len(jobs)) + f" in {numbers.duration(wall)} wall{rate}",
                 style=None if ok else "red")
    if not complete:
        raise KeyboardInterrupt
    return 0 if ok else 1
