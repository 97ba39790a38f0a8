"""``hil compare BASELINE CANDIDATE``: quantities and pass rates over seeds; exit 1 on a regression."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from rich.console import Console
from rich.markup import escape

from hil import compare as cmp
from hil import numbers, terminal
from hil.commands import SUMMARIES
from hil.compare import ALPHA, Comparison, GroupComparison, compare_runs, load_tolerances, to_markdown
from hil.errors import HilError
from hil.output_paths import check_output
from hil.stats import MIN_SAMPLES, TESTS, Difference, Interval
from hil.store import load_runs

MARKS = {"REGRESSED": "[red]REGRESSED[/]", "improved": "[green]improved[/]", "~": "~"}


def register(sub) -> None:
    p = sub.add_parser("compare", help=SUMMARIES["compare"],
                       description="Compare the runs of CANDIDATE with those of BASELINE per scenario and offset, "
                                   f"seeds as samples: a quantity regresses when it is significantly worse (p < "
                                   f"alpha) and its mean difference exceeds its tolerance; with fewer than "
                                   f"{MIN_SAMPLES} seeds per side, seed by seed under the tolerance bands. "
                                   "Exit 0 no regression, 1 a regression, 2 bad input.")
    p.add_argument("baseline", type=Path, help="results file or store folder of the baseline")
    p.add_argument("candidate", type=Path, help="results file or store folder of the candidate")
    p.add_argument("--tolerances", type=Path, metavar="FILE", help="tolerance rules (default: hil/tolerances.yaml)")
    p.add_argument("--alpha", type=float, default=ALPHA, metavar="P",
                   help=f"significance level of a regression (default {ALPHA:g})")
    p.add_argument("--test", choices=TESTS, default="t",
                   help="t: paired / Welch t-test (default); rank: Wilcoxon signed-rank / Mann-Whitney U")
    p.add_argument("--markdown", type=Path, metavar="FILE", help="write the comparison as markdown (a CI comment)")
    p.set_defaults(func=main)


QUANTITY_HEADERS = ("quantity", "baseline", "candidate", "Δ [95 % CI]", "p", "allowed", "")
RATE_HEADERS = ("spec", "baseline", "candidate", "Fisher p", "pass → FAIL on seeds", "FAIL → pass on seeds", "")
SEED_HEADERS = ("seed", "quantity", "baseline", "candidate", "Δ", "allowed", "")
LEFT = ("quantity", "spec", "")


def interval(iv: Interval | None, unit: str) -> str:
    """``17.9 ± 4.6`` (mean ± half the 95 % interval) with the quantity's digits; the mean alone for one seed."""
    if iv is None:
        return "—"
    mean = numbers.number(iv.mean, unit)
    return mean if math.isnan(iv.low) else f"{mean} ± {numbers.number(iv.half_width, unit)}"


def difference(d: Difference | None, unit: str) -> str:
    """``+1.2 [+0.4, +2.0]``: the mean difference and its 95 % interval."""
    if d is None:
        return "—"
    mean = numbers.signed(d.mean, unit)
    return mean if math.isnan(d.low) else f"{mean} [{numbers.signed(d.low, unit)}, {numbers.signed(d.high, unit)}]"


def _number(x: float | None, unit: str) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else numbers.number(x, unit)


def quantity_rows(g: GroupComparison) -> list[list[str]]:
    rows = []
    for q in g.quantities:
        if not q.identical:
            unit = numbers.metric_unit(q.quantity)
            note = f" ({q.note})" if q.note else ""
            rows.append([escape(q.quantity), interval(q.base, unit), interval(q.cand, unit), difference(q.diff, unit),
                         cmp.p_text(q.diff.p) if q.diff else "—", _number(q.allowed, unit),
                         MARKS[q.mark] + escape(note)])
    return rows


def rate_rows(g: GroupComparison) -> list[list[str]]:
    return [[escape(r.spec), cmp.rate_text(r.base_passed, r.base_total), cmp.rate_text(r.cand_passed, r.cand_total),
             cmp.p_text(r.p), cmp.seeds_text(r.flipped), cmp.seeds_text(r.fixed),
             MARKS["REGRESSED"] if r.regressed else ""] for r in g.pass_rates if r.changed]


def seed_rows(g: GroupComparison) -> list[list[str]]:
    rows = [[str(v.key[2]), escape(v.spec), cmp.verdict_text(v.base_passed), cmp.verdict_text(v.cand_passed),
             "", "", MARKS["REGRESSED"] if v.regressed else ""] for v in g.verdicts]
    for d in g.deltas:
        if d.changed:
            unit = numbers.metric_unit(d.quantity)
            rows.append([str(d.key[2]), escape(d.quantity), _number(d.base, unit), _number(d.cand, unit),
                         numbers.signed(d.delta, unit), _number(d.allowed, unit),
                         MARKS["REGRESSED"] if d.regressed else ""])
    return rows


def _right(headers) -> list[str]:
    return [h for h in headers if h not in LEFT]


def quantity_table(g: GroupComparison):
    return terminal.table(f"{cmp.group_text(g.key)}: {g.samples_text()}", QUANTITY_HEADERS, quantity_rows(g),
                          right=_right(QUANTITY_HEADERS))


def _print(console: Console, title: str, headers, rows, lead: int) -> None:
    terminal.print_table(console, title, headers, rows, right=_right(headers), lead=lead)


def print_comparison(comp: Comparison, console: Console) -> None:
    for g in comp.groups:
        if g.statistical:
            _print(console, f"{cmp.group_text(g.key)}: {g.samples_text()}", QUANTITY_HEADERS, quantity_rows(g),
                   lead=len(QUANTITY_HEADERS) - 1)
            same = sum(q.identical for q in g.quantities)
            if same:
                console.print(f"  {same} more quantities identical on every seed")
            rates = rate_rows(g)
            if rates:
                _print(console, f"{cmp.group_text(g.key)}: pass rates over seeds", RATE_HEADERS, rates,
                       lead=len(RATE_HEADERS) - 1)
        elif seed_rows(g):
            _print(console, f"{cmp.group_text(g.key)}: {g.samples_text()}", SEED_HEADERS, seed_rows(g),
                   lead=len(SEED_HEADERS) - 1)
        else:
            terminal.say(console, f"{cmp.group_text(g.key)}: {g.samples_text()}: every verdict and quantity "
                         "the same on every seed")
        if g.scenario_changed:
            terminal.say(console, f"  {cmp.group_text(g.key)}: scenario content differs between the sides")
    for label, keys in (("only in the baseline", comp.missing), ("only in the candidate", comp.new),
                        (cmp.UNCOMPARED, comp.uncompared)):
        if keys:
            terminal.say(console, f"{label} ({len(keys)}): " + cmp.keys_text(keys))
    for w in comp.warnings:
        print(f"hil: warning: {w}", file=sys.stderr)
    regs = comp.regressions
    for r in regs:
        terminal.say(console, f"REGRESSED {r.describe()}")
    groups = f"{len(comp.groups)} scenario/offset group(s), alpha {comp.alpha:g}"
    console.print(f"[red]{len(regs)} regression(s)[/] in {groups}" if regs else f"[green]no regression[/] in {groups}")


def main(args) -> int:
    tolerances = load_tolerances(args.tolerances)
    check_output("--markdown", args.markdown)
    comp = compare_runs(load_runs(args.baseline), load_runs(args.candidate), tolerances,
                        (str(args.baseline), str(args.candidate)), alpha=args.alpha, test=args.test)
    print_comparison(comp, terminal.console())
    if args.markdown is not None:
        try:
            args.markdown.parent.mkdir(parents=True, exist_ok=True)
            args.markdown.write_text(to_markdown(comp, str(args.baseline), str(args.candidate)), encoding="utf-8")
        except OSError as err:
            raise HilError(f"--markdown: cannot write '{args.markdown}': {err.strerror or err}") from None
    return 1 if comp.regressed else 0
