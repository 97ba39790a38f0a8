"""The thesis experiments (chapter 5) as batches of runs, and their summary plot.

Runs are independent and seeded, so running them in a process pool gives the
same records as running them one by one (``hil.sweep``). With a ``store`` the
runs keep their compact traces (``hil.store``, without a second recording), so
``hil report`` on the demo's results shows the per-run curves.
"""

from __future__ import annotations

from collections import defaultdict
from datetime import date
from pathlib import Path

import numpy as np

from hil.runner import RunPlan
from hil.sweep import Job, run_jobs

TRACES = "traces"  # the demo's compact traces: OUT/traces/<results-store layout>


def run_batch(plans: list[RunPlan], recordings: list[Path | None], workers: int | None = None,
              store: Path | None = None) -> list[dict]:
    """Result records of ``plans`` in order, on up to ``workers`` processes; with ``store``, each
    run's compact trace is kept there (its recording stays where ``recordings`` says)."""
    return run_jobs([Job(plan, rec, store, rerun=False) for plan, rec in zip(plans, recordings)], workers)


def keep_trace(report, store: Path) -> dict:
    """Keep one run's compact trace (and run file) in ``store``; its record, which now names the trace."""
    from hil.store import save

    save(report, store, rerun=False)
    return report.record


def by_offset(records: list[dict], metric: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Offsets, the mean of ``metric`` over seeds, and its standard error (SEM = SD / √n, ddof 1; 0 for n = 1)."""
    groups: dict[float, list[float]] = defaultdict(list)
    for rec in records:
        value = rec["metrics"].get(metric)
        if value is not None:
            groups[rec["offset_mm"]].append(value)
    offsets = np.array(sorted(groups))
    means = np.array([np.mean(groups[o]) for o in offsets])
    sem = np.array([np.std(groups[o], ddof=1) / np.sqrt(len(groups[o])) if len(groups[o]) > 1 else 0.0
                    for o in offsets])
    return offsets, means, sem


def over_how_many(runs: list[dict], metric: str) -> str:
    """A note like ``(1 of 2)`` when some runs lack ``metric`` (a lap that did not finish has no time)."""
    have = sum(r["metrics"].get(metric) is not None for r in runs)
    return f" ({have} of {len(runs)})" if 0 < have < len(runs) else ""


def _seeds(records: list[dict]) -> str:
    seeds = sorted({int(r["seed"]) for r in records})
    return "seed " + str(seeds[0]) if len(seeds) == 1 else f"seeds {seeds[0]}–{seeds[-1]} ({len(seeds)})"


def summary_caption(records: list[dict], today: date | None = None) -> str:
    """What the summary shows: the scenarios with their seeds, the date, what the bars and crosses mean."""
    by_scenario: dict[str, list[dict]] = defaultdict(list)
    for r in records:
        by_scenario[r["scenario"]].append(r)
    scenarios = "; ".join(f"{name} ({len(runs)} run{'s' if len(runs) != 1 else ''}, {_seeds(runs)})"
                          for name, runs in sorted(by_scenario.items()))
    return (f"{(today or date.today()).isoformat()} · {scenarios}.\n"
            "Points: mean over seeds; error bars: ± SEM (SD/√n, ddof 1), n beside each point; no bar for n = 1. "
            "Red ×: a run with a failed lap (at its value; on the axis floor when it has none).")


def summary_plot(sweep: list[dict], profile: list[dict], path: Path, records: list[dict] | None = None) -> Path:
    """The demo's figures on one page: mapping and shape error vs offset (5.2, Fig. 5.6/5.8), corner speed
    vs offset (5.4, eq. 4.1), the right angles (5.1, Fig. 5.1) of ``records`` that judged them, planned vs
    measured velocity (Fig. 5.10–5.12) and the fast-lap time vs offset; failed laps marked, a caption."""
    from hil import report_figures as rf
    from hil.figures import pyplot, save
    from hil.store import load_trace

    plt = pyplot()
    fig, grid = plt.subplots(2, 3, figsize=(18, 10))
    axes = list(grid.flat)
    panels = (
        (sweep, "mapping_error_mean_mm", "mean mapping error [mm]", "Mapping error vs offset (5.2, Fig. 5.6)"),
        (sweep, "shape_error_mean_mm", "mean shape error [mm]", "Shape error vs offset (5.2, Fig. 5.8)"),
        (profile, "corner_speed_mps", "corner speed v_z,max [m/s]", "Corner speed vs offset (5.4, eq. 4.1)"),
    )
    for ax, (runs, metric, ylabel, title) in zip(axes, panels):
        if not rf.errorbars_vs_offset(ax, runs, metric, runs[0]["scenario"] if runs else ""):
            ax.text(0.5, 0.5, "no runs", transform=ax.transAxes, ha="center")
        ax.set(xlabel="sensor-bar offset l [mm]", ylabel=ylabel, title=title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    everything = records if records is not None else [*sweep, *profile]
    traces = {id(r): t for r in everything if (t := load_trace(r)) is not None}
    rf.right_angle_axes(axes[3], everything, traces)
    rf.velocity_axes(axes[4], profile, traces)
    fast = [{**r, "metrics": {"t": next((lap["time_s"] for lap in r["laps"]
                                          if lap["phase"] == "fast" and lap["completed"]), None)}} for r in profile]
    rf.errorbars_vs_offset(axes[5], fast, "t", f"{profile[0]['scenario'] if profile else ''}, fast lap")
    axes[5].set(xlabel="sensor-bar offset l [mm]", ylabel="fast-lap time [s]", title="Fast-lap time vs offset (5.4)")
    axes[5].grid(alpha=0.3)
    axes[5].legend(fontsize=7, loc="best")
    fig.text(0.01, 0.005, summary_caption(everything), fontsize=9, va="bottom", wrap=True)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    return save(fig, path, layout=False)
