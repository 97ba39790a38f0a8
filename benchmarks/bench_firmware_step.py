"""Cost of one ReferenceFirmware.step in CPython, on synthetic frames (no plant).

Prints µs per step (best of several repeats: the machine may be shared) for the
mapping lap (line position, 2.14 ×2, odometry, line point, map storage, PID, PI ×2)
and the fast lap (profile lookup instead of storage), with the same machine
reference loop as ``bench_world_step.py`` so figures from different moments and
machines can be compared. The frames sweep the line across the bar and advance
the encoders with wrap at 0.5 m/s, so the hot path is the one of a mapping lap.

    .venv/bin/python benchmarks/bench_firmware_step.py
"""

from __future__ import annotations

import math
import time

from device_models.frames import SensorFrame
from firmware_ref.config import FirmwareConfig
from firmware_ref.firmware import ReferenceFirmware

STEPS = 40_000
REPEATS = 7
WHITE, BLACK = 600, 3600


def synthetic_frames(n_frames: int, n_sensors: int = 10, pitch: float = 0.012) -> list[SensorFrame]:
    """A line that wanders ±30 mm under the bar; wheels at 0.5 m/s ± a turn."""
    frames = []
    counts_per_step = 0.5e-3 / (math.pi * 0.06 / 40960)
    enc_l = enc_r = 0.0
    for k in range(n_frames):
        f = SensorFrame(n_sensors)
        line = 0.030 * math.sin(2 * math.pi * k / 997)
        for j in range(n_sensors):
            d = abs((j - (n_sensors - 1) / 2) * pitch - line)
            cover = min(1.0, max(0.0, (0.0095 + 0.003 - d) / 0.006))
            f.adc[j] = int(WHITE + (BLACK - WHITE) * cover + 7 * math.sin(k * 1.3 + j))
        enc_l += counts_per_step * (1 - 0.1 * math.sin(k / 300))
        enc_r += counts_per_step * (1 + 0.1 * math.sin(k / 300))
        f.enc_left, f.enc_right = int(enc_l) & 0xFFFF, int(enc_r) & 0xFFFF
        f.t_us = (k * 1000) & 0xFFFFFFFF
        f.vbat_adc = 3061
        frames.append(f)
    return frames


def time_mode(fw: ReferenceFirmware, mode: str, frames: list[SensorFrame]) -> float:
    """Best µs/step over ``REPEATS`` runs of ``STEPS`` steps, each from a fresh ``set_mode``."""
    best = float("inf")
    for _ in range(REPEATS):
        fw.set_mode(mode)
        step, n = fw.step, len(frames)
        t0 = time.perf_counter()
        for k in range(STEPS):
            step(frames[k % n])
        best = min(best, (time.perf_counter() - t0) / STEPS * 1e6)
    return best


def reference() -> float:
    """µs for 100 float multiply-adds in a Python loop: how fast this machine is right now."""
    def loop() -> None:
        y = 1.5
        for _ in range(100):
            y = y * 1.0000001 + 0.1

    best = float("inf")
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for _ in range(1000):
            loop()
        best = min(best, (time.perf_counter() - t0) / 1000)
    return best * 1e6


def main() -> None:
    frames = synthetic_frames(4096)
    fw = ReferenceFirmware(FirmwareConfig())
    background = SensorFrame(10)
    background.adc = [WHITE] * 10
    background.vbat_adc = 3061
    fw.set_mode("calibrate")
    for _ in range(200):
        fw.step(background)
    mapping = time_mode(fw, "mapping", frames)
    samples = len(fw.export_map())
    fast = time_mode(fw, "fast", frames)
    idle = time_mode(fw, "idle", frames)
    print(f"ReferenceFirmware.step, best of {REPEATS} × {STEPS} synthetic frames (CPython):")
    print(f"  mapping lap        : {mapping:6.2f} µs/step  ({samples} map samples per repeat)")
    print(f"  fast lap           : {fast:6.2f} µs/step")
    print(f"  idle               : {idle:6.2f} µs/step  (line position + wheel speeds + telemetry)")
    print(f"  machine reference  : {reference():6.2f} µs per 100 Python float multiply-adds")


if __name__ == "__main__":
    main()
