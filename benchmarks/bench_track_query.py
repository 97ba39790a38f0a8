"""Cost of the per-step track queries (a script, not a test): ``python benchmarks/bench_track_query.py``.

A 10-sensor bar (12 mm pitch) rides along a robotrace course at 1 kHz and 1 m/s
(1 mm per step) with a weaving lateral offset (±15 mm) and heading error (±8°);
the script times ``TrackCursor.nearest_many`` over the 10 sensors and
``TrackCursor.nearest`` of the bar centre, per call, over the whole course.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from hil.scenario import TrackSpec
from hil.track_build import build_track

TRACKS = Path(__file__).resolve().parent.parent / "scenarios" / "tracks" / "robotrace"


def bar_positions(track, step_m: float, sensors: int, pitch_m: float) -> list[tuple[list[float], list[float]]]:
    """Sensor positions (xs, ys) for each step along the course."""
    s = np.arange(0.0, track.length_m, step_m)
    x, y, th = track.pose_at(s)
    weave = 0.015 * np.sin(2.0 * np.pi * s / 0.7)
    yaw = th + math.radians(8.0) * np.sin(2.0 * np.pi * s / 0.45)
    cx, cy = x - weave * np.sin(th), y + weave * np.cos(th)
    offsets = (np.arange(sensors) - 0.5 * (sensors - 1)) * pitch_m
    xs = cx[:, None] - offsets[None, :] * np.sin(yaw)[:, None]
    ys = cy[:, None] + offsets[None, :] * np.cos(yaw)[:, None]
    return list(zip(xs.tolist(), ys.tolist()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--course", default="2025alljapan")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    spec = TrackSpec(file=f"{args.course}.tsv")
    t0 = time.perf_counter()
    track = build_track(spec, TRACKS)
    t1 = time.perf_counter()
    cursor = track.cursor()
    t2 = time.perf_counter()
    steps = bar_positions(track, 0.001, 10, 0.012)
    centres = [(sum(xs) / len(xs), sum(ys) / len(ys)) for xs, ys in steps]
    out_lat, out_s = [0.0] * 10, [0.0] * 10
    many = single = math.inf
    for _ in range(args.repeat):
        nearest_many, nearest = cursor.nearest_many, cursor.nearest
        t = time.perf_counter()
        for xs, ys in steps:
            nearest_many(xs, ys, out_lat, out_s)
        many = min(many, (time.perf_counter() - t) / len(steps))
        t = time.perf_counter()
        for x, y in centres:
            nearest(x, y)
        single = min(single, (time.perf_counter() - t) / len(centres))
    print(f"course {args.course}: {track.length_m:.2f} m, {len(steps)} steps of 1 mm; "
          f"build {1e3 * (t1 - t0):.0f} ms, cursor index {1e3 * (t2 - t1):.0f} ms")
    print(f"nearest_many, 10 sensors: {1e6 * many:.2f} µs per call ({1e6 * many / 10:.2f} µs per point)")
    print(f"nearest, bar centre:      {1e6 * single:.2f} µs per call")


if __name__ == "__main__":
    main()
