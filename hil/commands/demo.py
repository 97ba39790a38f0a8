"""``hil demo``: the main job — the default scenario and the thesis experiments.

1. ``scenarios/default.yaml`` on the reference firmware, with its recording.
2. Experiment 5.1: gains tuned at 200 mm run at 50 mm through right angles,
   without and with offset scheduling (eq. 2.20).
3. Experiment 5.2: offsets 50…200 mm × 7 seeds, mapping and shape error.
4. Experiment 5.4: corner speed (eq. 4.1) per offset on an arc-heavy track.
Then a summary plot and a results file.
"""

from __future__ import annotations

import sys
from pathlib import Path

from rich.console import Console

from hil.api import run_plan
from hil.commands.run import verdict_table
from hil.errors import HilError
from hil.experiments import TRACES, by_offset, keep_trace, run_batch, summary_plot
from hil.results import write_results
from hil.runner import expand_runs
from hil.scenario_loader import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the default scenario and the thesis experiments",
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
    stop = next((v for v in record["specs"] if v["name"] == "lap_completed"), {})
    where = stop.get("where_s_m")
    return f"{lap['stop_reason'].replace('_', ' ')}" + (f" at s = {where:.2f} m" if where is not None else "")


def main(args) -> int:
    console = Console(width=None if sys.stdout.isatty() else 110)
    out: Path = args.out
    folder: Path = args.scenarios
    records: list[dict] = []

    console.rule("default scenario")
    plan = expand_runs(_load(folder, "default.yaml"))[0]
    report = run_plan(plan, out / "default" / f"l{plan.offset_mm:g}-s{plan.seed}.rrd")
    records.append(keep_trace(report, out / TRACES))
    console.print(verdict_table(report))

    console.rule("experiment 5.1: right angles at 50 mm, gains tuned at 200 mm")
    expected = {"right-angle-unscheduled.yaml": False, "right-angle-scheduled.yaml": True}
    ok = True
    for name, should_pass in expected.items():
        plan = expand_runs(_load(folder / "thesis", name))[0]
        rep = run_plan(plan, out / "thesis" / f"{Path(name).stem}.rrd")
        records.append(keep_trace(rep, out / TRACES))
        osc = [v for v in rep.verdicts if v.name == "right_angle_oscillation"]
        console.print(verdict_table(rep))
        as_expected = rep.passed == should_pass
        ok &= as_expected
        console.print(f"  expected {'PASS' if should_pass else 'FAIL'}, got {'PASS' if rep.passed else 'FAIL'}"
                      f" {'✓' if as_expected else '✗'}  ({', '.join(v.describe() for v in osc[:1])})")

    console.rule("experiment 5.2: mapping error vs offset (7 offsets × 7 seeds)")
    sweep_plans = expand_runs(_load(folder / "thesis", "offset-sweep.yaml"))
    sweep = run_batch(sweep_plans, [None] * len(sweep_plans), args.workers, out / TRACES)
    records += sweep
    off, mean, sem = by_offset(sweep, "mapping_error_mean_mm")
    _, shape, shape_sem = by_offset(sweep, "shape_error_mean_mm")
    for o, m, e, s, se in zip(off, mean, sem, shape, shape_sem):
        console.print(f"  l = {o:5.0f} mm   mapping error {m:7.2f} ± {e:5.2f} mm   shape error {s:6.2f} ± {se:4.2f} mm")

    console.rule("experiment 5.4: corner speed vs offset (eq. 4.1)")
    prof_plans = expand_runs(_load(folder / "thesis", "velocity-profile.yaml"))
    profile = run_batch(prof_plans, [out / "thesis" / f"profile-l{p.offset_mm:g}.rrd" for p in prof_plans],
                        args.workers, out / TRACES)
    records += profile
    off_v, v_corner, _ = by_offset(profile, "corner_speed_mps")
    fast = {rec["offset_mm"]: _fast_lap(rec) for rec in profile}
    for o, v in zip(off_v, v_corner):
        console.print(f"  l = {o:5.0f} mm   v_z,max = {v:.3f} m/s   fast lap: {fast.get(o, 'not run')}")

    plot = summary_plot(sweep, profile, out / "summary.png", records)
    results = out / "results.json"
    write_results(results, records, complete=True)
    console.rule("written")
    console.print(f"  recordings: {out}/**/*.rrd  (open with: rerun FILE)")
    console.print(f"  results:    {results}")
    console.print(f"  summary:    {plot}")
    return 0 if ok else 1
