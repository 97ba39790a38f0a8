"""Reflectance sensor bar: 10 × KTIR0711S read by the 12-bit ADC.

Each sensor sees a disc footprint on the floor; its reading is linear in the fraction
``C`` of that disc the line covers (the nearest line piece, a straight strip locally):

    counts = U_bg,i + (U_line,i − U_bg,i)·C(|d|) + noise,   rounded, clipped to 0..4095

``U`` over black is ``black_counts`` (little IR comes back, the phototransistor barely
conducts and its pull-up holds the voltage high: thesis 2.1); over white it is
``black + (white − black)·g_i·(h₀/h)²``:
per-sensor gain ``g_i ~ 1 + gain_spread·N(0,1)``, inverse-square fall of the reflected
light with the height ``h``; both shifted by a per-sensor offset
``offset_spread·N(0,1)`` and lowered by ambient light. The bar height changes with the
offset (``height_per_offset``), which rescales the contrast and widens the
footprint (``ρ ∝ h``): hence calibration after moving the bar.

``C(|d|)`` is precomputed once per run as a 1 µm table, so a reading is a table read.
"""

from __future__ import annotations

import math
from math import floor

import numpy as np

from device_models.errors import ModelError
from device_models.frames import ADC_MAX
from device_models.params import ReflectanceParams, RobotParams

REFERENCE_OFFSET_M = 0.125  # offset at which the bar sits at ``height_m``
TABLE_STEP_M = 1e-6


def disc_fraction_below(u, radius: float):
    """Fraction of a disc of ``radius`` centred at 0 that lies at abscissa < ``u`` (float or array)."""
    t = np.clip(np.asarray(u) / radius, -1.0, 1.0)
    return 0.5 + (np.arcsin(t) + t * np.sqrt(1.0 - t * t)) / math.pi


def line_coverage(d, line_width: float, radius: float):
    """Fraction of a disc footprint covered by a straight strip of ``line_width`` at lateral distance ``d``.

    Symmetric in ``d``, non-increasing in ``|d|``, zero beyond ``line_width/2 + radius``.
    """
    half = 0.5 * line_width
    return disc_fraction_below(d + half, radius) - disc_fraction_below(d - half, radius)


def coverage_table(line_width: float, radius: float, step: float = TABLE_STEP_M) -> list[float]:
    """``C(i·step)`` for ``i = 0 ..`` until the footprint leaves the line (last two entries 0)."""
    n = math.ceil((0.5 * line_width + radius) / step) + 2
    return np.maximum(line_coverage(np.arange(n) * step, line_width, radius), 0.0).tolist()


def sensor_height_m(spec: ReflectanceParams, offset_m: float) -> float:
    """Bar height above the floor at an offset (the rail is not quite parallel to the floor)."""
    h = spec.height_m + spec.height_per_offset * (offset_m - REFERENCE_OFFSET_M)
    if h <= 0.0:
        raise ModelError(f"sensor height {h * 1e3:g} mm at offset {offset_m * 1e3:g} mm is not above the floor")
    return h


class ReflectanceArray:
    """The bar's per-run constants and its per-step read."""

    __slots__ = ("n", "lateral_offsets_m", "reach_m", "white_level", "black_level",
                 "float_channels", "int_channels", "_delta", "_table", "_inv_step")

    def __init__(self, spec: ReflectanceParams, robot: RobotParams, noise_counts: float, line_width_m: float,
                 line_color: str, offset_m: float, rng: np.random.Generator, dead_sensor: int | None = None):
        n = robot.sensor_count
        self.n = n
        pitch = robot.sensor_pitch_m
        # index 0 is the rightmost sensor (body y < 0)
        self.lateral_offsets_m = [(i - 0.5 * (n - 1)) * pitch for i in range(n)]
        h = sensor_height_m(spec, offset_m)
        radius = spec.footprint_radius_m * h / spec.height_m
        contrast = (spec.height_m / h) ** 2
        self._table = coverage_table(line_width_m, radius)
        self._inv_step = 1.0 / TABLE_STEP_M
        self.reach_m = (len(self._table) - 2) * TABLE_STEP_M  # C = 0 from here on
        gains = 1.0 + spec.gain_spread * rng.standard_normal(n)
        offsets = spec.offset_spread_counts * rng.standard_normal(n)
        black = [spec.black_counts + float(o) - spec.ambient_counts for o in offsets]
        white = [b + (spec.white_counts - spec.black_counts) * float(g) * contrast for b, g in zip(black, gains)]
        if dead_sensor is not None:
            if not 0 <= dead_sensor < n:
                raise ModelError(f"faults.dead_sensor {dead_sensor} is not a sensor index (0..{n - 1})")
            black[dead_sensor] = white[dead_sensor]  # stuck at white
        self.white_level, self.black_level = white, black  # noise-free counts over each surface
        line, bg = (black, white) if line_color == "black" else (white, black)
        self._delta = [ln - b for ln, b in zip(line, bg)]
        # noise channel i: the background reading bg_i + σ·z_i, as a float and pre-rounded
        self.float_channels = [(i, b, noise_counts) for i, b in enumerate(bg)]
        self.int_channels = [(i, b, noise_counts, 0, ADC_MAX) for i, b in enumerate(bg)]

    # the constants, read-only (the fused World and the mapping bound read them)
    @property
    def coverage(self) -> list[float]:
        """``C(i·TABLE_STEP_M)``, the line's cover of a footprint by distance (``coverage_table``)."""
        return self._table

    @property
    def inv_step(self) -> float:
        """1 / TABLE_STEP_M: a distance (m) times this is its index in ``coverage``."""
        return self._inv_step

    @property
    def contrast(self) -> list[float]:
        """Per sensor, line reading − background reading (noise-free counts)."""
        return self._delta

    def read(self, lateral: list, fpre: list, fk: int, ipre: list, ik: int, out: list, background: bool) -> None:
        """Fill ``out`` with the counts for each sensor's distance to the line (m, ``inf`` = none).

        ``fpre[fk+i]`` / ``ipre[ik+i]`` hold sensor i's noisy background reading this step
        (float / rounded and clipped); ``background`` shows bare background everywhere.
        """
        n = self.n
        out[:] = ipre[ik:ik + n]  # background everywhere, then the sensors the line reaches
        if background:
            return
        table, inv, reach, delta = self._table, self._inv_step, self.reach_m, self._delta
        i = 0
        for a in lateral:
            if -reach < a < reach:
                u = fpre[fk + i] + delta[i] * table[floor((a if a > 0.0 else -a) * inv)]
                out[i] = 0 if u <= 0.0 else (ADC_MAX if u >= ADC_MAX else floor(u + 0.5))
            i += 1
