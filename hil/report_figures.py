"""Thesis figures of ``hil report`` beside the chapter-5 offset plots (issue 15, items 4–5).

- :func:`errorbars_vs_offset`: mean over seeds ± SEM with n at every point; offsets with a
  failed lap are marked (a red ×: at the run's value, or on the axis floor when it has none).
- :func:`plot_right_angle`: Fig. 5.1, lateral deviation vs arc length after each right angle,
  every scenario that judges ``right_angle_oscillation`` overlaid (scheduled vs unscheduled),
  and :func:`right_angle_table` with the verdict's sign changes, overshoot and settling.
- :func:`plot_velocity_profiles`: Fig. 5.10–5.12, planned and measured speed over the robot
  path's arc length s_r (the profile's own parameter; the measured one is the true axis path
  length from the lap start) with the global corner speed v_z,max (eq. 4.1), one panel per offset.
- :func:`plot_finding5`: corner cutting ratio and time-parametrisation error vs offset, and
  :func:`time_parametrisation_curve` for that error along the lap.

Everything is read back from the records and their compact traces; nothing is re-run.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np

from hil.figures import pyplot, save

RIGHT_ANGLE_SPEC = "right_angle_oscillation"
RA_MEASUREMENTS = (("sign_changes", "sign changes"), ("overshoot_mm", "overshoot [mm]"),
                   ("settling_mm", "settling [mm]"))
BEFORE_CORNER_M, AFTER_CORNER_M = 0.1, 0.6  # the window of Fig. 5.1 around a right angle
FAILED_LABEL = "× a run with a failed lap (at its value; on the axis floor: it has none)"
FAILED_STYLE = {"gid": "failed-lap", "marker": "x", "color": "red", "s": 70, "linewidths": 2, "zorder": 5}


def lap_failed(run: dict) -> bool:
    """A run one of whose laps did not finish (or that did not complete)."""
    return not run.get("completed", True) or any(not lap["completed"] for lap in run.get("laps", []))


def offset_stats(runs: list[dict], metric: str) -> list[dict]:
    """Per offset: mean, SEM (SD of the values / √n, ddof 1), n with a value, runs, failed-lap runs."""
    groups: dict[float, list[dict]] = defaultdict(list)
    for r in runs:
        groups[float(r["offset_mm"])].append(r)
    out = []
    for off in sorted(groups):
        values = [r["metrics"].get(metric) for r in groups[off]]
        have = np.array([v for v in values if v is not None], float)
        n = int(have.size)
        out.append({"offset": off, "n": n, "runs": len(groups[off]),
                    "mean": float(have.mean()) if n else None,
                    "sem": float(have.std(ddof=1) / np.sqrt(n)) if n > 1 else None,
                    "failed": [(r["metrics"].get(metric)) for r in groups[off] if lap_failed(r)]})
    return out


def errorbars_vs_offset(ax, runs: list[dict], metric: str, label: str, fmt: str = "o-") -> bool:
    """Mean ± SEM per offset, ``n=`` beside each point; failed laps marked, never dropped. Drawn anything?"""
    stats = offset_stats(runs, metric)
    have = [s for s in stats if s["n"]]
    drawn = False
    if have:
        off = np.array([s["offset"] for s in have])
        mean = np.array([s["mean"] for s in have])
        sem = np.array([s["sem"] or 0.0 for s in have])
        ns = sorted({s["n"] for s in have})
        n_text = f"n = {ns[0]}" if len(ns) == 1 else f"n = {ns[0]}–{ns[-1]}"
        text = (f"{label}: mean ± SEM, {n_text} per offset" if any(s["n"] > 1 for s in have)
                else f"{label}: 1 run per offset (no error bar)")
        ax.errorbar(off, mean, yerr=sem, fmt=fmt, capsize=4, label=text)
        for s in have:
            ax.annotate(f"n={s['n']}", (s["offset"], s["mean"]), textcoords="offset points", xytext=(4, 6),
                        fontsize=7)
        drawn = True
    floor = ax.get_xaxis_transform()  # x in data, y in axes: a failed run with no value sits on the floor
    for s in stats:
        for value in s["failed"]:
            if value is None:
                ax.scatter([s["offset"]], [0.03], transform=floor, clip_on=False, **FAILED_STYLE)
            else:
                ax.scatter([s["offset"]], [value], **FAILED_STYLE)
            drawn = True
        if s["failed"]:
            ax.annotate(f"{len(s['failed'])} of {s['runs']} failed", (s["offset"], 0.03), xycoords=floor,
                        textcoords="offset points", xytext=(-8, -3), fontsize=7, color="red", ha="right")
    if any(s["failed"] for s in stats) and FAILED_LABEL not in ax.get_legend_handles_labels()[1]:
        ax.scatter([], [], label=FAILED_LABEL, **FAILED_STYLE)
    return drawn


# --------------------------------------------------------------------------- finding 5
def plot_finding5(series, path: Path) -> Path | None:
    """Corner cutting ratio and time-parametrisation error (max |.|, non-linearity) vs offset."""
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 4.8))
    drawn = False
    for s in series:
        drawn |= errorbars_vs_offset(ax1, s.runs, "corner_cutting_ratio", s.label)
        drawn |= errorbars_vs_offset(ax2, s.runs, "time_parametrisation_error_mm", f"{s.label}, max |error|")
        drawn |= errorbars_vs_offset(ax2, s.runs, "time_parametrisation_nonlinearity_mm",
                                     f"{s.label}, non-linearity (RMS after a linear fit)", fmt="s--")
    if not drawn:
        plt.close(fig)
        return None
    ax1.axhline(1.0, color="grey", lw=0.8, ls=":")
    ax1.set(xlabel="sensor-bar offset l [mm]", ylabel="axis path length / line length",
            title="Corner cutting (finding 5), mapping lap")
    ax2.set(xlabel="sensor-bar offset l [mm]", ylabel="mapped − true line arc length [mm]",
            title="Time-parametrisation error (4.1), mapping lap")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return save(fig, path)


def time_parametrisation_curve(run: dict, trace: dict) -> tuple[np.ndarray, np.ndarray]:
    """Mapped minus true line arc length (mm) vs the true arc length (m) at each map sample (empty
    when the mapping lap did not finish or the trace predates the column)."""
    true_s = trace.get("map_true_s_m", np.zeros(0)).astype(float)
    if true_s.size != trace["map_s_m"].size:
        return np.zeros(0), np.zeros(0)
    return true_s, 1e3 * (trace["map_s_m"].astype(float) - true_s)


# --------------------------------------------------------------------------- 5.1
def _verdict(run: dict, measurement: str) -> dict | None:
    return next((v for v in run.get("specs", []) if v["name"] == RIGHT_ANGLE_SPEC
                 and v["measurement"] == measurement), None)


def right_angle_runs(runs: list[dict]) -> list[dict]:
    """The runs that judged (or tried to judge) ``right_angle_oscillation``, by scenario, offset, seed."""
    out = [r for r in runs if (v := _verdict(r, "sign_changes")) is not None and v["passed"] is not None]
    return sorted(out, key=lambda r: (r["scenario"], r["offset_mm"], r["seed"]))


def right_angle_table(runs: list[dict]) -> list[str]:
    lines = ["| scenario | firmware | offset [mm] | seed | " + " | ".join(lbl for _, lbl in RA_MEASUREMENTS)
             + " | verdict | mapping lap |", "|---|---|---:|---:|" + "---:|" * len(RA_MEASUREMENTS) + "---|---|"]
    for r in right_angle_runs(runs):
        verdicts = [_verdict(r, m) for m, _ in RA_MEASUREMENTS]
        cells = ["n/a" if v is None or v["value"] is None else f"{v['value']:.3g}" for v in verdicts]
        results = {("n/a" if v is None or v["passed"] is None else "PASS" if v["passed"] else "FAIL")
                   for v in verdicts}
        verdict = "FAIL" if "FAIL" in results else "PASS" if results == {"PASS"} else "n/a"
        lap = next((lap for lap in r["laps"] if lap["phase"] == "mapping"), None)
        lap_text = "—" if lap is None else ("finished" if lap["completed"] else f"**{lap['stop_reason']}**")
        lines.append(f"| {r['scenario']} | {r['firmware']['name']} {r['firmware']['version']} | "
                     f"{r['offset_mm']:g} | {r['seed']} | " + " | ".join(cells) + f" | {verdict} | {lap_text} |")
    return lines


def plot_right_angle(runs: list[dict], traces: dict[int, dict], path: Path) -> Path | None:
    """One panel per right angle; per scenario and offset its first seed's lateral deviation vs s − s_corner."""
    plt = pyplot()
    chosen: dict[tuple, dict] = {}
    for r in right_angle_runs(runs):
        t = traces.get(id(r))
        if t is not None and t.get("corner_s_m", np.zeros(0)).size:
            chosen.setdefault((r["scenario"], r["firmware"]["name"], r["offset_mm"]), r)
    if not chosen:
        return None
    n_corners = max(traces[id(r)]["corner_s_m"].size for r in chosen.values())
    cols = min(n_corners, 2)
    rows = -(-n_corners // cols)
    fig, grid = plt.subplots(rows, cols, figsize=(6.5 * cols, 4.2 * rows), squeeze=False, sharey=True)
    axes = [list(grid.flat)[:n_corners]]
    colors = plt.get_cmap("tab10")
    for i, ((scenario, fw, off), r) in enumerate(sorted(chosen.items())):
        t = traces[id(r)]
        sel = t["phase"] == 1
        s, lat = t["progress_m"][sel].astype(float), 1e3 * t["bar_lateral_m"][sel].astype(float)
        for j, c in enumerate(t["corner_s_m"].astype(float)):
            ax = axes[0][j]
            win = (s >= c - BEFORE_CORNER_M) & (s <= c + AFTER_CORNER_M)
            label = f"{scenario} · {fw} · l = {off:g} mm · seed {r['seed']}"
            if win.any():
                ax.plot(1e3 * (s[win] - c), lat[win], color=colors(i % 10), lw=1.2, label=label)
            else:
                ax.plot([], [], color=colors(i % 10), lw=1.2, label=label + " (not reached)")
            ax.set_title(f"right angle {j + 1} at s = {c:.2f} m")
    for ax in axes[0]:
        ax.axvline(0.0, color="grey", lw=0.8, ls=":")
        ax.axhline(0.0, color="grey", lw=0.8)
        ax.set(xlabel="line arc length after the corner [mm]")
        ax.grid(alpha=0.3)
    for ax in grid[:, 0]:
        ax.set_ylabel("bar-centre lateral deviation [mm]")
    for ax in list(grid.flat)[n_corners:]:
        ax.axis("off")
    axes[0][0].legend(fontsize=7)
    fig.suptitle("Lateral deviation after a right angle, mapping lap (Fig. 5.1)")
    return save(fig, path)


def right_angle_axes(ax, runs: list[dict], traces: dict[int, dict]) -> bool:
    """Fig. 5.1 on one axes: the bar's lateral deviation after the first right angle, mapping lap, the
    first seed of each scenario and offset that judged ``right_angle_oscillation``; a red × where a lap
    stopped inside the window. Drawn anything?"""
    colors = pyplot().get_cmap("tab10")
    chosen: dict[tuple, dict] = {}
    for r in right_angle_runs(runs):
        t = traces.get(id(r))
        if t is not None and t.get("corner_s_m", np.zeros(0)).size:
            chosen.setdefault((r["scenario"], r["offset_mm"]), r)
    for i, ((scenario, off), r) in enumerate(sorted(chosen.items())):
        t = traces[id(r)]
        sel = t["phase"] == 1
        s, lat = t["progress_m"][sel].astype(float), 1e3 * t["bar_lateral_m"][sel].astype(float)
        c = float(t["corner_s_m"][0])
        win = (s >= c - BEFORE_CORNER_M) & (s <= c + AFTER_CORNER_M)
        verdict = "FAIL" if lap_failed(r) or not r.get("passed", True) else "PASS"
        label = f"{scenario}, l = {off:g} mm, seed {r['seed']}: {verdict}"
        ax.plot(1e3 * (s[win] - c), lat[win], color=colors(i % 10), lw=1.2, label=label)
        if lap_failed(r) and win.any():
            ax.scatter([1e3 * (s[win][-1] - c)], [lat[win][-1]], **FAILED_STYLE)
    ax.axvline(0.0, color="grey", lw=0.8, ls=":")
    ax.axhline(0.0, color="grey", lw=0.8)
    ax.set(xlabel="line arc length after the first right angle [mm]", ylabel="bar-centre lateral deviation [mm]",
           title="Right angle, mapping lap (5.1, Fig. 5.1)")
    ax.grid(alpha=0.3)
    if chosen:
        ax.legend(fontsize=7, loc="best")
    else:
        ax.text(0.5, 0.5, "no run judged a right angle", transform=ax.transAxes, ha="center")
    return bool(chosen)


def axis_path_length(t: dict, sel: np.ndarray) -> np.ndarray:
    """The true wheel-axis path length from the start of the selected steps: the s_r a profile is planned on."""
    x, y = t["x_m"][sel].astype(float), t["y_m"][sel].astype(float)
    return np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))]) if x.size else x


def velocity_axes(ax, runs: list[dict], traces: dict[int, dict], most: int = 3) -> bool:
    """Planned (solid) and measured fast-lap (dashed) speed over s_r for up to ``most`` offsets (the smallest,
    the middle, the largest; first seed); a red × where a fast lap stopped. Drawn anything?"""
    with_plan = sorted((r for r in runs if id(r) in traces and traces[id(r)]["profile_s_m"].size),
                       key=lambda r: (r["offset_mm"], r["seed"]))
    by_off: dict[float, dict] = {}
    for r in with_plan:
        by_off.setdefault(float(r["offset_mm"]), r)
    offs = sorted(by_off)
    if len(offs) > most:
        offs = sorted({offs[0], offs[len(offs) // 2], offs[-1]})
    cmap = pyplot().get_cmap("viridis")
    for i, off in enumerate(offs):
        r, t = by_off[off], traces[id(by_off[off])]
        c = cmap(i / max(len(offs) - 1, 1))
        ax.plot(t["profile_s_m"], t["profile_v_mps"], color=c, lw=1.4, label=f"l = {off:g} mm planned")
        sel = t["phase"] == 2
        if sel.sum() > 1:
            s_r = axis_path_length(t, sel)
            failed = any(lap["phase"] == "fast" and not lap["completed"] for lap in r["laps"])
            ax.plot(s_r, t["v_mps"][sel], color=c, lw=0.9, ls="--",
                    label=f"l = {off:g} mm measured" + (" (lap FAILED)" if failed else ""))
            if failed:
                ax.scatter([s_r[-1]], [t["v_mps"][sel][-1]], **FAILED_STYLE)
    ax.set(xlabel="robot path arc length s_r [m]", ylabel="speed [m/s]",
           title="Planned vs measured velocity, fast lap (Fig. 5.10–5.12)")
    ax.grid(alpha=0.3)
    if offs:
        ax.legend(fontsize=7, loc="best", ncol=2)
    else:
        ax.text(0.5, 0.5, "no run with a planned profile", transform=ax.transAxes, ha="center")
    return bool(offs)


# --------------------------------------------------------------------------- 5.10–5.12
def plot_velocity_profiles(series, traces: dict[int, dict], path: Path) -> Path | None:
    """Per offset: planned profile v(s), the measured fast-lap speed and v_z,max (first seed per series)."""
    plt = pyplot()
    panels: dict[float, list] = defaultdict(list)
    for k, s in enumerate(series):
        for off in s.offsets:
            run = next((r for r in s.at(off) if id(r) in traces and traces[id(r)]["profile_s_m"].size), None)
            if run is not None:
                panels[off].append((k, s, run, traces[id(run)]))
    if not panels:
        return None
    cols = min(len(panels), 4)
    rows = -(-len(panels) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 3.8 * rows), squeeze=False, sharey=True)
    colors = plt.get_cmap("tab10")
    for ax, (off, items) in zip(axes.flat, sorted(panels.items())):
        for k, s, run, t in items:
            c = colors(k % 10)
            ax.plot(t["profile_s_m"], t["profile_v_mps"], color=c, lw=1.4, label=f"planned · {s.label}")
            sel = t["phase"] == 2
            if sel.sum() > 1:  # measured against the axis path length, the s_r the profile is planned on
                x, y = t["x_m"][sel].astype(float), t["y_m"][sel].astype(float)
                s_r = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
                ax.plot(s_r, t["v_mps"][sel], color=c, lw=0.9, ls="--",
                        alpha=0.8, label="measured, fast lap" + ("" if not lap_failed(run) else " (lap failed)"))
            v_z = run["metrics"].get("corner_speed_mps")
            if v_z is not None:
                ax.axhline(v_z, color=c, lw=0.9, ls=":", label=f"v_z,max = {v_z:.2f} m/s (4.1)")
        failed = any(lap_failed(run) for _, _, run, _ in items)
        ax.set_title(f"l = {off:g} mm, seed {items[0][2]['seed']}" + (" — a lap FAILED" if failed else ""),
                     color="red" if failed else "black")
        ax.set(xlabel="robot path arc length s_r [m]", ylabel="speed [m/s]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.suptitle("Planned and measured velocity over s with the global corner speed (Fig. 5.10–5.12)")
    return save(fig, path)
