"""The reference firmware, readable: one equation, one function or class.

``ReferenceFirmware`` is the readable form and the executable specification: the
thesis's control loop written as calls into ``line_position``, ``wheel_speed``,
``odometry``, ``mapping`` and ``controllers`` (each equation where its docstring
says). ``firmware_fused.FusedFirmware`` is the fast path the rig runs (about twice
the speed): the same calls fused into one loop; ``tests/test_firmware_fused.py``
holds it to bit-identical commands, telemetry and maps against this class. Change
the behaviour here first. (The same rule as ``device_models``: ``X.py`` readable,
``X_fused.py`` fast.)

One step, in the thesis's order (3.2): line position (2.1–2.4) → wheel speeds
(2.14) → odometry (3.6–3.8) → line point (3.9) → curvature form and storage
(3.2–3.7, mapping lap) or self-localisation on the profile (fast lap) → line PID
(2.16/2.20) → wheel-speed targets → wheel PI (2.15) → voltages clamped to the
measured V_bat keeping the turn first → duty = V / V_bat · 10000.
"""

from __future__ import annotations

import math
from importlib import metadata

import numpy as np

from device_models.frames import ActuatorFrame, SensorFrame
from firmware_ref.config import FirmwareConfig
from firmware_ref.controllers import LinePID, WheelPair, scheduled_kp
from firmware_ref.interface import MODES, Firmware, MapDump, Telemetry
from firmware_ref.line_position import LineSensor
from firmware_ref.localisation import ProfileCursor
from firmware_ref.mapping import LineCurvature, MapStore, map_capacity, path_curvature
from firmware_ref.odometry import Odometry, line_point
from firmware_ref.profile import Profile, plan_profile
from firmware_ref.wheel_speed import WheelSpeed

try:
    PACKAGE_VERSION = metadata.version("lf-hil")
except metadata.PackageNotFoundError:  # running from a source tree that is not installed
    PACKAGE_VERSION = "0+unknown"

U32 = 0xFFFFFFFF


def map_dump(m: MapStore, prof: Profile | None, offset_m: float) -> MapDump:
    """The stored samples (and the fast-lap profile, once planned) as numpy columns."""
    n = m.n

    def f(column) -> np.ndarray:
        return np.array(column[:n], dtype=float)

    return MapDump(
        t_s=np.array(m.t_us[:n], dtype=float) * 1e-6,
        line_x=f(m.lx), line_y=f(m.ly), line_s=f(m.ls), line_k=f(m.lk),
        line_found=np.array(m.found[:n], dtype=bool),
        robot_x=f(m.rx), robot_y=f(m.ry), robot_theta=f(m.rth), robot_s=f(m.rs), robot_k=f(m.rk),
        profile_s=prof.s.copy() if prof else np.zeros(0),
        profile_k=prof.k.copy() if prof else np.zeros(0),
        profile_v=prof.v.copy() if prof else np.zeros(0),
        v_corner_mps=prof.v_corner if prof else float("nan"),
        offset_m=offset_m, truncated=m.full,
    )


def plan_from_map(m: MapStore, c: FirmwareConfig) -> Profile | None:
    """Fast lap: the velocity profile (4.1, 4.2) along the robot path of the map; None without a map."""
    if m.n < 2:
        return None
    s = np.array(m.rs[:m.n], dtype=float)
    k = np.array(m.rk[:m.n], dtype=float)
    return plan_profile(s, k, window_m=c.curvature_window_m, a_d=c.corner_accel_mps2,
                        a_w=c.max_accel_mps2, v_top=c.top_speed_mps, v_end=c.mapping_speed_mps, mode=c.profile,
                        omega_max=c.turn_rate_fraction * c.line_u_limit_mps / c.wheel_base_m,
                        look_ahead_m=stopping_distance(c))


def stopping_distance(c: FirmwareConfig) -> float:
    """How far the mapping lap ran on after it saw a corner before it turned: v_map² / (2 a_w,max)."""
    return c.mapping_speed_mps ** 2 / (2.0 * c.max_accel_mps2)


def run_out(s_end: float, c: FirmwareConfig) -> tuple[float, float]:
    """The map's end and where the fast lap stops: past the end by the run-out (firmware.md)."""
    return s_end, s_end + max(c.end_runout_fraction * s_end, c.end_runout_min_m)


class ReferenceBase(Firmware):
    """Both forms of the reference firmware: construction and identity (version +
    config hash). Modes: ``idle`` (motors coast), ``calibrate`` (at rest over the
    background: λ of 2.3 and the gyro bias; motors braked), ``mapping`` (drive at the mapping
    speed, build the map), ``fast`` (plan the profile from the last map, drive it,
    stop past the map's end). Every mode starts from rest at its first step."""

    version = PACKAGE_VERSION
    config: FirmwareConfig

    def __init__(self, config: FirmwareConfig | None = None) -> None:
        self.reset(config or FirmwareConfig())

    @property
    def build_id(self) -> str:  # type: ignore[override]  # the contract's attribute, computed from the config
        return f"{self.version}+{self.config.digest()}"


class ReferenceFirmware(ReferenceBase):
    """The reference firmware as calls into one module per equation (the executable specification).

    Its ``name`` stays ``firmware_ref.composed`` (the identity stores and reports know it by)."""

    name = "firmware_ref.composed"

    # ------------------------------------------------------------------ contract
    def reset(self, config: FirmwareConfig) -> None:
        self.config = c = config
        dt = c.dt_s
        self._dt = dt
        self._line = LineSensor(c.sensor_count, c.sensor_pitch_m, c.line_color, c.adc_max,
                                c.line_threshold, c.max_line_sensors, c.line_vertex_at)
        self._wl = WheelSpeed(c.speed_window, dt, c.metres_per_count)
        self._wr = WheelSpeed(c.speed_window, dt, c.metres_per_count)
        self._mpc = c.metres_per_count
        self._odo = Odometry(c.wheel_base_m, midpoint=c.odometry == "midpoint")
        kp = scheduled_kp(c.line_kp, c.tuned_offset_m, c.offset_m, c.offset_scheduling)
        self._pid = LinePID(kp, c.line_ki, c.line_kd, dt, c.line_i_limit_mps, c.line_u_limit_mps,
                            c.line_d_filter_s)
        self._wheels = WheelPair(c.wheel_kp, c.wheel_ki, dt)
        self._map = MapStore(map_capacity(c.map_budget_bytes))
        self._curv = LineCurvature()
        self._profile: Profile | None = None
        self._prof_s: list[float] = []
        self._prof_v: list[float] = []
        self._prof_k: list[float] = []
        self._prof_th: list[float] = []
        self._s_end = self._s_stop = 0.0
        self._vbat_scale = c.adc_ref_v / c.vbat_adc_max * c.vbat_divider
        self._vbat_min, self._vbat_nominal = c.vbat_min_v, c.vbat_nominal_v
        self._offset, self._v_map, self._duty_max = c.offset_m, c.mapping_speed_mps, c.duty_max
        self._ff_base = c.wheel_base_m if c.curvature_feedforward else 0.0   # u_ff = v·K̄·L
        self._lost_stop, self._gyro_on = c.lost_stop_s, c.gyro_heading
        self._gyro_rad_per_digit_step = c.gyro_dps_per_digit * math.pi / 180.0 * dt
        self._gyro_bias = 0.0
        self._gyro_sum, self._gyro_n = 0, 0
        self._dv_max = c.max_accel_mps2 * dt
        self._cmd = ActuatorFrame()
        self.telemetry = Telemetry()
        self._mode = "idle"
        self._begin()

    def set_mode(self, mode: str) -> None:
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; expected one of {', '.join(MODES)}")
        self._mode = mode
        self._begin()
        if mode == "calibrate":
            self._line.start_calibration()
            self._gyro_sum, self._gyro_n = 0, 0
        elif mode == "mapping":
            self._map.clear()
            self._profile, self._prof_s, self._prof_v, self._prof_k, self._prof_th = None, [], [], [], []
        elif mode == "fast":
            self._plan()

    def export_map(self) -> MapDump:
        return map_dump(self._map, self._profile, self.config.offset_m)

    # ------------------------------------------------------------------ mode changes
    def _begin(self) -> None:
        """Controllers, odometry and the lap state start over; encoders rebase at the next step."""
        self._started = False
        self._odo.reset()
        self._pid.reset()
        self._wheels.reset()
        self._v_base = 0.0
        self._lost_s = 0.0
        self._stop = ""
        self._seg_T = self._seg_R = 0.0
        self._last_s = 0.0
        self._spacing = self.config.map_spacing_m
        self._xl = self._yl = 0.0
        c = self.config
        self._cursor = ProfileCursor(self._prof_s, self._prof_k, self._prof_th, c.resync_gain,
                                     c.resync_min_curvature, c.resync_max_step_m)
        self._k_here = 0.0
        self._t0_us = 0

    def _plan(self) -> None:
        """Fast lap: the velocity profile from the robot path of the last mapping lap (4.1, 4.2)."""
        self._profile = p = plan_from_map(self._map, self.config)
        if p is None:
            self._prof_s, self._prof_v, self._prof_k, self._prof_th = [], [], [], []
            self._stop = "no_map"
            return
        self._prof_s, self._prof_v, self._prof_k = p.s.tolist(), p.v.tolist(), p.k.tolist()
        self._prof_th = self._map.rth[:len(self._prof_s)].tolist()
        self._s_end, self._s_stop = run_out(self._prof_s[-1], self.config)
        c = self.config
        self._cursor = ProfileCursor(self._prof_s, self._prof_k, self._prof_th, c.resync_gain,
                                     c.resync_min_curvature, c.resync_max_step_m)

    # ------------------------------------------------------------------ the control tick
    def step(self, frame: SensorFrame) -> ActuatorFrame:
        tel, cmd, mode, line = self.telemetry, self._cmd, self._mode, self._line
        h = line.update(frame.adc)                                   # 2.1–2.4
        found = line.found
        measured = found and not line.crossing                       # a normal reading: h is measured
        wl, wr = self._wl, self._wr
        if not self._started:
            wl.rebase(frame.enc_left)
            wr.rebase(frame.enc_right)
            self._t0_us = frame.t_us
        dl = wl.push(frame.enc_left)                                 # 2.14
        dr = wr.push(frame.enc_right)
        v_l, v_r = wl.v, wr.v
        vbat = frame.vbat_adc * self._vbat_scale
        if vbat < self._vbat_min:
            vbat = self._vbat_nominal
        odo = self._odo

        driving = mode == "mapping" or mode == "fast"
        if driving:
            mpc = self._mpc
            odo.update(dl * mpc, dr * mpc,                           # 3.6–3.8
                       (frame.gyro[2] - self._gyro_bias) * self._gyro_rad_per_digit_step if self._gyro_on else None)
            if measured:
                self._xl, self._yl = line_point(odo.x, odo.y, odo.cos_t, odo.sin_t, self._offset, h)   # 3.9
            if mode == "mapping":
                self._seg_T += odo.T
                self._seg_R += odo.R
                if not self._started or odo.s - self._last_s >= self._spacing:
                    self._store(frame.t_us, measured)
                v_goal = self._v_map
            else:
                v_goal = self._fast_speed(odo.s, odo.theta) if self._prof_s else 0.0
            if found:
                self._lost_s = 0.0
            else:
                self._lost_s += self._dt
                if self._lost_s > self._lost_stop and not self._stop:
                    self._stop = "line_lost"
        elif mode == "calibrate":
            line.calibrate(frame.adc)
            self._gyro_sum += frame.gyro[2]
            self._gyro_n += 1
            self._gyro_bias = self._gyro_sum / self._gyro_n
        self._started = True

        if driving and not self._stop:
            if line.turn:
                v_goal = 0.0                                         # right angle / line lost: brake, pivot
            v_base = self._v_base
            dv, dv_max = v_goal - v_base, self._dv_max               # base speed ramp, 4.2
            v_base += dv_max if dv > dv_max else (-dv_max if dv < -dv_max else dv)
            self._v_base = v_base
            u = self._pid.step(h, measured, v_base * self._k_here * self._ff_base)   # 2.16 / 2.20 (+ feed-forward)
            vt_l, vt_r = v_base - 0.5 * u, v_base + 0.5 * u
            volt_l, volt_r = self._wheels.volts(vt_l - v_l, vt_r - v_r, vbat)   # 2.15
            k = self._duty_max / vbat
            cmd.duty_left, cmd.duty_right, cmd.brake = round(volt_l * k), round(volt_r * k), False
            if v_base == 0.0 and mode == "fast" and odo.s + self._cursor.shift >= self._s_stop:
                self._stop = "map_end"
        else:
            u = vt_l = vt_r = 0.0
            if self._stop:
                self._v_base = 0.0
            cmd.duty_left = cmd.duty_right = 0
            cmd.brake = mode != "idle"

        tel.mode, tel.stop_reason = mode, self._stop
        tel.t_s = ((frame.t_us - self._t0_us) & U32) * 1e-6
        tel.h_m, tel.line_found, tel.crossing = h, found, line.crossing
        tel.x_m, tel.y_m, tel.theta_rad, tel.s_m = odo.x, odo.y, odo.theta, odo.s
        tel.line_x_m, tel.line_y_m = self._xl, self._yl
        tel.v_base_mps, tel.u_line_mps = self._v_base, u
        tel.v_target_left_mps, tel.v_target_right_mps = vt_l, vt_r
        tel.v_est_left_mps, tel.v_est_right_mps = v_l, v_r
        tel.vbat_v = vbat
        return cmd

    # ------------------------------------------------------------------ laps
    def _store(self, t_us: int, measured: bool) -> None:
        """Mapping lap: one map sample — at the start, then after every spacing of travel or turn."""
        odo = self._odo
        if self._started:
            k_r = path_curvature(self._seg_T, self._seg_R)                   # 3.7
            k_l = self._curv.add(self._xl, self._yl)                         # 3.2–3.5
        else:
            self._curv.reset(self._xl, self._yl, odo.theta)
            k_r = k_l = 0.0
        store = self._map
        if store.n == store.capacity:                                         # full: thin, double the spacing
            store.thin()
            self._spacing *= 2.0
        store.append((t_us - self._t0_us) & U32, odo.x, odo.y, odo.theta, odo.s, k_r,
                     self._xl, self._yl, self._curv.s, k_l, measured)
        self._seg_T = self._seg_R = 0.0
        self._last_s = odo.s

    def _fast_speed(self, s_r: float, theta: float) -> float:
        """Fast lap: the profile speed where the robot is on the map (``localisation``), and
        its smoothed curvature for the feed-forward; past the map's end the mapping speed for
        the run-out, then 0."""
        s = self._cursor.locate(s_r, theta)
        if s < self._s_end:
            i = self._cursor.i
            self._k_here = self._prof_k[i]
            return self._prof_v[i]
        self._k_here = 0.0
        return self.config.mapping_speed_mps if s < self._s_stop else 0.0
