"""The thesis experiments (chapter 5) as batches of runs, and their summary plot.

Runs are independent and seeded, so running them in a process pool gives the
same records as running them one by one (``hil.sweep``).
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np

from hil.runner import RunPlan
from hil.sweep import Job, run_jobs


def run_batch(plans: list[RunPlan], recordings: list[Path | None], workers: int | None = None) -> list[dict]:
    """Result records of ``plans`` in order, on up to ``workers`` processes."""
    return run_jobs([Job(plan, rec) for plan, rec in zip(plans, recordings)], workers)


def by_offset(records: list[dict], metric: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Offsets, the mean of ``metric`` over seeds, and the standard deviation of that mean."""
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


def summary_plot(sweep: list[dict], profile: list[dict], path: Path) -> Path:
    """Mapping and shape error vs offset with error bars (Fig. 5.6/5.8) and corner speed vs offset."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    panels = (
        (sweep, "mapping_error_mean_mm", "mean mapping error [mm]", "Mapping error vs offset (5.2, Fig. 5.6)"),
        (sweep, "shape_error_mean_mm", "mean shape error [mm]", "Shape error vs offset (Fig. 5.8)"),
        (profile, "corner_speed_mps", "corner speed v_z,max [m/s]", "Corner speed vs offset (eq. 4.1)"),
    )
    for ax, (records, metric, ylabel, title) in zip(axes, panels):
        off, mean, sem = by_offset(records, metric)
        ax.errorbar(off, mean, yerr=sem, marker="o", capsize=4)
        ax.set(xlabel="sensor-bar offset l [mm]", ylabel=ylabel, title=title)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
