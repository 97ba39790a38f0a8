"""``hil tune SCENARIO``: per-offset fast-lap settings by Optuna, written as a gains table (``hil.tune``)."""

from __future__ import annotations

import time
from pathlib import Path

from rich.markup import escape

from hil import numbers, terminal
from hil.commands import SUMMARIES
from hil.commands.sweep import where_text
from hil.errors import HilError
from hil.output_paths import RESULTS_HEAD, check_output
from hil.results import write_results
from hil.runner import check_offsets
from hil.scenario_loader import load_scenario
from hil.sweep import SweepInterrupted, add_pool_options, check_pool_options, connect, parse_offsets
from hil.tune import OffsetResult, TrialOutcome, gains_text, optuna_module, tune_offset

GAINS_HEAD = b"# Written by hil tune"


def register(sub) -> None:
    p = sub.add_parser("tune", help=SUMMARIES["tune"],
                       description="Search the reference firmware's fast-lap settings per offset with Optuna "
                                   "(TPE, median pruning): the shortest mean lap time with every spec passing on "
                                   "every seed. Writes firmware.gains_by_offset as a scenario file that extends "
                                   "SCENARIO. Needs the 'tune' extra. Exit 0 settings found for every offset, "
                                   "1 not for some, 2 bad input.")
    p.add_argument("scenario", type=Path, help="scenario YAML file (run.mode fast or both)")
    p.add_argument("--offsets", metavar="MM", help="offsets, '50,125,200' or '50:200:25' (default: the scenario's)")
    p.add_argument("--seeds", type=int, default=3, metavar="K", help="every trial runs seeds 1..K (default 3)")
    p.add_argument("--trials", type=int, default=40, metavar="N", help="trials per offset, resumed ones included")
    add_pool_options(p)
    p.add_argument("--batch", type=int, metavar="B", help="trials asked at a time (default: the workers, or 8)")
    p.add_argument("--out", type=Path, required=True, metavar="GAINS.yaml", help="the gains table to write")
    p.add_argument("--study", type=Path, metavar="FILE",
                   help="Optuna journal of the studies, resumed if it exists (default: GAINS.journal)")
    p.add_argument("--json", type=Path, metavar="FILE",
                   help="results file of the runs before (the scenario's settings) and after tuning, for hil report")
    p.set_defaults(func=main)


def _check(args) -> None:
    if args.out.suffix not in (".yaml", ".yml"):
        raise HilError(f"--out: '{args.out}' is not a .yaml file (the gains table is a scenario file)")
    check_output("--out", args.out, GAINS_HEAD)
    check_output("--json", args.json, RESULTS_HEAD)
    for option, value in (("--seeds", args.seeds), ("--trials", args.trials), ("--batch", args.batch)):
        if value is not None and value < 1:
            raise HilError(f"{option}: {value} is not a count ≥ 1")
    check_pool_options(args.workers, args.scheduler)


def _line(offset: float, outcome: TrialOutcome, best: float | None) -> str:
    params = " ".join(f"{k}={v:.3g}" for k, v in outcome.params.items())
    if outcome.state == "complete":
        what = f"lap {numbers.quantity(outcome.lap_time_s, 's')}"
    elif outcome.state == "pruned":
        what = (f"pruned after {numbers.plural(outcome.seeds_run, 'seed')}, mean lap "
                f"{numbers.quantity(outcome.lap_time_s, 's')}")
    else:
        what = f"failed ({outcome.why})"
    best_text = f", best {numbers.quantity(best, 's')}" if best is not None else ""
    return f"l={offset:g} mm trial {outcome.number}: {what}{best_text}  [{params}]"


def main(args) -> int:
    optuna = optuna_module()
    _check(args)
    loaded = load_scenario(args.scenario)
    if loaded.scenario.run.mode == "mapping":
        raise HilError(f"{args.scenario}: run.mode is 'mapping'; hil tune times the fast lap (mode fast or both)")
    offsets = parse_offsets(args.offsets) if args.offsets is not None else loaded.scenario.robot.offsets_mm
    check_offsets(loaded, offsets, "--offsets")
    if args.scheduler is not None:
        connect(args.scheduler).close()  # an unreachable scheduler fails before any run
    study_path = args.study or args.out.with_suffix(".journal")
    study_path.parent.mkdir(parents=True, exist_ok=True)
    from optuna.storages.journal import JournalFileBackend

    storage = optuna.storages.JournalStorage(JournalFileBackend(str(study_path)))
    seeds = list(range(1, args.seeds + 1))
    console = terminal.console()
    terminal.say(console, f"tuning {loaded.scenario.name} at {', '.join(f'{o:g}' for o in offsets)} mm: "
                 f"{numbers.plural(args.trials, 'trial')} each, seeds 1–{args.seeds}; study {study_path}")
    results: list[OffsetResult] = []
    wall0 = time.perf_counter()
    complete = True
    where = where_text(args.scheduler, args.workers, args.batch or args.trials)
    with terminal.Progress("tune", len(offsets) * args.trials, where) as progress:
        try:
            for offset in offsets:
                best: list[float] = []
                seen = [0]  # trials of this offset's study counted so far (a resumed study starts part done)

                def report(outcome: TrialOutcome, offset=offset, best=best, seen=seen) -> None:
                    if outcome.state == "complete":
                        best[:] = [min(best + [outcome.lap_time_s])]
                    console.print(escape(_line(offset, outcome, best[0] if best else None)), highlight=False)
                    if outcome.number > seen[0]:
                        progress.skip(outcome.number - seen[0])
                    seen[0] = outcome.number + 1
                    progress.update(progress.done + 1, progress.passed + (outcome.state == "complete"),
                                    progress.failed + (outcome.state == "failed"))

                results.append(tune_offset(loaded, offset, seeds, args.trials, storage, args.workers,
                                           args.scheduler, args.batch or (8 if args.scheduler else None), report))
                if seen[0] < args.trials:
                    progress.skip(args.trials - seen[0])
        except (KeyboardInterrupt, SweepInterrupted):
            complete = False
    for r in results:
        before = (numbers.quantity(r.baseline.lap_time_s, "s") if r.baseline and r.baseline.state == "complete"
                  else "failed")
        if r.best is None:
            console.print(f"l={r.offset_mm:g} mm: no settings passed every seed (scenario's settings: {before})")
        else:
            params = ", ".join(f"{k} {v:.4g}" for k, v in r.best.params.items())
            terminal.say(console, f"l={r.offset_mm:g} mm: best lap {numbers.quantity(r.best.lap_time_s, 's')} "
                         f"(scenario's settings: {before}); {params}")
    if results:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(gains_text(args.scenario, args.out, loaded.scenario.name, results, seeds))
        if args.json is not None:
            write_results(args.json, _before_after(results, args.out), complete=complete)
    terminal.say(console, f"{numbers.plural(len(results), 'offset')} in {numbers.duration(time.perf_counter() - wall0)}"
                 f" wall; gains: {args.out}" + (f"; results: {args.json}" if args.json and results else ""))
    if not complete:
        raise KeyboardInterrupt
    return 0 if all(r.best is not None for r in results) else 1


def _before_after(results: list[OffsetResult], gains: Path) -> list[dict]:
    """The runs of each study's baseline and best trial: the best ones labelled with the gains file."""
    records = []
    for r in results:
        if r.baseline is not None:
            records += r.baseline.records
        if r.best is not None and r.best is not r.baseline:
            records += [{**rec, "scenario_file": str(gains)} for rec in r.best.records]
    return records
