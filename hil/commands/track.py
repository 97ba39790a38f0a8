"""``hil track show FILE``: draw a track (a scenario's, or a point file's) to a PNG, optionally a Rerun .rrd."""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from device_models.track import Track
from hil import safe_read
from hil.commands import SUMMARIES
from hil.errors import HilError
from hil.feasibility import course_figures
from hil.output_paths import RRD_HEAD, check_output
from hil.scenario import TrackSpec
from hil.scenario_loader import load_scenario
from hil.track_build import build_track, read_points

SCENARIO_SUFFIXES = (".yaml", ".yml")
DEFAULT_OUT = Path("out")
PNG_HEAD = b"\x89PNG"
APP_ID = "lf_hil_track"
CURVATURE_SPAN = 1.0  # 1/m: the colour scale spans at least ±this, so a track of straights is not ±1e-6


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("track", help=SUMMARIES["track"], description="Inspect track geometry.")
    actions = parser.add_subparsers(dest="track_command", metavar="ACTION", parser_class=type(parser))
    show = actions.add_parser("show", help="draw a track to a PNG (and a Rerun .rrd)", description=__doc__)
    show.add_argument("file", type=Path, metavar="FILE", help="a scenario YAML file or a point file (CSV/TSV)")
    show.add_argument("--out", type=Path, metavar="PNG", help="image path (default: out/track-<name>.png)")
    show.add_argument("--rerun", type=Path, metavar="RRD", help="also write a Rerun recording of the track")
    show.add_argument("--closed", action="store_true", help="point file: the course is a loop")
    show.set_defaults(func=run_show)
    parser.set_defaults(func=lambda args: parser.print_help() or 2)


def run_show(args: argparse.Namespace) -> int:
    name, track = load_track(args.file, args.closed)
    png = args.out or DEFAULT_OUT / f"track-{_slug(name)}.png"
    check_image_name(png)
    check_output("--out", png, None if args.out else PNG_HEAD)  # the default path replaces only an image
    check_output("--rerun", args.rerun, RRD_HEAD)
    print(f"{name}: {course_figures(track).describe()}")
    write_png(track, name, png)
    print(f"wrote {png}")
    if args.rerun:
        write_rrd(track, name, args.rerun)
        print(f"wrote {args.rerun}")
    return 0


def check_image_name(path: Path) -> None:
    """The file name's suffix picks the image format; one matplotlib cannot write is an error."""
    from hil.extras import require

    require("matplotlib", "report", "hil track show --out")
    from matplotlib.backend_bases import FigureCanvasBase

    formats = FigureCanvasBase.get_supported_filetypes()
    if path.suffix.lower().lstrip(".") not in formats:
        listed = ', '.join('.' + f for f in sorted(formats))
        raise HilError(f"--out: '{path}' needs an image suffix: .png or one of {listed}")


def load_track(path: Path, closed: bool = False) -> tuple[str, Track]:
    """(name, track) of a scenario file or a point file; :class:`HilError` naming the file otherwise."""
    why = safe_read.problem(path)
    if why:
        raise HilError(f"{safe_read.visible(str(path))}: {why}")
    if path.suffix.lower() in SCENARIO_SUFFIXES:
        loaded = load_scenario(path)  # builds the track, reporting its errors on the scenario's lines
        return loaded.scenario.name, loaded.track
    points = read_points(path)
    spec = TrackSpec(file=path.name, closed=closed, line_width_mm=points.line_width_mm or 19.0)
    return points.meta.get("course_id", path.stem), build_track(spec, path.parent)


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_") or "track"


def _title(track: Track, name: str) -> str:
    radius = track.min_radius_m()
    radius_text = "no arcs" if math.isinf(radius) else f"min radius {radius * 1000:.0f} mm"
    corners = f", {len(track.corners_s)} right angles" if len(track.corners_s) else ""
    return (f"{name}: {track.length_m:.2f} m, {radius_text}{corners}, "
            f"{'closed' if track.closed else 'open'}")


def write_png(track: Track, name: str, path: Path) -> None:
    """The centreline coloured by curvature, markers with their arc length, the start (and goal), corners."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize
    from matplotlib.transforms import offset_copy
    from mpl_toolkits.axes_grid1 import make_axes_locatable

    xy, k = track.xy, np.asarray(track.curvature[:-1], float)
    span = np.ptp(xy, axis=0).max()
    fig, ax = plt.subplots(figsize=(10, 8), dpi=120)
    limit = max(float(np.abs(k).max()), CURVATURE_SPAN)
    segments: Any = np.stack([xy[:-1], xy[1:]], axis=1)  # an array of segments (the stubs say a Sequence)
    lines = LineCollection(segments, array=k, cmap="coolwarm",
                           norm=Normalize(-limit, limit), linewidths=2.5, capstyle="round", zorder=2)
    ax.add_collection(lines)
    fig.colorbar(lines, cax=make_axes_locatable(ax).append_axes("right", size="3%", pad=0.15),
                 label="curvature (1/m), + = left")
    _draw_markers(ax, track, span)
    x, y, th = track.start_pose()
    ax.plot([x], [y], marker=(3, 0, math.degrees(th) - 90.0), markersize=14, color="tab:green", zorder=4,
            linestyle="none", label="start")
    if not track.closed:
        ax.plot(*xy[-1], marker="s", markersize=9, color="tab:red", zorder=4, linestyle="none", label="goal")
    if len(track.corners_s):
        cx, cy, _ = track.pose_at(track.corners_s)
        ax.plot(cx, cy, marker="X", markersize=11, color="tab:purple", linestyle="none", zorder=5,
                label="right angle (L: turns left, R: turns right)")
        for px, py, turn in zip(cx, cy, track.corner_turns):
            ax.annotate("L" if turn > 0 else "R", (px, py), textcoords="offset points", xytext=(7, 7),
                        color="tab:purple", fontsize=9, weight="bold")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.margins(0.05)
    _min_extent(ax, 0.25)
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(_title(track, name))
    # under the axes, never over the course (it covered the goal of an open track)
    below = offset_copy(ax.transAxes, fig=fig, y=-32, units="points")  # clear of the x label
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, 0.0), bbox_transform=below, ncol=4, fontsize=8,
              frameon=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)


def _min_extent(ax, share: float) -> None:
    """Widen the shorter axis to ``share`` of the longer one: a straight track is not a sliver."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    need = share * max(x1 - x0, y1 - y0)
    if x1 - x0 < need:
        ax.set_xlim((x0 + x1 - need) / 2, (x0 + x1 + need) / 2)
    if y1 - y0 < need:
        ax.set_ylim((y0 + y1 - need) / 2, (y0 + y1 + need) / 2)


def _draw_markers(ax, track: Track, span: float) -> None:
    """A tick across the line at every marker; every n-th labelled with its arc length (m)."""
    s = track.markers_s
    x, y, th = track.pose_at(s)
    half = 0.012 * span
    nx, ny = -np.sin(th) * half, np.cos(th) * half
    ticks = ax.plot(np.stack([x - nx, x + nx]), np.stack([y - ny, y + ny]), color="black", linewidth=1.0, zorder=3)
    ticks[0].set_label("markers (label: s in m)")
    every = max(1, math.ceil(len(s) / 20))
    for i in range(0, len(s), every):
        ax.annotate(f"{s[i]:g}", (x[i] + nx[i], y[i] + ny[i]), fontsize=7, color="dimgray",
                    textcoords="offset points", xytext=(2, 2))


def write_rrd(track: Track, name: str, path: Path) -> None:
    """A static Rerun recording: centreline coloured by curvature, markers, start, corners (y up on screen)."""
    from hil.extras import require

    require("matplotlib", "report", "hil track show --rerun")  # its colour map
    rr = require("rerun", "rerun", "hil track show --rerun")
    import matplotlib

    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(APP_ID)
    rec.save(path)
    rec.log("world", rr.Transform3D(mat3x3=np.diag([1.0, -1.0, 1.0])), static=True)
    k = track.curvature[:-1]
    limit = max(float(np.abs(k).max()), CURVATURE_SPAN)
    colors = (matplotlib.colormaps["coolwarm"]((k / limit + 1.0) / 2.0)[:, :3] * 255).astype(np.uint8)
    rec.log("world/track/centreline", rr.LineStrips2D(np.stack([track.xy[:-1], track.xy[1:]], axis=1),
                                                      radii=track.line_width_m / 2.0, colors=colors), static=True)
    x, y, _ = track.pose_at(track.markers_s)
    rec.log("world/track/markers", rr.Points2D(np.column_stack([x, y]), radii=0.006, colors=(0, 0, 0),
                                               labels=[f"{s:g} m" for s in track.markers_s]), static=True)
    rec.log("world/track/start", rr.Points2D([track.start_pose()[:2]], radii=0.02, colors=(0, 160, 0),
                                             labels=["start"]), static=True)
    if len(track.corners_s):
        cx, cy, _ = track.pose_at(track.corners_s)
        rec.log("world/track/corners", rr.Points2D(np.column_stack([cx, cy]), radii=0.015, colors=(150, 0, 200),
                                                   labels=["L" if t > 0 else "R" for t in track.corner_turns]),
                static=True)
    rec.log("track/summary", rr.TextDocument(_title(track, name)), static=True)
    rec.flush()
    rec.disconnect()
