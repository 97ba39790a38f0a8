"""The run trace: ground truth, frames, commands and telemetry as columnar arrays.

Recording is on the hot path: one ``attrgetter`` call per record (a C call that
reads all the fields at once) extending flat lists; they become numpy columns in
one conversion each at the end of the run.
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
    """Extends flat lists by one row per control step; ``finish`` builds the ``Trace``."""

    _GROUPS = (TRUTH_FIELDS, FRAME_FIELDS, COMMAND_FIELDS, TELEMETRY_FIELDS)

    def __init__(self) -> None:
        self._getters = tuple(attrgetter(*names) for names in self._GROUPS)
        self._values: list[float] = []  # per step: truth, frame, command, telemetry fields, progress
        self._adc: list[int] = []
        self._lateral: list[float] = []
        self._gyro: list[int] = []
        self._phase: list[int] = []
        self._n_sensors = 0

    def recorder(self, phase: str, world, frame, target):
        """Return the per-step ``record(cmd, progress_m)`` closure for one phase (hot path).

        ``progress_m`` is the arc length the sensor bar has travelled along the
        track since the lap started.
        """
        phase_id = PHASES.index(phase)
        self._n_sensors = len(frame.adc)
        truth_of, frame_of, command_of, telemetry_of = self._getters
        truth, adc, lateral, gyro = world.truth, frame.adc, world.truth.sensor_lateral_m, frame.gyro
        put, put_adc, put_lat, put_gyro, put_phase = (
            self._values.extend, self._adc.extend, self._lateral.extend, self._gyro.extend, self._phase.append)

        def record(cmd, progress_m: float) -> None:
            put(truth_of(truth))
            put(frame_of(frame))
            put(command_of(cmd))
            put(telemetry_of(target.telemetry))
            put((progress_m,))
            put_adc(adc)
            put_lat(lateral)
            put_gyro(gyro)
            put_phase(phase_id)

        return record

    def finish(self, maps: dict[str, Any], meta: dict[str, Any]) -> Trace:
        """Columns of every complete row (Ctrl-C may have cut the last one short)."""
        widths = [len(names) for names in self._GROUPS]
        width, k = sum(widths) + 1, self._n_sensors
        n = min(len(self._phase), len(self._values) // width, len(self._gyro) // 3,
                len(self._adc) // k if k else 0, len(self._lateral) // k if k else 0)
        # fromiter with a count reads the complete rows without copying the lists first (2× faster)
        values = np.fromiter(self._values, dtype=float, count=n * width).reshape(n, width)
        columns, start = [], 0
        for names, width in zip(self._GROUPS, widths):
            columns.append({name: values[:, start + i] for i, name in enumerate(names)})
            start += width
        truth, frame, command, telemetry = columns
        return Trace(
            step=np.arange(n),
            phase=np.fromiter(self._phase, dtype=np.int8, count=n),
            progress_m=values[:, start],
            truth=truth,
            frame=frame,
            adc=np.fromiter(self._adc, dtype=np.uint16, count=n * k).reshape(n, k),
            sensor_lateral_m=np.fromiter(self._lateral, dtype=float, count=n * k).reshape(n, k),
            gyro=np.fromiter(self._gyro, dtype=np.int16, count=n * 3).reshape(n, 3),
            command=command,
            telemetry=telemetry,
            maps=maps,
            meta=meta,
        )
