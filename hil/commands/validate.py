"""``hil validate FILE...``: check scenario files; one line per problem, exit 2 if any."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hil import feasibility
from hil.commands import SUMMARIES
from hil.errors import HilError
from hil.safe_read import visible
from hil.scenario_loader import LoadedScenario, ScenarioError, check_file

SUFFIXES = (".yaml", ".yml")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("validate", help=SUMMARIES["validate"],
                                   description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="+", metavar="FILE", help="scenario files, or folders to search for *.yaml")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    ok = True
    for name in args.paths:
        if _is_dir(Path(name)) and not expand([name]):
            ok = False
            print(f"{visible(name)}: no *.yaml files in this folder", file=sys.stderr)
    for path in expand(args.paths):
        try:
            loaded = check_file(path)
            check_plant(loaded)
            print(visible(f"ok  {path}  ({summary(loaded)})"))
            for warning in feasibility.warnings(loaded) if loaded is not None else ():
                print(visible(f"{path}: warning: {warning}"), file=sys.stderr)
        except ScenarioError as err:
            ok = False
            for problem in err.problems:
                print(problem, file=sys.stderr)
        except HilError as err:  # the plant FMU: missing, of the wrong kind, lacking a mapped variable, ...
            ok = False
            print(visible(str(err)), file=sys.stderr)
    return 0 if ok else 2


def check_plant(loaded: LoadedScenario | None) -> None:
    """A scenario on a plant FMU: load it and map its variables as a run would (no step is taken)."""
    if loaded is None or loaded.scenario.plant.kind != "fmu":
        return
    import numpy as np

    from hil.extras import require
    from hil.plant import make_world

    require("fmpy", "fmu", "the FMU plant (plant.kind: fmu)")

    offset = loaded.scenario.robot.offsets_mm[0]
    make_world(loaded, loaded.track, offset, np.random.default_rng(0))


def expand(paths: list[str]) -> list[Path]:
    """Files as given; folders replaced by the scenario files below them (sorted)."""
    out: list[Path] = []
    for name in paths:
        path = Path(name)
        if _is_dir(path):
            out.extend(sorted(p for p in path.rglob("*") if p.suffix in SUFFIXES and p.is_file()))
        else:
            out.append(path)
    return out


def _is_dir(path: Path) -> bool:
    """``path.is_dir()``, false for a name the system refuses (too long, ...): the loader says why."""
    try:
        return path.is_dir()
    except (OSError, ValueError):
        return False


def summary(loaded: LoadedScenario | None) -> str:
    """``name, N runs: offsets × seeds, track length`` (or ``base file``)."""
    if loaded is None:
        return "base file"
    sc = loaded.scenario
    offsets, seeds = len(sc.robot.offsets_mm), len(sc.run.seed_list)
    runs = offsets * seeds
    closed = " closed" if loaded.track.closed else ""
    return (f"{sc.name}, {runs} run{'s' * (runs != 1)}: {offsets} offset{'s' * (offsets != 1)}"
            f" × {seeds} seed{'s' * (seeds != 1)}, track {loaded.track.length_m:.3f} m{closed}")
