"""``hil report RESULTS...``: a markdown page with PNG plots of result files or store folders."""

from __future__ import annotations

from pathlib import Path

from hil.commands import SUMMARIES
from hil.errors import HilError
from hil.report import write_report
from hil.store import load_runs

DEFAULT_OUT = Path("out/report")


def register(sub) -> None:
    p = sub.add_parser("report", help=SUMMARIES["report"],
                       description="Write OUT/report.md and its PNG plots (the thesis's chapter-5 figures) from "
                                   "result files or results-store folders. Exit 0 written, 2 bad input.")
    p.add_argument("results", type=Path, nargs="+", help="results file(s) or store folder(s)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    p.set_defaults(func=main)


def _located(run: dict, source: Path) -> dict:
    """``run`` with its relative ``trace`` and ``recording`` paths found: as given (from the working folder),
    else from the results file's folder or one above it (the demo writes paths from where it ran)."""
    for key in ("trace", "recording"):
        given = run.get(key)
        if not given or Path(given).is_absolute() or Path(given).is_file():
            continue
        for base in (source.resolve().parent, *source.resolve().parents):
            if (base / given).is_file():
                run[key] = str(base / given)
                break
    return run


def main(args) -> int:
    from hil.extras import require

    require("matplotlib", "report", "hil report")
    runs = [_located(run, source) for source in args.results for run in load_runs(source)]
    if args.out.exists() and not args.out.is_dir():
        raise HilError(f"--out: '{args.out}' is not a folder")
    try:
        md = write_report(runs, args.out, [str(s) for s in args.results])
    except OSError as err:
        raise HilError(f"--out: cannot write '{args.out}': {err.strerror or err}") from None
    print(f"report: {md} ({len(runs)} runs)")
    return 0
