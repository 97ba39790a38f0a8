"""The run trace: ground truth, frames, commands and telemetry as columnar arrays.

Recording is on the hot path: one ``attrgetter`` call per record (a C call that
reads all the fields at once) and one ``list.append`` per group; the rows are
turned into numpy columns once, at the end of the run.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from operator import attrgetter
from typing import Any

import numpy as np

PHASES = ("calibrate", "mapping", "fast")

TRUTH_FIELDS = (
    "t_s", "x", "y", "theta", "v", "omega", "wheel_angle_left", "wheel_angle_right",
    "slip_lateral", "sliding", "bar_lateral_m", "s_m",
)
FRAME_FIELDS = ("t_us", "enc_left", "enc_right", "vbat_adc")
COMMAND_FIELDS = ("duty_left", "duty_right", "brake")
TELEMETRY_FIELDS = (
    "h_m", "line_found", "x_m", "y_m", "theta_rad", "line_x_m", "line_y_m",
    "v_target_left_mps", "v_target_right_mps", "v_est_left_mps", "v_est_right_mps", "s_m",
)


@dataclass
class Trace:
    """Columns of one run, indexed by step; ``phase`` says which lap a step is in."""

    step: np.ndarray
    phase: np.ndarray
    truth: dict[str, np.ndarray]
    frame: dict[str, np.ndarray]
    progress_m: np.ndarray
    adc: np.ndarray
    sensor_lateral_m: np.ndarray
    gyro: np.ndarray
    command: dict[str, np.ndarray]
    telemetry: dict[str, np.ndarray]
    maps: dict[str, Any] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.step)

    def lap(self, phase: str) -> np.ndarray:
        """Boolean mask of the steps of one phase."""
        return self.phase == PHASES.index(phase)


class TraceRecorder:
    """Appends one row per control step; ``finish`` builds the ``Trace``."""

    def __init__(self) -> None:
        self._truth = attrgetter(*TRUTH_FIELDS)
        self._frame = attrgetter(*FRAME_FIELDS)
        self._command = attrgetter(*COMMAND_FIELDS)
        self._telemetry = attrgetter(*TELEMETRY_FIELDS)
        self._rows: list[tuple] = []
        self._adc: list[tuple] = []
        self._lateral: list[tuple] = []
        self._gyro: list[tuple] = []
        self._phase: list[int] = []
        self._progress: list[float] = []

    def recorder(self, phase: str, world, frame, target):
        """Return the per-step ``record(cmd, progress_m)`` closure for one phase (hot path).

        ``progress_m`` is the arc length the sensor bar has travelled along the
        track since the lap started.
        """
        phase_id = PHASES.index(phase)
        truth_of, frame_of, command_of, telemetry_of = self._truth, self._frame, self._command, self._telemetry
        truth = world.truth
        append_row, append_adc, append_lat, append_gyro, append_phase, append_progress = (
            self._rows.append, self._adc.append, self._lateral.append, self._gyro.append,
            self._phase.append, self._progress.append)

        def record(cmd, progress_m: float) -> None:
            append_row((truth_of(truth), frame_of(frame), command_of(cmd), telemetry_of(target.telemetry)))
            append_adc(tuple(frame.adc))
            append_lat(tuple(truth.sensor_lateral_m))
            append_gyro(tuple(frame.gyro))
            append_phase(phase_id)
            append_progress(progress_m)

        return record

    def finish(self, maps: dict[str, Any], meta: dict[str, Any]) -> Trace:
        n = len(self._rows)

        def group(index: int, names: tuple[str, ...]) -> dict[str, np.ndarray]:
            if n == 0:
                return {name: np.zeros(0) for name in names}
            block = np.array([row[index] for row in self._rows], dtype=float)
            return {name: block[:, i] for i, name in enumerate(names)}

        frame = group(1, FRAME_FIELDS)
        return Trace(
            step=np.arange(n),
            phase=np.array(self._phase, dtype=np.int8),
            progress_m=np.array(self._progress, dtype=float),
            truth=group(0, TRUTH_FIELDS),
            frame=frame,
            adc=np.array(self._adc, dtype=np.uint16).reshape(n, -1),
            sensor_lateral_m=np.array(self._lateral, dtype=float).reshape(n, -1),
            gyro=np.array(self._gyro, dtype=np.int16).reshape(n, 3),
            command=group(2, COMMAND_FIELDS),
            telemetry=group(3, TELEMETRY_FIELDS),
            maps=maps,
            meta=meta,
        )
