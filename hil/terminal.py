"""What the commands print: a console as wide as the terminal, tables that fit it, progress, summaries.

- :func:`console`: on a terminal rich finds the width; piped, the width is ``COLUMNS``
  (80 when it is not set), so a CI log and ``| cat`` read as an 80-column terminal.
- :func:`print_table`: a table when every cell fits in full, otherwise a vertical layout
  (one block per row, ``header: value`` pairs wrapped between pairs) — a number or a
  header is never cut to "…".
- :class:`Progress`: a bar on a terminal (done/total, passed/failed, workers, elapsed, ETA);
  piped, ``n/N done (p passed, f failed), ETA 12 s`` lines about every 10 % of the work
  or every :data:`PIPED_EVERY_S` seconds, never one per run of a long batch.
- :func:`summary_line`: pytest's closing line for runs:
  ``7 runs: 5 passed, 2 failed (l=175 mm: lap_completed off_line at s = 0.88 m; ...)``.
"""

from __future__ import annotations

import math
import os
import re
import sys
import time
from collections.abc import Callable, Sequence
from typing import IO, Any

from rich.console import Console
from rich.markup import escape
from rich.table import Table
from rich.text import Text

from hil import numbers

DEFAULT_COLUMNS = 80
PIPED_EVERY_S = 30.0      # a piped progress line at least this often while runs finish
PIPED_FRACTION = 0.1      # and one per tenth of the work
SUMMARY_FAILURES = 6      # failing runs named in a summary line; the rest counted
RUN_FAILURES = 3          # failing verdicts named per run


def columns(stream: IO | None = None) -> int | None:
    """The width to print at: None on a terminal (rich measures it), else ``COLUMNS`` or 80."""
    stream = stream or sys.stdout
    if _isatty(stream) and "COLUMNS" not in os.environ:
        return None
    text = os.environ.get("COLUMNS", "")
    return int(text) if text.isdigit() and int(text) > 0 else DEFAULT_COLUMNS


def _isatty(stream: IO) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


def console(stderr: bool = False) -> Console:
    """The console of a command's output (``stderr``: of its progress and notes)."""
    return Console(width=columns(sys.stderr if stderr else sys.stdout), stderr=stderr)


# --------------------------------------------------------------------------- tables
def table(title: str | None, headers: Sequence[str], rows: Sequence[Sequence[str]], *,
          right: Sequence[str] = (), title_markup: bool = False) -> Table:
    """A rich table of plain-text ``headers`` and cells (cells may hold rich markup);
    the columns named in ``right`` are right-aligned, and no cell wraps."""
    t = Table(title=(title if title_markup else escape(title)) if title else None, title_justify="left")
    for h in headers:
        t.add_column(escape(h), justify="right" if h in right else "left", no_wrap=True)
    for row in rows:
        t.add_row(*row)
    return t


def fits(con: Console, renderable: Table) -> bool:
    """True when the table shows every cell in full at the console's width."""
    unbounded = con.options.update_width(1_000_000)  # rich clamps a measurement to the width it is given
    return con.measure(renderable, options=unbounded).maximum <= con.width


def vertical(title: str | None, headers: Sequence[str], rows: Sequence[Sequence[str]], width: int, *,
             lead: int | None = None, bare: Sequence[str] = (), title_markup: bool = False) -> list[Text]:
    """The rows as blocks: the first cell (after the ``lead`` column's cell), then ``header: cell``
    for the other non-empty cells (the cell alone for the headers in ``bare``), packed into lines
    of ``width`` that break between pairs, continuation lines indented."""
    lines: list[Text] = []
    if title:
        lines.append(Text.from_markup(title) if title_markup else Text(title))
    for row in rows:
        cells = [Text.from_markup(c) if c else Text("") for c in row]
        head = Text("")
        if lead is not None and cells[lead].plain:
            head.append_text(cells[lead])
            head.append("  ")
        start = len(head)
        head.append_text(cells[0])
        head.stylize("bold", start)
        pairs = []
        for i, (h, c) in enumerate(zip(headers, cells)):
            if i == 0 or i == lead or not c.plain:
                continue
            pair = Text("" if h in bare else f"{h}: ")
            pair.append_text(c)
            pairs.append(pair)
        lines += _pack(head, pairs, width, indent="  ", gap="   ")
    return lines


def _pack(line: Text, pieces: list[Text], width: int, indent: str, gap: str) -> list[Text]:
    """``pieces`` after ``line``, greedily on lines of ``width`` (a piece too long for a line of its
    own goes alone on one, and the console folds it: nothing is cut)."""
    out: list[Text] = []
    for piece in pieces:
        if len(line) + len(gap) + len(piece) <= width:
            line.append(gap)
            line.append_text(piece)
            continue
        out.append(line)
        line = Text(indent)
        line.append_text(piece)
    out.append(line)
    return out


def print_table(con: Console, title: str | None, headers: Sequence[str], rows: Sequence[Sequence[str]], *,
                right: Sequence[str] = (), lead: int | None = None, bare: Sequence[str] = (),
                title_markup: bool = False) -> None:
    """Print a table when it fits the console, else its vertical layout (:func:`vertical`)."""
    t = table(None, headers, rows, right=right)
    if fits(con, t):
        if title:  # above the table at the console's width (a rich title wraps at the table's)
            con.print(Text.from_markup(title)) if title_markup else say(con, title)
        con.print(t)
        return
    for line in vertical(title, headers, rows, con.width, lead=lead, bare=bare, title_markup=title_markup):
        con.print(line)


def wrap(text: str, width: int, indent: str = "  ") -> list[str]:
    """``text`` on lines of ``width``, broken after ``, ``/``; ``/``: `` or before `` (``; a clause
    longer than a line before `` at `` and then between words — never inside a quantity
    (``s = 0.88 m``, ``53.6 mm``); continuation lines indented."""
    pieces: list[str] = []
    for piece in (p for p in re.split(r"(?<=[,;:] )|(?= \()", text) if p):
        if len(indent) + len(piece.strip()) <= width:
            pieces.append(piece)
            continue
        for part in (p for p in re.split(r"(?= at )", piece) if p):
            pieces += [part] if len(indent) + len(part.strip()) <= width else _words(part)
    lines: list[str] = []
    line = ""
    for piece in pieces:
        if line.strip() and len(line.rstrip()) + len(piece.rstrip()) > width:
            lines.append(line.rstrip())
            line = indent + piece.lstrip()
        else:
            line += piece
    if line.strip():
        lines.append(line.rstrip())
    return lines


QUANTITY = re.compile(r"(?:[a-z]+ = )?[−+-]?\d[\d.]* (?:mm|m|s|%|m/s|laps?|ms)\b|\S+")


def _words(text: str) -> list[str]:
    """``text`` as pieces between words, a number and its unit (and ``s =`` before it) kept together."""
    words = [m.group(0) + " " for m in QUANTITY.finditer(text)]
    if words and not text.endswith(" "):
        words[-1] = words[-1][:-1]
    return words


def say(con: Console, text: str, style: str | None = None) -> None:
    """Print a long line of plain text (a summary, a note) wrapped by :func:`wrap` at the console's width;
    a single word longer than a line (a path) is printed whole, not folded, so it can be copied."""
    for line in wrap(text, con.width):
        con.print(escape(line), style=style, soft_wrap=True)


# --------------------------------------------------------------------------- progress
class Progress:
    """Progress of a batch of ``total`` runs (or trials): a rich bar on a terminal, lines when piped.

    ``advance(record)`` counts a finished run (``record["passed"]``); ``update(done, passed,
    failed)`` sets the counts (a resumed study starts part done). ``clock`` is for tests.
    """

    def __init__(self, label: str, total: int, workers: str = "", *, stream: IO | None = None,
                 clock: Callable[[], float] = time.monotonic, bar: bool | None = None) -> None:
        self.label, self.total, self.workers = label, total, workers
        self.stream = stream or sys.stderr
        self.clock = clock
        self.bar = _isatty(self.stream) if bar is None else bar
        self.done = self.passed = self.failed = 0
        self._t0 = clock()
        self._skipped = 0                     # done before this session (a resumed study): not in the rate
        self._last_line_t = self._t0
        self._last_line_done = 0
        self._rich: Any = None
        self._task: Any = None

    def __enter__(self) -> Progress:
        if self.bar:
            from rich import progress as rp

            self._rich = rp.Progress(
                rp.TextColumn(escape(self.label)), rp.BarColumn(), rp.MofNCompleteColumn(),
                rp.TextColumn("[green]{task.fields[passed]} passed[/], [red]{task.fields[failed]} failed[/]"),
                rp.TimeElapsedColumn(), rp.TextColumn("ETA"), rp.TimeRemainingColumn(),
                rp.TextColumn(escape(self.workers)),
                console=Console(file=self.stream), transient=False)
            self._rich.__enter__()
            self._task = self._rich.add_task(self.label, total=self.total, passed=0, failed=0)
        return self

    def __exit__(self, *exc) -> None:
        if self._rich is not None:
            self._rich.__exit__(*exc)

    def advance(self, record: dict) -> None:
        ok = bool(record.get("passed"))
        self.update(self.done + 1, self.passed + ok, self.failed + (not ok))

    def skip(self, n: int, passed: int = 0, failed: int = 0) -> None:
        """Count ``n`` items done before this session (a resumed study's trials): no line, not in the ETA."""
        self._skipped += n
        self.update(self.done + n, self.passed + passed, self.failed + failed, quiet=True)

    def update(self, done: int, passed: int, failed: int, *, quiet: bool = False) -> None:
        self.done, self.passed, self.failed = done, passed, failed
        if self._rich is not None:
            self._rich.update(self._task, completed=done, passed=passed, failed=failed)
        elif not quiet and self._line_due():
            self.stream.write(self.line() + "\n")
            self.stream.flush()
            self._last_line_t, self._last_line_done = self.clock(), done

    def _line_due(self) -> bool:
        if self.done >= self.total:
            return True
        step = max(1, math.ceil(self.total * PIPED_FRACTION))
        return (self.done // step > self._last_line_done // step
                or self.clock() - self._last_line_t >= PIPED_EVERY_S)

    def eta_s(self) -> float | None:
        """Seconds left at the rate so far (skipped items aside); None before a rate is known."""
        elapsed = self.clock() - self._t0
        if self.done <= self._skipped or elapsed <= 0:
            return None
        return max(0, self.total - self.done) * elapsed / (self.done - self._skipped)

    def line(self) -> str:
        """``12/49 done (11 passed, 1 failed), ETA 40 s`` (``in 1 min 2 s`` once all are done)."""
        text = f"{self.label}: {self.done}/{self.total} done ({self.passed} passed, {self.failed} failed)"
        if self.done >= self.total:
            return text + f" in {numbers.duration(self.clock() - self._t0)}"
        eta = self.eta_s()
        return text + (f", ETA {numbers.duration(eta)}" if eta is not None else "")


# --------------------------------------------------------------------------- summaries
def run_name(record: dict, several_seeds: bool, several_scenarios: bool) -> str:
    """``l=175 mm`` (``seed 2`` where the seeds differ, the scenario's name where those do)."""
    name = f"l={record['offset_mm']:g} mm"
    if several_seeds:
        name += f" seed {record['seed']}"
    return f"{record.get('scenario', '')} {name}" if several_scenarios else name


def verdict_failure(spec: dict, record: dict | None = None) -> str:
    """One failed verdict in a few words: ``lap_completed off_line at s = 0.88 m``,
    ``mapping_error.mean_mm 0.8 mm > 0.001 mm``."""
    where = numbers.where(spec.get("where_s_m"))
    where = f" at {where}" if where else ""
    if spec["name"] == "lap_completed" and record is not None:
        stopped = next((lap for lap in reversed(record.get("laps", [])) if not lap.get("completed")), None)
        if stopped is not None:
            return f"lap_completed {stopped['stop_reason']}{where}"
    unit, comparator = numbers.verdict_unit(spec["measurement"], spec.get("unit", "")), spec.get("comparator", "le")
    value = numbers.verdict_value(spec.get("value"), spec.get("limit"), unit, comparator)
    broken = numbers.broken_limit(spec.get("limit"), unit, comparator)
    return f"{spec['name']}.{spec['measurement']}" + (f" {value} {broken}" if value and broken else "") + where


def run_failures(record: dict) -> list[str]:
    """The failed verdicts of a run in a few words each (``run did not complete`` when none says why)."""
    failed = [verdict_failure(s, record) for s in record.get("specs", []) if s.get("passed") is False]
    if not failed and not record.get("passed", True):
        failed = ["run did not complete"]
    if len(failed) > RUN_FAILURES:
        failed = failed[:RUN_FAILURES] + [f"{len(failed) - RUN_FAILURES} more"]
    return failed


def summary_line(records: Sequence[dict], of: int | None = None) -> str:
    """``7 runs: 5 passed, 2 failed (l=175 mm: lap_completed off_line at s = 0.88 m; l=200 mm: ...)``;
    ``of``: the runs planned, when fewer finished (``3 of 7 runs: ...``)."""
    n = len(records)
    failing = [r for r in records if not r.get("passed")]
    head = f"{n} of {numbers.plural(of, 'run')}" if of is not None and of != n else numbers.plural(n, "run")
    text = f"{head}: {n - len(failing)} passed, {len(failing)} failed"
    if failing:
        seeds = len({r.get("seed") for r in records}) > 1
        scenarios = len({r.get("scenario") for r in records}) > 1
        named = [f"{run_name(r, seeds, scenarios)}: {', '.join(run_failures(r))}" for r in failing[:SUMMARY_FAILURES]]
        if len(failing) > SUMMARY_FAILURES:
            named.append(f"{len(failing) - SUMMARY_FAILURES} more")
        text += f" ({'; '.join(named)})"
    return text
