"""``hil budget SCENARIO``: the mapping-error budget by error source (``hil.budget``), on the sweep's pool or Dask."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from rich.markup import escape

from hil import limits, numbers, terminal
from hil.budget import METRICS, SOURCES, contribution_growth, variant, variants
from hil.commands import SUMMARIES
from hil.commands.sweep import where_text
from hil.errors import HilError
from hil.output_paths import check_folder, check_output
from hil.runner import check_offsets, expand_runs
from hil.scenario_loader import load_scenario
from hil.sweep import Job, add_pool_options, check_pool_options, connect, parse_offsets, run_jobs

JSON_HEAD = b'{\n  "sources"'
LABELS = {"mapping_error_mean_mm": "mapping error [mm]", "shape_error_mean_mm": "shape error [mm]"}


def register(sub) -> None:
    p = sub.add_parser("budget", help=SUMMARIES["budget"],
                       description="Run a scenario's mapping lap with every error source on (all), every source "
                                   "off (none), and each source off in turn and alone, at every offset × seed; "
                                   "print mapping and shape error per offset. Exit 0 done, 2 bad input.")
    p.add_argument("scenario", type=Path, help="scenario YAML file")
    p.add_argument("--offsets", metavar="MM", help="offsets, '50,200' or '50:200:25' (default: the scenario's)")
    p.add_argument("--seeds", type=int, metavar="N", help="seeds 1..N (default: the scenario's)")
    add_pool_options(p)
    p.add_argument("--json", type=Path, metavar="FILE", help="write the budget (means per offset) as JSON")
    p.add_argument("--out", type=Path, metavar="DIR", help="write a stacked bar plot per offset (PNG)")
    p.set_defaults(func=main)


def _plan(args) -> tuple[list[str], list[float], list[Job]]:
    loaded = load_scenario(args.scenario)
    offsets = parse_offsets(args.offsets) if args.offsets is not None else loaded.scenario.robot.offsets_mm
    check_offsets(loaded, offsets, "--offsets")
    if args.seeds is not None and not 1 <= args.seeds <= limits.MAX_SEEDS:
        raise HilError(f"--seeds: {args.seeds} is not a count ≥ 1 and ≤ {limits.MAX_SEEDS}")
    check_pool_options(args.workers, args.scheduler)
    seeds = list(range(1, args.seeds + 1)) if args.seeds is not None else loaded.scenario.run.seed_list
    runs = len(variants()) * len(offsets) * len(seeds)
    if runs > limits.MAX_RUNS:
        raise HilError(f"--offsets × --seeds: {runs} runs ({len(variants())} variants); the limit is {limits.MAX_RUNS}")
    check_output("--json", args.json, JSON_HEAD)
    if args.out is not None:
        check_folder("--out", args.out)
    if args.scheduler is not None:
        connect(args.scheduler).close()  # an unreachable scheduler fails before any run
    labels, jobs = [], []
    for label, off in variants():
        for plan in expand_runs(variant(loaded, off), "ref", offsets, seeds):
            labels.append(label)
            jobs.append(Job(plan, rerun=False))
    return labels, [float(o) for o in offsets], jobs


def _values(labels: list[str], records: list[dict]) -> dict:
    """{label: {metric: {offset: {seed: value}}}}, the runs that have the metric."""
    out: dict = {label: {m: {} for m in METRICS} for label in dict.fromkeys(labels)}
    for label, r in zip(labels, records):
        for metric in METRICS:
            value = r["metrics"].get(metric)
            if value is not None:
                out[label][metric].setdefault(float(r["offset_mm"]), {})[r["seed"]] = float(value)
    return out


def _mean_sem(per_seed: dict) -> tuple[float, float]:
    v = list(per_seed.values())
    sem = float(np.std(v, ddof=1) / np.sqrt(len(v))) if len(v) > 1 else 0.0
    return float(np.mean(v)), sem


def _mean_only(values: dict) -> dict:
    return {label: {m: {o: _mean_sem(v)[0] for o, v in per.items()} for m, per in metrics.items()}
            for label, metrics in values.items()}


def _growth_text(growth: tuple[float, float] | None) -> str:
    if growth is None:
        return "—"
    return f"{numbers.signed(growth[0], 'mm')} ± {numbers.number(growth[1], 'mm')}"


def budget_rows(stats: dict, offsets: list[float], metric: str, seeds: int) -> tuple[str, list[str], list[list[str]]]:
    """Title, headers and rows of one metric's budget: variants × offsets (mean ± SEM over seeds, said
    once in the title), and the growth of the variant's share from the smallest offset to the largest."""
    headers = ["variant", *(f"l = {off:g} mm" for off in offsets),
               f"share Δ {min(offsets):g}→{max(offsets):g} [mm]" if len(offsets) > 1 else "share Δ"]
    rows = []
    for label, per in stats.items():
        cells = [numbers.mean_sem(*_mean_sem(per[metric][o]), len(per[metric][o]), "mm", say_n=False)
                 .removesuffix(" mm") if o in per[metric] else "—" for o in offsets]
        rows.append([escape(label), *cells, _growth_text(contribution_growth(stats, label, offsets, metric))])
    return (f"{LABELS[metric]}: {numbers.sem_header(seeds)} over seeds; share Δ: how much the variant's "
            "share grows from the smallest offset to the largest", headers, rows)


def budget_table(stats: dict, offsets: list[float], metric: str, seeds: int):
    """Rows: variants; columns: offsets (mean ± SEM over seeds) and the growth of the variant's share."""
    title, headers, rows = budget_rows(stats, offsets, metric, seeds)
    return terminal.table(title, headers, rows, right=headers[1:])


def grows_most(stats: dict, offsets: list[float]) -> str:
    """The line naming the source whose share of the mapping error grows most with the offset."""
    lo, hi = min(offsets), max(offsets)
    parts = []
    for kind in ("off", "alone"):
        shares = [(contribution_growth(stats, f"{s.name} {kind}", offsets), s.name) for s in SOURCES]
        shares = [(g, n) for g, n in shares if g is not None]
        if shares:
            g, name = max(shares)
            what = "all − off" if kind == "off" else "alone − none"
            parts.append(f"{name} ({what} grows {_growth_text(g)} mm from l = {lo:g} to {hi:g} mm)")
    if not parts or lo == hi:
        return "grows with l: one offset only, no growth to compare"
    return "mapping error grows with l most by: " + "; ".join(parts)


def budget_document(stats: dict) -> dict:
    """The ``--json`` document: means per offset (keys: the offset in mm as text)."""
    means = _mean_only(stats)

    def block(label: str) -> dict:
        return {m: {f"{o:g}": v for o, v in means[label][m].items()} for m in METRICS}
    return {"sources": [{"name": s.name, "description": s.description, "off": block(f"{s.name} off"),
                         "alone": block(f"{s.name} alone")} for s in SOURCES],
            "all": block("all"), "none": block("none")}


def main(args) -> int:
    labels, offsets, jobs = _plan(args)
    console = terminal.console()
    where = where_text(args.scheduler, args.workers, len(jobs))
    console.print(escape(f"{numbers.plural(len(jobs), 'run')} ({len(variants())} variants) of "
                         f"{jobs[0].plan.loaded.scenario.name} on {where}"))
    with terminal.Progress("budget", len(jobs), where) as progress:
        records = run_jobs(jobs, args.workers, args.scheduler, progress.advance)
    stats = _values(labels, records)
    seeds = len({j.plan.seed for j in jobs})
    for metric in METRICS:
        title, headers, rows = budget_rows(stats, offsets, metric, seeds)
        terminal.print_table(console, title, headers, rows, right=headers[1:])
    terminal.say(console, grows_most(stats, offsets))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(budget_document(stats), indent=2) + "\n")
        console.print(escape(f"budget: {args.json}"))
    if args.out is not None:
        from hil.budget_plot import stacked_plots

        for path in stacked_plots(_mean_only(stats), offsets, args.out):
            console.print(escape(f"plot: {path}"))
    return 0
