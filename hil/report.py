"""``hil report``: a markdown page with the thesis's chapter-5 figures for any track and firmware.

Per scenario: mapping and shape error vs offset (mean ± standard deviation of the
mean over seeds, Fig. 5.6/5.8), mapping error vs arc length per offset (Fig. 5.5),
velocity along the lap per offset (Fig. 5.10–5.12), lap times, robot paths, and the
thesis figures of ``hil.report_figures`` (planned vs measured speed with v_z,max, finding 5,
the right angles of 5.1 across scenarios); each firmware in the results is one series, and
two of them get a comparison table.
The per-run curves come from the compact traces of the results store (``hil.store``).
"""

from __future__ import annotations

import os
import re
from collections import defaultdict
from dataclasses import dataclass, field
from datetime import date
from functools import lru_cache
from pathlib import Path

import numpy as np

from hil import report_figures as rf
from hil.compare import ALPHA, compare_group, diff_text, interval_text, load_tolerances, p_text
from hil.experiments import by_offset, over_how_many
from hil.figures import pyplot, save
from hil.stats import mean_interval
from hil.store import load_trace

CURVE_POINTS = 400
PHASE_IDS = {"mapping": 1, "fast": 2}
TABLE_METRICS = (("mapping_error_mean_mm", "mapping error [mm]"), ("shape_error_mean_mm", "shape error [mm]"),
                 ("mapping_time_s", "mapping lap [s]"), ("lap_time_s", "lap time [s]"))


@dataclass
class Series:
    """The runs of one firmware on one scenario: the unit of every plotted line."""

    label: str
    runs: list[dict] = field(default_factory=list)

    @property
    def offsets(self) -> list[float]:
        return sorted({r["offset_mm"] for r in self.runs})

    def at(self, offset_mm: float) -> list[dict]:
        return [r for r in self.runs if r["offset_mm"] == offset_mm]


def firmware_series(runs: list[dict]) -> dict[str, list[Series]]:
    """Scenario name → one series per firmware (target, name, version, scenario content).

    The reference firmware's ``build_id`` hashes its whole config, the offset included,
    so it is not what tells two firmwares apart across a sweep; the config the scenario
    gives it (e.g. ``offset_scheduling``) is part of the scenario hash.
    """
    groups: dict[str, dict[tuple, Series]] = defaultdict(dict)
    for run in runs:
        fw = run["firmware"]
        key = (run.get("target"), fw["name"], fw["version"], run.get("scenario_hash"))
        kind = str(run.get("target")).partition(":")[0]
        one = groups[run["scenario"]].setdefault(key, Series(f"{fw['name']} {fw['version']} ({kind})"))
        one.runs.append(run)
    out: dict[str, list[Series]] = {}
    for scenario, by_key in groups.items():
        series = list(by_key.values())
        labels = [s.label for s in series]
        for s in series:
            if labels.count(s.label) > 1:  # same firmware, other scenario content: name the file
                s.label += f" · {Path(s.runs[0]['scenario_file']).name}"
        out[scenario] = series
    return out


def _mean_curve(curves: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray] | None:
    """Mean of several y(x) curves on a common grid over the x range they all cover."""
    curves = [(x, y) for x, y in curves if x.size > 1]
    if not curves:
        return None
    top = min(float(x[-1]) for x, _ in curves)
    grid = np.linspace(0.0, top, CURVE_POINTS)
    return grid, np.mean([np.interp(grid, x, y) for x, y in curves], axis=0)


def error_curve(run: dict, trace: dict) -> tuple[np.ndarray, np.ndarray]:
    """Mapping error (5.2, mm) vs line arc length (m) of one run."""
    return trace["map_s_m"].astype(float), 1e3 * trace["mapping_error_m"].astype(float)


def velocity_curve(run: dict, trace: dict) -> tuple[np.ndarray, np.ndarray]:
    """True speed (m/s) vs the wheel-axis path length s_r from the lap start (m), the parameter the
    profile is planned on: the fast lap, else the mapping lap."""
    phases = {lap["phase"] for lap in run["laps"]}
    sel = trace["phase"] == PHASE_IDS["fast" if "fast" in phases else "mapping"]
    return rf.axis_path_length(trace, sel), trace["v_mps"][sel].astype(float)


def planned_curve(run: dict, trace: dict) -> tuple[np.ndarray, np.ndarray]:
    """The planned velocity profile v(s_r) of a run (empty without a fast lap plan)."""
    return trace["profile_s_m"].astype(float), trace["profile_v_mps"].astype(float)


def path_curve(run: dict, trace: dict) -> tuple[np.ndarray, np.ndarray]:
    sel = trace["phase"] == PHASE_IDS["mapping"]
    return trace["x_m"][sel].astype(float), trace["y_m"][sel].astype(float)


# --------------------------------------------------------------------------- figures
def plot_vs_offset(series: list[Series], metric: str, ylabel: str, title: str, path: Path) -> Path | None:
    """Mean of ``metric`` over seeds vs offset ± SEM with n, failed laps marked, one line per series."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    drawn = False
    for s in series:
        drawn |= rf.errorbars_vs_offset(ax, s.runs, metric, s.label)
    if not drawn:
        plt.close(fig)
        return None
    ax.set(xlabel="sensor-bar offset l [mm]", ylabel=ylabel, title=title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return save(fig, path)


def plot_lap_times(series: list[Series], path: Path) -> Path | None:
    """Mapping-lap and (when run) fast-lap time vs offset, mean ± SEM with n, failed laps marked."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    drawn = False
    for s in series:
        for phase, style in (("mapping", "o-"), ("fast", "s--")):
            if not any(lap["phase"] == phase for r in s.runs for lap in r["laps"]):
                continue
            runs = [{"offset_mm": r["offset_mm"], "completed": True,  # judged by this phase's lap alone
                     "laps": [lap for lap in r["laps"] if lap["phase"] == phase] or [{"completed": False}],
                     "metrics": {"t": next((lap["time_s"] for lap in r["laps"]
                                            if lap["phase"] == phase and lap["completed"]), None)}}
                    for r in s.runs]
            drawn |= rf.errorbars_vs_offset(ax, runs, "t", f"{s.label}, {phase} lap", fmt=style)
    if not drawn:
        plt.close(fig)
        return None
    ax.set(xlabel="sensor-bar offset l [mm]", ylabel="lap time [s]", title="Lap times vs offset")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return save(fig, path)


def plot_curves(series: list[Series], traces: dict[int, dict], curve, xlabel: str, ylabel: str, title: str,
                path: Path, equal_axes: bool = False, planned=None) -> Path | None:
    """One panel per series, one line per offset: ``curve(run, trace)`` averaged over the seeds whose laps
    finished; a run with a failed lap is drawn on its own (dotted) with a red × where it stopped, never
    dropped. ``planned(run, trace)``: a second curve per offset (dashed, first seed), e.g. the plan.
    Paths (``equal_axes``) are the first seed's, drawn over the track."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(series), figsize=(7 * len(series), 4.8), squeeze=False, sharey=not equal_axes)
    cmap = plt.get_cmap("viridis")
    drawn = False
    for ax, s in zip(axes[0], series):
        offsets = s.offsets
        if equal_axes:
            track = _track_xy(s.runs[0])
            if track is not None:
                ax.plot(track[:, 0], track[:, 1], color="0.75", lw=5, solid_capstyle="round", zorder=0,
                        label="track centreline")
        for i, off in enumerate(offsets):
            color = cmap(i / max(len(offsets) - 1, 1))
            runs = [r for r in s.at(off) if id(r) in traces]
            ok = [r for r in runs if not rf.lap_failed(r)]
            if equal_axes:  # a path is not averaged: the first seed
                curves = [curve(runs[0], traces[id(runs[0])])] if runs else []
            else:
                mean = _mean_curve([curve(r, traces[id(r)]) for r in ok])
                curves = [mean] if mean is not None else []
            for x, y in curves:
                n = "" if equal_axes else f", mean of {len(ok)}"
                ax.plot(x, y, color=color, lw=1.2, label=f"l = {off:g} mm{n}")
                drawn = True
            for r in ([] if equal_axes else [r for r in runs if r not in ok]):
                x, y = curve(r, traces[id(r)])
                if x.size:
                    ax.plot(x, y, color=color, lw=0.9, ls=":", label=f"l = {off:g} mm, seed {r['seed']}: lap FAILED")
                    ax.scatter([x[-1]], [y[-1]], **rf.FAILED_STYLE)
                    drawn = True
            if equal_axes and runs and rf.lap_failed(runs[0]) and curves and curves[0][0].size:
                ax.scatter([curves[0][0][-1]], [curves[0][1][-1]], **rf.FAILED_STYLE)
            if planned is not None and runs:
                px, py = planned(runs[0], traces[id(runs[0])])
                if px.size:
                    ax.plot(px, py, color=color, lw=1.0, ls="--", label=f"l = {off:g} mm planned")
        if any(c.get_gid() == "failed-lap" for c in ax.collections):
            ax.scatter([], [], label="× where a failed lap stopped", **rf.FAILED_STYLE)
        ax.set(xlabel=xlabel, ylabel=ylabel, title=f"{title}\n{s.label}")
        ax.grid(alpha=0.3)
        if equal_axes:
            ax.set_aspect("equal", adjustable="datalim")
        if ax.lines:
            ax.legend(fontsize=7, ncol=2, loc="best")
    if not drawn:
        plt.close(fig)
        return None
    return save(fig, path)


@lru_cache(maxsize=32)
def _track_of(scenario_file: str) -> np.ndarray | None:
    from hil.errors import HilError
    from hil.scenario_loader import load_scenario

    try:
        return np.asarray(load_scenario(Path(scenario_file)).track.xy, float)
    except (HilError, OSError, ValueError):
        return None


def _track_xy(run: dict) -> np.ndarray | None:
    """The centreline of a run's scenario (world frame, m), or None when its file is gone or changed."""
    name = run.get("scenario_file")
    return _track_of(str(name)) if name else None


# --------------------------------------------------------------------------- markdown
def _stat(runs: list[dict], metric: str, offset: float) -> tuple[float, float] | None:
    off, mean, sem = by_offset(runs, metric)
    hit = np.flatnonzero(off == offset)
    return (float(mean[hit[0]]), float(sem[hit[0]])) if hit.size else None


def _cell(stat) -> str:
    return "—" if stat is None else f"{stat[0]:.3g} ± {stat[1]:.2g}"


def offset_table(s: Series) -> list[str]:
    lines = ["| offset [mm] | runs | passed | " + " | ".join(label for _, label in TABLE_METRICS) + " |",
             "|---:|---:|---:|" + "---:|" * len(TABLE_METRICS)]
    for off in s.offsets:
        runs = s.at(off)
        cells = [_cell(_stat(s.runs, metric, off)) + over_how_many(runs, metric) for metric, _ in TABLE_METRICS]
        lines.append(f"| {off:g} | {len(runs)} | {sum(r['passed'] for r in runs)} | " + " | ".join(cells) + " |")
    return lines


def comparison_table(a: Series, b: Series, alpha: float = ALPHA) -> list[str]:
    """Per offset both ran and table metric: both means with 95 % intervals, B − A with its interval
    and p-value, marked as ``hil compare`` marks it (seeds as samples, the shipped tolerances as
    minimum effects; from 2 seeds per side here, where ``hil compare`` asks for 5 before it judges)."""
    lines = [f"Δ = ({b.label}) − ({a.label}) over seeds: means ± half their 95 % t interval; REGRESSED / improved "
             f"where p < {alpha:g} and |Δ| exceeds the tolerance of hil/tolerances.yaml, else ~ (docs/regression.md).",
             "", "| offset [mm] | quantity | A | B | Δ [95 % CI] | p | seeds | |",
             "|---:|---|---:|---:|---:|---:|---|---|"]
    tolerances = load_tolerances()
    base: dict[float, dict[int, dict]] = defaultdict(dict)
    cand: dict[float, dict[int, dict]] = defaultdict(dict)
    for runs, side in ((a.runs, base), (b.runs, cand)):
        for r in runs:
            side[float(r["offset_mm"])][int(r["seed"])] = r
    for off in sorted(base.keys() & cand.keys()):
        g = compare_group((a.runs[0]["scenario"], off), base[off], cand[off], tolerances, alpha, min_samples=2)
        rows = {q.quantity: q for q in g.quantities}
        for metric, label in TABLE_METRICS:
            q = rows.get(metric)
            if q is None:
                ia = mean_interval([r["metrics"].get(metric) for r in base[off].values()])
                ib = mean_interval([r["metrics"].get(metric) for r in cand[off].values()])
                cells = [interval_text(ia), interval_text(ib), "—", "—",
                         f"{len(base[off])} vs {len(cand[off])}, not compared"]
                mark = ""
            else:
                seeds = f"{len(g.common_seeds)} paired" if g.paired else f"{len(base[off])} vs {len(cand[off])}"
                cells = [interval_text(q.base), interval_text(q.cand), diff_text(q.diff),
                         p_text(q.diff.p) if q.diff else "—", seeds]
                mark = "" if q.mark == "~" else f"**{q.mark}**"
            lines.append(f"| {off:g} | {label} | " + " | ".join(cells) + f" | {mark} |")
    return lines


def _seeds_text(runs: list[dict]) -> str:
    seeds = sorted({int(r["seed"]) for r in runs})
    if not seeds:
        return "no seeds"
    return f"seed {seeds[0]}" if len(seeds) == 1 else f"seeds {seeds[0]}–{seeds[-1]} ({len(seeds)})"


def figure_caption(scenario: str, series: list[Series], traces: dict[int, dict]) -> str:
    """Scenario, date, seeds, runs (with and without a compact trace, failed laps) and what the bars mean."""
    runs = [r for s in series for r in s.runs]
    failed = sum(rf.lap_failed(r) for r in runs)
    with_trace = sum(id(r) in traces for r in runs)
    return (f"scenario {scenario} · report of {date.today().isoformat()} · {_seeds_text(runs)} per offset · "
            f"{len(runs)} run{'s' if len(runs) != 1 else ''} ({with_trace} with a compact trace for the curves), "
            f"{failed} with a failed lap. "
            "Points: mean over seeds; error bars: ± SEM (SD/√n, ddof 1), n beside each point, no bar for n = 1; "
            "curves: mean over the seeds whose laps finished; red ×: a failed lap (where it stopped, at its value, "
            "or on the axis floor when it has none).")


def short_caption(scenario: str, series: list[Series]) -> str:
    """The line under each figure: scenario, date, seeds, what the bars and crosses are."""
    runs = [r for s in series for r in s.runs]
    return (f"{scenario} · {date.today().isoformat()} · {_seeds_text(runs)} · bars: ± SEM over seeds, n per point "
            "· red ×: a failed lap")


def recording_links(series: list[Series], out: Path) -> list[str]:
    """Markdown links (relative to the report) to the runs' Rerun recordings that exist."""
    links = []
    for s in series:
        for r in sorted(s.runs, key=lambda r: (r["offset_mm"], r["seed"])):
            rec = r.get("recording")
            if rec and Path(rec).is_file():
                mark = " ✘" if not r.get("passed", True) else ""
                links.append(f"[l = {r['offset_mm']:g} mm, seed {r['seed']}{mark}]"
                             f"({Path(os.path.relpath(Path(rec).resolve(), out.resolve())).as_posix()})")
    if not links:
        return []
    return ["Recordings (open with `rerun FILE`; ✘ failed): " + " · ".join(links), ""]


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text)


def write_report(runs: list[dict], out: Path, sources: list[str]) -> Path:
    """Write ``out/report.md`` and its PNGs; returns the markdown path."""
    out.mkdir(parents=True, exist_ok=True)
    traces = {id(r): t for r in runs if (t := load_trace(r)) is not None}
    lines = ["# HIL report", "", "Results: " + ", ".join(f"`{s}`" for s in sources) + f" — {len(runs)} runs.", ""]
    if len(traces) < len(runs):
        lines += [f"{len(runs) - len(traces)} run(s) have no compact trace (not run into a results store): "
                  "they are left out of the per-run curves.", ""]
    for scenario, series in sorted(firmware_series(runs).items()):
        slug = _slug(scenario)
        lines += [f"## {scenario}", ""]
        for s in series:
            fw_ids = sorted({r["firmware"]["build_id"] for r in s.runs})
            ids = ', '.join(f'`{b}`' for b in fw_ids)
            lines += [f"### {s.label}", "", f"build ids: {ids}", "", *offset_table(s), ""]
        if len(series) == 2:
            lines += ["### Comparison", "", *comparison_table(series[0], series[1]), ""]
        figures = [
            plot_vs_offset(series, "mapping_error_mean_mm", "mean mapping error [mm]",
                           "Mapping error (5.2) vs offset (Fig. 5.6)",
                           out / f"{slug}-mapping-error.png"),
            plot_vs_offset(series, "shape_error_mean_mm", "mean shape error [mm]",
                           "Shape error vs offset (Fig. 5.8)", out / f"{slug}-shape-error.png"),
            plot_vs_offset(series, "mapping_bound_coverage_pct", "map samples inside ξ_l [%]",
                           "Eq. 3.24 bound coverage vs offset", out / f"{slug}-bound-coverage.png"),
            plot_curves(series, traces, error_curve, "line arc length s [m]", "mapping error [mm]",
                        "Mapping error vs arc length (Fig. 5.5)", out / f"{slug}-error-vs-arc-length.png"),
            plot_curves(series, traces, velocity_curve, "robot path arc length s_r [m]", "speed [m/s]",
                        "Measured (solid) and planned (dashed) velocity per offset (Fig. 5.10–5.12)",
                        out / f"{slug}-velocity.png", planned=planned_curve),
            plot_lap_times(series, out / f"{slug}-lap-times.png"),
            plot_curves(series, traces, path_curve, "x [m]", "y [m]",
                        "Wheel-axis path of the mapping lap over the track", out / f"{slug}-paths.png",
                        equal_axes=True),
            rf.plot_velocity_profiles(series, traces, out / f"{slug}-velocity-profile.png"),
            rf.plot_finding5(series, out / f"{slug}-finding5.png"),
            plot_curves(series, traces, rf.time_parametrisation_curve, "true line arc length s [m]",
                        "mapped − true arc length [mm]", "Time-parametrisation error along the mapping lap (4.1)",
                        out / f"{slug}-time-parametrisation.png"),
        ]
        lines += [f"*Figures of {scenario}: {figure_caption(scenario, series, traces)}*", ""]
        short = short_caption(scenario, series)
        for fig in figures:
            if fig is not None:
                lines += [f"![{fig.stem}]({fig.name})", "", f"*{short}*", ""]
        lines += recording_links(series, out)
    if rf.right_angle_runs(runs):
        lines += ["## Right angles (thesis 5.1)", "",
                  "The `right_angle_oscillation` verdicts of every run that judged it (the worst right angle "
                  "of the run), and the lateral deviation after each right angle (first seed per scenario "
                  "and offset).", "", *rf.right_angle_table(runs), ""]
        fig = rf.plot_right_angle(runs, traces, out / "right-angle.png")
        if fig is not None:
            ra = rf.right_angle_runs(runs)
            lines += [f"![{fig.stem}]({fig.name})", "",
                      f"*{', '.join(sorted({r['scenario'] for r in ra}))} · {_seeds_text(ra)} · report of "
                      f"{date.today().isoformat()} · first seed per scenario and offset; red ×: a failed lap.*", ""]
    md = out / "report.md"
    md.write_text("\n".join(lines), encoding="utf-8")
    return md
