"""Eq. 3.24 on every run: the bound ξ_l of each map sample against its actual error.

The bound is computed from the scenario's own error magnitudes (:func:`magnitudes`,
derivation in ``docs/fidelity.md``, "Eq. 3.24 on every run") along the firmware's
own map (its θ_k, T_k); the actual error is the distance from the firmware's line
point to the point where the bar's axis crossed the true line at the sample's time
(the trace's true pose). Samples whose line point was held (not measured, eq. 3.9 not
evaluated) are not judged. No margin factor anywhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from device_models.reflectance import ReflectanceArray
from firmware_ref.config import FirmwareConfig
from firmware_ref.line_position import LineSensor
from hil.model_params import reflectance_params, robot_params

DH_SEEDS = 12          # per-run spread draws of the Δh estimate
DH_POSITIONS = 301     # line positions across the bar per draw and angle
DH_BIN_M = 1e-3        # Δh is tabled by the measured ĥ in bins this wide
CROSSING_CHUNK = 1_000_000  # map samples × track vertices per pass of the crossing search


@dataclass(frozen=True)
class Magnitudes:
    """Error magnitudes of one scenario at one offset (SI)."""

    eps: tuple[float, float]         # true / firmware wheel diameter − 1, left and right
    base_fw_m: float                 # L the firmware uses (eq. 3.6)
    base_true_m: float               # the plant's wheel base
    travel_bound_m: tuple[float, float]  # wheel travel error that does not grow: 1 count + the full gear play
    midpoint: bool                   # odometry order: midpoint (else eq. 3.8 as printed)
    dh: DhTable                      # Δh by measured ĥ (:func:`line_measurement_error`)


def magnitudes(scenario, offset_mm: float, min_radius_m: float = math.inf) -> Magnitudes:
    """ΔT, Δθ, Δh sources from the scenario: plant ``true_wheel_*`` vs the firmware's constants,
    encoder counts per turn, gear play, and Δh from the bar model (:func:`line_measurement_error`)."""
    robot, plant, fw = scenario.robot, scenario.plant, scenario.firmware.at_offset(offset_mm)
    d_fw = (fw.wheel_diameter_mm or robot.wheel_diameter_mm) / 1e3
    d_true = [d / 1e3 for d in (plant.true_wheel_diameter_mm or (robot.wheel_diameter_mm,) * 2)]
    play = math.radians(plant.motor.backlash_deg)
    # the counter's floor and the gear gap may each change by up to their full width since the lap start
    travel = tuple(math.pi * d / robot.encoder_counts_per_rev + play * d / 2 for d in d_true)
    return Magnitudes(
        eps=(d_true[0] / d_fw - 1.0, d_true[1] / d_fw - 1.0),
        base_fw_m=(fw.wheel_base_mm or robot.wheel_base_mm) / 1e3,
        base_true_m=(plant.true_wheel_base_mm or robot.wheel_base_mm) / 1e3,
        travel_bound_m=travel,
        midpoint=fw.odometry == "midpoint",
        dh=_cached_line_measurement_error(scenario, offset_mm, min_radius_m),
    )


_DH_CACHE: dict[tuple[str, float, float], DhTable] = {}
_DH_FIELDS = {"robot": True, "sensors": True, "noise": True, "faults": True, "firmware": True, "plant": True,
              "track": {"line_width_mm", "line_color"}, "run": {"calibration_s", "control_rate_hz"}}


def _cached_line_measurement_error(scenario, offset_mm: float, min_radius_m: float) -> DhTable:
    """:func:`line_measurement_error`, once per process for the fields it reads (its draws are seeded,
    so a sweep's seeds of one scenario and offset share one table; ~0.15 s each otherwise)."""
    key = (scenario.model_dump_json(include=_DH_FIELDS), offset_mm, min_radius_m)
    if key not in _DH_CACHE:
        if len(_DH_CACHE) >= 64:
            _DH_CACHE.clear()
        _DH_CACHE[key] = line_measurement_error(scenario, offset_mm, min_radius_m)
    return _DH_CACHE[key]


def line_measurement_error(scenario, offset_mm: float, min_radius_m: float = math.inf) -> DhTable:
    """Δh by the measured line position ĥ: the largest |ĥ − h| of the firmware's line position (2.1–2.4,
    after its calibration 2.3) on the scenario's bar model, in ``DH_BIN_M`` bins of ĥ, over true line
    positions h across the whole bar (out to where the outer sensor last sees the line), ``DH_SEEDS``
    draws of the sensor spread and ADC noise, and line angles 0, ψ/2, ψ to the bar's normal,
    ψ = asin(l / 2R_min) (the chord from the wheel axis to the bar on the tightest arc). Readings the
    firmware does not measure (lost, wide) are left out, as they are from the map."""
    robot, sensors, track = scenario.robot, scenario.sensors, scenario.track
    cfg = FirmwareConfig.from_scenario(scenario, offset_mm)
    n, pitch = robot.sensor_count, robot.sensor_pitch_mm / 1e3
    psi = math.asin(min(1.0, offset_mm / 1e3 / (2.0 * min_radius_m)))
    cal_steps = max(1, int(round(scenario.run.calibration_s * scenario.run.control_rate_hz)))
    sigma = scenario.noise.adc_noise_counts
    h_est, h_err = [], []
    for seed in range(DH_SEEDS):
        rng = np.random.default_rng(10_000 + seed)
        bar = ReflectanceArray(reflectance_params(sensors), robot_params(robot), sigma, track.line_width_mm / 1e3,
                               track.line_color, offset_mm / 1e3, rng, scenario.faults.dead_sensor)
        bg = np.array([b for _, b, _ in bar.float_channels])
        delta, table = np.array(bar.contrast), np.array(bar.coverage)
        sensor = LineSensor(n, pitch, track.line_color, cfg.adc_max, cfg.line_threshold, cfg.max_line_sensors,
                            cfg.line_vertex_at)
        sensor.start_calibration()
        for u in _counts(bg + sigma * rng.standard_normal((cal_steps, n)), cfg.adc_max):
            sensor.calibrate(u)
        offsets = np.array(bar.lateral_offsets_m)
        for angle in (0.0, 0.5 * psi, psi):
            edge = 0.5 * (n - 1) * pitch + bar.reach_m / math.cos(angle)
            positions = np.linspace(-edge, edge, DH_POSITIONS)
            a = np.abs((offsets[None, :] - positions[:, None]) * math.cos(angle))
            cover = np.where(a < bar.reach_m, table[np.minimum((a / 1e-6).astype(int), len(table) - 1)], 0.0)
            u = bg + delta * cover + sigma * rng.standard_normal(cover.shape)
            for h_true, reading in zip(positions, _counts(u, cfg.adc_max)):
                sensor.h_line, sensor.turn = h_true, 0     # the last reading was here (no lost-line memory)
                h = sensor.update(reading)
                if sensor.found and not sensor.crossing:
                    h_est.append(h)
                    h_err.append(abs(h - h_true))
    return DhTable.of(np.array(h_est), np.array(h_err))


@dataclass(frozen=True)
class DhTable:
    """Δh (m) by bins of the measured ĥ (``DH_BIN_M`` wide, centred on 0); a bin no reading fell in
    takes the largest Δh of all."""

    dh_m: np.ndarray
    worst_m: float

    @classmethod
    def of(cls, h_est: np.ndarray, h_err: np.ndarray) -> DhTable:
        if h_est.size == 0:
            return cls(np.zeros(1), 0.0)
        k = np.round(h_est / DH_BIN_M).astype(int)
        half = int(np.abs(k).max())
        dh = np.full(2 * half + 1, -1.0)
        np.maximum.at(dh, k + half, h_err)
        worst = float(h_err.max())
        return cls(np.where(dh < 0.0, worst, dh), worst)

    def at(self, h_m: np.ndarray) -> np.ndarray:
        half = (len(self.dh_m) - 1) // 2
        k = np.clip(np.round(np.asarray(h_m, float) / DH_BIN_M).astype(int), -half, half)
        return self.dh_m[k + half]

    def centre_m(self, half_span_m: float) -> float:
        """The largest Δh of the bins within ``half_span_m`` of the bar centre."""
        half = (len(self.dh_m) - 1) // 2
        k = int(half_span_m / DH_BIN_M)
        return float(self.dh_m[max(0, half - k):half + k + 1].max())


def _counts(u: np.ndarray, u_max: int) -> list[list[int]]:
    return np.clip(np.floor(u + 0.5), 0, u_max).astype(int).tolist()


def line_bound(m: Magnitudes, theta: np.ndarray, s_r: np.ndarray, t_s: np.ndarray, h_m: np.ndarray,
               rate_hz: float, offset_m: float, dtheta_scale: float = 1.0) -> np.ndarray:
    """ξ_l (m) at each map sample (eq. 3.24) from the map's robot headings θ_k, path lengths s_r and
    measured line positions h (Δh looked up by h).

    Per increment k (T_k, R_k from the map, wheel travels ds = T ± R·L/2):
    ΔT_k = (|ε_l ds_l| + |ε_r ds_r|)/2 (wheel diameter); ΔR_k = |ds_r − ds_l|·|1/L_true − 1/L_fw|
    + (|ε_r ds_r| + |ε_l ds_l|)/L_true (wheel base, diameter difference); the heading uncertainty
    Θ_i = Σ ΔR_k + (δ_l + δ_r)/L_true (3.19, total differential of θ_i = Σ R_k; δ: travel bound of
    the counts and gear play, not accumulated: the counters are cumulative). Eq. 3.8 as printed
    turns each step's translation by R/2 from the arc's chord: a direction error |R_k|/(2 n_k) over
    the n_k control steps of the increment (0 for the midpoint rule). ``dtheta_scale`` scales every
    Δθ term (a deliberately wrong bound, for tests).
    """
    theta, s_r = np.asarray(theta, float), np.asarray(s_r, float)
    T = np.diff(s_r, prepend=0.0)
    R = np.diff(theta, prepend=0.0)
    eps_l, eps_r = m.eps
    dsl, dsr = T - 0.5 * R * m.base_fw_m, T + 0.5 * R * m.base_fw_m
    dT = 0.5 * (abs(eps_l) * np.abs(dsl) + abs(eps_r) * np.abs(dsr))
    dR = (np.abs(dsr - dsl) * abs(1.0 / m.base_true_m - 1.0 / m.base_fw_m)
          + (abs(eps_r) * np.abs(dsr) + abs(eps_l) * np.abs(dsl)) / m.base_true_m)
    theta_unc = dtheta_scale * (np.cumsum(dR) + sum(m.travel_bound_m) / m.base_true_m)   # 3.19
    steps = np.maximum(1.0, np.round(np.diff(np.asarray(t_s, float), prepend=0.0) * rate_hz))
    direction = theta_unc + (0.0 if m.midpoint else dtheta_scale * np.abs(R) / (2.0 * steps))
    c, s = np.abs(np.cos(theta)), np.abs(np.sin(theta))
    ex = np.cumsum(dT * c + direction * np.abs(T) * s)                                       # 3.20
    ey = np.cumsum(dT * s + direction * np.abs(T) * c)
    travel = 0.5 * sum(m.travel_bound_m)       # the non-growing travel error, summed by parts
    ex += travel * (np.abs(np.cos(theta)) + np.cumsum(np.abs(np.diff(np.cos(theta), prepend=np.cos(theta[:1])))))
    ey += travel * (np.abs(np.sin(theta)) + np.cumsum(np.abs(np.diff(np.sin(theta), prepend=np.sin(theta[:1])))))
    xi_r = np.hypot(ex, ey)     # 3.21 without its Δθ row (rad): the heading enters the point by l Δθ
    return xi_r + np.abs(offset_m * theta_unc + m.dh.at(h_m))                                # 3.24


def true_line_points(track, x, y, theta, offset_m: float, half_width_m: float) -> np.ndarray:
    """Where the bar's axis crosses the true line (the crossing nearest the bar centre, on the
    polyline the sensors see); where none lies within ``half_width_m`` of the centre (past a right
    angle's apex), the line point nearest to the bar (over 41 points along it). (M, 2), world frame."""
    x, y, theta = (np.asarray(a, float) for a in (x, y, theta))
    P = np.vstack([track.xy, track.xy[:1]]) if track.closed else np.asarray(track.xy)
    c, s = np.cos(theta), np.sin(theta)
    bx, by = x + offset_m * c, y + offset_m * s
    ob = np.empty(len(x))
    rows = max(1, CROSSING_CHUNK // len(P))        # samples × vertices per pass: bounded memory on long courses
    for a0 in range(0, len(x), rows):
        k = slice(a0, a0 + rows)
        dx, dy = P[None, :, 0] - bx[k, None], P[None, :, 1] - by[k, None]
        f = dx * c[k, None] + dy * s[k, None]      # along the heading: 0 on the bar's axis
        g = dy * c[k, None] - dx * s[k, None]      # along the bar (+ = left)
        f0, f1 = f[:, :-1], f[:, 1:]
        cross = (f0 <= 0.0) != (f1 <= 0.0)
        a = np.divide(f0, f0 - f1, out=np.zeros_like(f0), where=cross)
        o = np.where(cross, g[:, :-1] + a * (g[:, 1:] - g[:, :-1]), np.inf)
        ob[k] = o[np.arange(len(o)), np.argmin(np.abs(o), axis=1)]
    out = np.column_stack((bx - ob * s, by + ob * c))
    far = ~(np.abs(ob) <= half_width_m)
    if far.any():
        along = np.linspace(-half_width_m, half_width_m, 41)
        qx = bx[far, None] - along[None, :] * s[far, None]
        qy = by[far, None] + along[None, :] * c[far, None]
        lateral, s_near = track.project(np.column_stack((qx.ravel(), qy.ravel())))
        lateral, s_near = np.abs(lateral).reshape(qx.shape), s_near.reshape(qx.shape)
        px, py, _ = track.pose_at(s_near[np.arange(len(qx)), np.argmin(lateral, axis=1)])
        out[far] = np.column_stack((px, py))
    return out


@dataclass
class MappingBound:
    """Per map sample: line arc length, time, the bound ξ_l and the actual error (m); ``judged``:
    the line point was measured at that sample."""

    s: np.ndarray
    t: np.ndarray
    bound_m: np.ndarray
    error_m: np.ndarray
    judged: np.ndarray
    dh: DhTable

    @property
    def coverage_pct(self) -> float | None:
        n = int(self.judged.sum())
        return None if n == 0 else 100.0 * float(np.sum(self.error_m[self.judged] <= self.bound_m[self.judged])) / n


def evaluate_bound(outcome, map_xy: np.ndarray | None, half_width_m: float, dtheta_scale: float = 1.0,
                   mags: Magnitudes | None = None) -> tuple[MappingBound | None, str]:
    """The bound and actual error of every sample of the run's map, or ``(None, why)``."""
    scenario, trace, track = outcome.plan.loaded.scenario, outcome.trace, outcome.track
    dump = trace.maps.get("firmware")
    mapping = outcome.lap("mapping")
    if dump is None or mapping is None or map_xy is None or len(dump) < 2:
        return None, "no map"
    if scenario.firmware.at_offset(outcome.plan.offset_mm).gyro_heading:
        return None, "the bound is derived for encoder heading only (firmware.gyro_heading is on)"
    sel = trace.lap("mapping")
    t_lap = trace.truth["t_s"][sel]
    t_lap = t_lap - t_lap[0]
    i = np.minimum(np.searchsorted(t_lap, np.asarray(dump.t_s, float) - 0.5e-6), len(t_lap) - 1)
    truth = {k: trace.truth[k][sel][i] for k in ("x", "y", "theta")}
    offset_m = outcome.plan.offset_mm / 1e3
    true_xy = true_line_points(track, truth["x"], truth["y"], truth["theta"], offset_m, half_width_m)
    m = mags or magnitudes(scenario, outcome.plan.offset_mm, track.min_radius_m())
    th = np.asarray(dump.robot_theta, float)
    h = (np.cos(th) * (np.asarray(dump.line_y) - np.asarray(dump.robot_y))
         - np.sin(th) * (np.asarray(dump.line_x) - np.asarray(dump.robot_x)))      # 3.9 solved for h
    bound = line_bound(m, th, dump.robot_s, dump.t_s, h, scenario.run.control_rate_hz, offset_m, dtheta_scale)
    error = np.hypot(*(np.asarray(map_xy) - true_xy).T)
    return MappingBound(np.asarray(dump.line_s, float), np.asarray(dump.t_s, float), bound, error,
                        np.asarray(dump.line_found, bool), m.dh), ""
