"""The C port of the reference controller (board/controller/, float32) against the Python
reference (firmware_ref/, float64): the host shared library through ctypes, part by part
on the same inputs, then in closed loop on the emulated robot.

Tolerances: float32 has a 2⁻²⁴ ≈ 6e-8 relative rounding step. A part that is a few
operations deep agrees to ~1e-6 relative; accumulating parts (odometry over thousands of
steps) to what their magnitude × steps × 6e-8 allows. Closed loop, the float32 rounding
feeds back through the plant, so the runs separate like two seeds of the same noise would
not: the verdicts must be equal and the metrics within CLOSED_LOOP_TOL (docs/qemu.md).
"""

from __future__ import annotations

import ctypes as C
import dataclasses
import functools
import math
import random
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from device_models.frames import ActuatorFrame, SensorFrame
from firmware_ref.config import FirmwareConfig
from firmware_ref.controllers import PI, LinePID, WheelPair, scheduled_kp, steering_priority
from firmware_ref.firmware import ReferenceFirmware
from firmware_ref.interface import MODES, MapDump, Telemetry
from firmware_ref.line_position import LineSensor, parabola_vertex
from firmware_ref.mapping import LineCurvature, path_curvature
from firmware_ref.odometry import Odometry, line_point
from firmware_ref.profile import plan_profile
from firmware_ref.wheel_speed import WheelSpeed
from hil.evaluation import evaluate
from hil.runner import execute, expand_runs
from hil.scenario_loader import load_scenario
from hil.specs import judge
from hil.targets.base import FirmwareIdentity, Target

ROOT = Path(__file__).resolve().parent.parent
BOARD = ROOT / "board"
SHORT = ROOT / "tests" / "data" / "qemu" / "short.yaml"
MAX_SENSORS, MAX_WINDOW = 16, 64
STOPS = ("", "line_lost", "map_end", "no_map")
# Closed loop, C (float32) vs Python (float64): |Δ| ≤ abs + rel·|ref| per metric. The plant
# sees integer duties, so a rounding-level change flips a duty count now and then and the run
# takes another, equally valid path: the float64 reference itself, with two constants changed
# by 1e-7 (float32's rounding step), moves these metrics as much on the short course at
# l = 50…200 mm, seeds 1–3 (docs/qemu.md, "Tolerance"). The limits hold the largest change
# seen either way, with a margin.
CLOSED_LOOP_TOL = {
    "lap_time_s": (0.02, 0.0), "mapping_time_s": (0.02, 0.0),
    "mapping_error_mean_mm": (8.0, 0.0), "mapping_error_max_mm": (15.0, 0.0),
    "shape_error_mean_mm": (1.0, 0.0), "map_length_error_pct": (1.0, 0.0),
    "max_lateral_error_mm": (2.0, 0.0), "max_lateral_accel_mps2": (0.5, 0.0),
    "corner_speed_mps": (0.05, 0.0),
}


# ------------------------------------------------------------------ the ctypes binding
class CConfig(C.Structure):
    _fields_ = [
        ("control_rate_hz", C.c_float), ("sensor_count", C.c_uint16), ("sensor_pitch_m", C.c_float),
        ("offset_m", C.c_float), ("counts_per_rev", C.c_uint32), ("wheel_diameter_m", C.c_float),
        ("wheel_base_m", C.c_float), ("line_white", C.c_uint8), ("adc_max", C.c_uint16),
        ("line_threshold", C.c_float), ("max_line_sensors", C.c_uint16), ("line_vertex_centroid", C.c_uint8),
        ("lost_stop_s", C.c_float),
        ("vbat_adc_max", C.c_uint16), ("adc_ref_v", C.c_float), ("vbat_divider", C.c_float),
        ("vbat_nominal_v", C.c_float), ("vbat_min_v", C.c_float), ("duty_max", C.c_int16),
        ("gyro_dps_per_digit", C.c_float), ("line_kp", C.c_float), ("line_ki", C.c_float),
        ("line_kd", C.c_float), ("line_d_filter_s", C.c_float), ("line_i_limit_mps", C.c_float),
        ("line_u_limit_mps", C.c_float), ("tuned_offset_m", C.c_float), ("offset_scheduling", C.c_uint8),
        ("wheel_kp", C.c_float), ("wheel_ki", C.c_float), ("speed_window", C.c_uint16),
        ("odometry_midpoint", C.c_uint8), ("gyro_heading", C.c_uint8), ("mapping_speed_mps", C.c_float),
        ("map_spacing_m", C.c_float), ("map_budget_bytes", C.c_uint32),
        ("corner_accel_mps2", C.c_float), ("max_accel_mps2", C.c_float), ("top_speed_mps", C.c_float),
        ("curvature_window_m", C.c_float), ("profile_per_corner", C.c_uint8),
        ("end_runout_fraction", C.c_float), ("end_runout_min_m", C.c_float), ("turn_rate_fraction", C.c_float),
        ("curvature_feedforward", C.c_uint8), ("resync_gain", C.c_float), ("resync_min_curvature", C.c_float),
        ("resync_max_step_m", C.c_float),
    ]


class CSensorFrame(C.Structure):
    _fields_ = [("t_us", C.c_uint32), ("n_adc", C.c_uint16), ("adc", C.c_uint16 * MAX_SENSORS),
                ("enc_left", C.c_uint16), ("enc_right", C.c_uint16), ("gyro", C.c_int16 * 3),
                ("accel", C.c_int16 * 3), ("mag", C.c_int16 * 3), ("vbat_adc", C.c_uint16)]


class CActuatorFrame(C.Structure):
    _fields_ = [("duty_left", C.c_int16), ("duty_right", C.c_int16), ("brake", C.c_uint8)]


TEL_FLOATS = ("t_s", "h_m", "x_m", "y_m", "theta_rad", "s_m", "line_x_m", "line_y_m", "v_base_mps",
              "u_line_mps", "v_target_left_mps", "v_target_right_mps", "v_est_left_mps", "v_est_right_mps",
              "vbat_v")


class CTelemetry(C.Structure):
    _fields_ = [("mode", C.c_uint8), ("stop_reason", C.c_uint8), ("line_found", C.c_uint8),
                ("crossing", C.c_uint8), ("f", C.c_float * len(TEL_FLOATS))]


class CMapRow(C.Structure):
    _fields_ = [("t_us", C.c_uint32)] + [(n, C.c_float) for n in (
        "robot_x", "robot_y", "robot_theta", "robot_s", "robot_k", "line_x", "line_y", "line_s", "line_k")] + [
        ("line_found", C.c_uint8), ("profile_k", C.c_float), ("profile_v", C.c_float)]


class CMapInfo(C.Structure):
    _fields_ = [("rows", C.c_uint32), ("truncated", C.c_uint8), ("has_profile", C.c_uint8),
                ("v_corner_mps", C.c_float), ("offset_m", C.c_float)]


class CLine(C.Structure):
    F = C.c_float * MAX_SENSORS
    _fields_ = [("n", C.c_uint16), ("max_line", C.c_uint16), ("invert", C.c_uint8), ("pitch", C.c_float),
                ("u_max", C.c_float), ("threshold", C.c_float), ("h_edge", C.c_float), ("lam", F), ("C", F),
                ("G", F), ("p", F), ("h", C.c_float), ("h_line", C.c_float), ("found", C.c_uint8),
                ("crossing", C.c_uint8), ("turn", C.c_int8), ("centroid", C.c_uint8),
                ("cal_sum", C.c_int64 * MAX_SENSORS),
                ("cal_n", C.c_uint32)]


class CWheelSpeed(C.Structure):
    _fields_ = [("m", C.c_uint16), ("head", C.c_uint16), ("buf", C.c_int32 * MAX_WINDOW), ("count", C.c_int32),
                ("s0", C.c_int64), ("s1", C.c_int64), ("prev_raw", C.c_uint16), ("scale", C.c_float),
                ("v", C.c_float)]


class CPI(C.Structure):
    _fields_ = [(n, C.c_float) for n in ("kp", "ki_half_dt", "integ", "cand", "e_prev")]


class CLinePID(C.Structure):
    _fields_ = [(n, C.c_float) for n in ("kp", "ki_half_dt", "kd_rate", "d_alpha", "i_limit", "u_limit",
                                         "integ", "d", "e_prev")] + [("have_prev", C.c_uint8)]


class COdometry(C.Structure):
    _fields_ = [(n, C.c_float) for n in ("x", "y", "theta", "s", "T", "R", "cos_t", "sin_t",
                                         "metres_per_count", "wheel_base", "x_comp", "y_comp")] + [
        ("counts_left", C.c_int32), ("counts_right", C.c_int32), ("midpoint", C.c_uint8)]


class CCurvature(C.Structure):
    _fields_ = [(n, C.c_float) for n in ("x", "y", "alpha", "s", "k", "s_comp")]


def c_config(c: FirmwareConfig) -> CConfig:
    """The C config of a ``FirmwareConfig`` (the choices as flags)."""
    out = CConfig()
    for name, _ in CConfig._fields_:
        if hasattr(c, name):
            setattr(out, name, getattr(c, name))
    out.line_white = c.line_color == "white"
    out.odometry_midpoint = c.odometry == "midpoint"
    out.profile_per_corner = c.profile == "per_corner"
    out.line_vertex_centroid = c.line_vertex_at == "centroid"
    return out


def build_host(out: Path) -> Path:
    """``make -C board host`` into ``out``; the shared library."""
    if shutil.which("gcc") is None or shutil.which("make") is None:
        pytest.skip("gcc/make not installed: the host build of board/ needs them")
    subprocess.run(["make", "-s", "-C", str(BOARD), f"BUILD={out}", "host"], check=True, timeout=120,
                   capture_output=True)
    return out / "host" / "liblf_controller.so"


@pytest.fixture(scope="module")
def lib(tmp_path_factory) -> C.CDLL:
    return load_library(build_host(tmp_path_factory.mktemp("board")))


def load_library(path: Path) -> C.CDLL:
    """The shared library with its signatures declared and the ctypes mirrors checked."""
    so = C.CDLL(str(path))
    f, p, u8, u16, i32 = C.c_float, C.c_void_p, C.c_uint8, C.c_uint16, C.c_int32
    sig = {
        "lf_controller_sizeof": (C.c_size_t, []),
        "lf_controller_init": (C.c_int, [p, C.POINTER(CConfig)]),
        "lf_controller_set_mode": (C.c_int, [p, C.c_int]),
        "lf_controller_step": (C.c_int, [p, C.POINTER(CSensorFrame), C.POINTER(CActuatorFrame)]),
        "lf_controller_telemetry": (C.POINTER(CTelemetry), [p]),
        "lf_controller_map_rows": (C.c_uint32, [p]),
        "lf_controller_map_info": (None, [p, C.POINTER(CMapInfo)]),
        "lf_controller_map_row": (C.c_int, [p, C.c_uint32, C.POINTER(CMapRow)]),
        "lf_controller_build_id": (C.c_char_p, []),
        "lf_map_capacity": (C.c_uint32, [C.c_uint32]),
        "lf_line_init": (None, [p, u16, f, u8, u16, f, u16]),
        "lf_line_start_calibration": (None, [p]),
        "lf_line_calibrate": (None, [p, C.POINTER(C.c_uint16)]),
        "lf_line_update": (f, [p, C.POINTER(C.c_uint16)]),
        "lf_parabola_vertex": (f, [f, f, f, C.c_int, C.c_int, f]),
        "lf_wheel_speed_init": (None, [p, u16, f, f]),
        "lf_wheel_speed_rebase": (None, [p, u16]),
        "lf_wheel_speed_push": (i32, [p, u16]),
        "lf_pi_init": (None, [p, f, f, f]),
        "lf_pi_output": (f, [p, f]),
        "lf_pi_commit": (None, [p, f, f]),
        "lf_wheel_pair_volts": (None, [p, p, f, f, f, C.POINTER(f), C.POINTER(f)]),
        "lf_steering_priority": (None, [f, f, f, C.POINTER(f), C.POINTER(f)]),
        "lf_scheduled_kp": (f, [f, f, f, u8]),
        "lf_line_pid_init": (None, [p, f, f, f, f, f, f, f]),
        "lf_line_pid_step": (f, [p, f, u8, f]),
        "lf_odometry_init": (None, [p, f, f, u8]),
        "lf_odometry_update": (None, [p, i32, i32, u8, f]),
        "lf_line_point": (None, [f, f, f, f, f, f, C.POINTER(f), C.POINTER(f)]),
        "lf_line_curvature_reset": (None, [p, f, f, f]),
        "lf_line_curvature_add": (f, [p, f, f]),
        "lf_path_curvature": (f, [f, f]),
        "lf_plan_profile": (f, [C.POINTER(f), C.POINTER(f), C.c_uint32, f, f, f, f, f, u8, f, f, C.POINTER(f),
                                C.POINTER(f)]),
    }
    for name, (res, args) in sig.items():
        fn = getattr(so, name)
        fn.restype, fn.argtypes = res, args
    for name, struct in (("line", CLine), ("wheel_speed", CWheelSpeed), ("pi", CPI), ("line_pid", CLinePID),
                         ("odometry", COdometry), ("line_curvature", CCurvature)):
        getattr(so, f"lf_sizeof_{name}").restype = C.c_size_t
        assert getattr(so, f"lf_sizeof_{name}")() == C.sizeof(struct), f"ctypes mirror of lf_{name}"
    return so


def new_controller(so: C.CDLL):
    """Storage for one controller instance (lf_controller_sizeof bytes, 8-byte aligned)."""
    return (C.c_uint64 * ((so.lf_controller_sizeof() + 7) // 8))()


class CControllerTarget(Target):
    """The C controller in-process (ctypes) as a runner target: closed loop without QEMU."""

    name = "c-host"

    def __init__(self, so: C.CDLL) -> None:
        self._so, self._in, self._out, self._cmd = so, CSensorFrame(), CActuatorFrame(), ActuatorFrame()
        self._ctl = new_controller(so)
        self._telemetry = Telemetry()
        self._tel = so.lf_controller_telemetry(self._ctl).contents

    @property
    def telemetry(self) -> Telemetry:
        return self._telemetry

    def open(self, config) -> FirmwareIdentity:
        assert self._so.lf_controller_init(self._ctl, C.byref(c_config(config))) == 0
        return FirmwareIdentity("lf_controller_c", "0.1.0", self._so.lf_controller_build_id().decode())

    def set_mode(self, mode: str) -> None:
        assert self._so.lf_controller_set_mode(self._ctl, MODES.index(mode)) == 0

    def step(self, frame: SensorFrame) -> ActuatorFrame:
        fin, out, cmd, tel, t = self._in, self._out, self._cmd, self._tel, self._telemetry
        fin.t_us, fin.n_adc, fin.enc_left, fin.enc_right, fin.vbat_adc = (
            frame.t_us, len(frame.adc), frame.enc_left, frame.enc_right, frame.vbat_adc)
        fin.adc[:len(frame.adc)] = frame.adc
        fin.gyro[:], fin.accel[:], fin.mag[:] = frame.gyro, frame.accel, frame.mag
        status = self._so.lf_controller_step(self._ctl, C.byref(fin), C.byref(out))
        if status:
            raise RuntimeError(f"lf_controller_step: status {status}")
        cmd.duty_left, cmd.duty_right, cmd.brake = out.duty_left, out.duty_right, bool(out.brake)
        t.mode, t.stop_reason = MODES[tel.mode], STOPS[tel.stop_reason]
        t.line_found, t.crossing = bool(tel.line_found), bool(tel.crossing)
        for name, value in zip(TEL_FLOATS, tel.f):
            setattr(t, name, value)
        return cmd

    def export_map(self) -> MapDump:
        return c_map(self._so, self._ctl)


def c_map(so: C.CDLL, ctl) -> MapDump:
    info, row = CMapInfo(), CMapRow()
    so.lf_controller_map_info(ctl, C.byref(info))
    rows = []
    for i in range(info.rows):
        so.lf_controller_map_row(ctl, i, C.byref(row))
        rows.append([getattr(row, n) for n, _ in CMapRow._fields_])
    cols = {n: np.array([r[j] for r in rows], dtype=float) for j, (n, _) in enumerate(CMapRow._fields_)}
    prof = bool(info.has_profile)
    return MapDump(  # t_s as the board sends it (lf_app.c): float32 t_us · 1e-6
        t_s=(cols["t_us"].astype(np.float32) * np.float32(1e-6)).astype(float),
        line_found=cols["line_found"].astype(bool),
        **{n: cols[n] for n in ("line_x", "line_y", "line_s", "line_k", "robot_x", "robot_y", "robot_theta",
                                "robot_s", "robot_k")},
        profile_s=cols["robot_s"] if prof else np.zeros(0), profile_k=cols["profile_k"] if prof else np.zeros(0),
        profile_v=cols["profile_v"] if prof else np.zeros(0),
        v_corner_mps=info.v_corner_mps if prof else math.nan, offset_m=info.offset_m, truncated=bool(info.truncated))


def f32(x: float) -> float:
    return float(np.float32(x))


def close(a: float, b: float, rel: float = 2e-6, abs_: float = 1e-9) -> bool:
    return abs(a - b) <= abs_ + rel * abs(b)


# ------------------------------------------------------------------ the parts
def adc_reading(rng: random.Random, n: int, centre: float | None, width: float = 1.6, second: float | None = None):
    """Counts of a black line under the bar at ``centre`` (sensor units), background elsewhere."""
    out = []
    for i in range(n):
        u = 600 + rng.gauss(0, 8)
        for c in (centre, second):
            if c is not None:
                u += 3000 * math.exp(-((i - c) / (0.5 * width)) ** 2)
        out.append(max(0, min(4095, int(u))))
    return out


@pytest.mark.parametrize("vertex_at", ["darkest", "centroid"])
@pytest.mark.parametrize("color", ["black", "white"])
def test_line_position_matches_reference(lib, color, vertex_at):
    """2.1–2.4 with calibration, line lost (centre and edge), crossings, right angles, two lines;
    the vertex fitted around the darkest sensor or the centroid's."""
    rng, n, pitch = random.Random(4), 10, 0.012
    ref = LineSensor(n, pitch, color, 4095, 0.5, 4, vertex_at)
    c = CLine()
    lib.lf_line_init(C.byref(c), n, pitch, color == "white", 4095, 0.5, 4)
    c.centroid = vertex_at == "centroid"
    buf = (C.c_uint16 * n)()

    def flip(adc):
        return adc if color == "black" else [4095 - u for u in adc]

    ref.start_calibration()
    lib.lf_line_start_calibration(C.byref(c))
    for _ in range(50):
        adc = flip(adc_reading(rng, n, None))
        buf[:] = adc
        ref.calibrate(adc)
        lib.lf_line_calibrate(C.byref(c), buf)
    assert all(close(a, b) for a, b in zip(c.lam[:n], ref.lam))
    centres = ([None] * 3 + [4.5 + 4 * math.sin(k / 9) for k in range(120)] + [None] * 5 + [8.9, 9.3]
               + [None] * 4 + [-0.4, 0.2, 2.0])
    wide = [list(range(10)), list(range(5, 10)), list(range(0, 6))]     # crossing, right angle left / right
    checked = 0
    for step in range(len(centres) + 3 * len(wide) + 40):
        if step < len(centres):
            adc = adc_reading(rng, n, centres[step])
        elif step < len(centres) + 3 * len(wide):
            on = wide[(step - len(centres)) // 3]
            adc = [3600 if i in on else 600 for i in range(n)]
        else:
            k = step - len(centres) - 3 * len(wide)
            adc = adc_reading(rng, n, 3.0 + 0.05 * k, second=8.0)      # two lines
        adc = flip(adc)
        buf[:] = adc
        h_ref = ref.update(adc)
        h_c = lib.lf_line_update(C.byref(c), buf)
        assert (c.found, c.crossing, c.turn) == (ref.found, ref.crossing, ref.turn), f"step {step}"
        assert abs(h_c - h_ref) <= 2e-6, f"step {step}: h {h_c} vs {h_ref}"
        assert all(abs(a - b) <= 2e-6 for a, b in zip(c.p[:n], ref.p))
        checked += 1
    assert checked > 150


def test_parabola_vertex_matches_reference(lib):
    rng = random.Random(1)
    for _ in range(500):
        p = sorted(rng.uniform(0, 1.2) for _ in range(3))
        p = [p[1], p[0], p[2]] if rng.random() < 0.5 else [p[2], p[0], p[1]]     # the minimum in the middle
        k = rng.randrange(10)
        assert abs(lib.lf_parabola_vertex(*p, k, 10, 0.012) - parabola_vertex(*p, k, 10, 0.012)) <= 1e-6


def test_wheel_speed_matches_reference(lib):
    """2.14 on 16-bit counts that wrap, at speeds from rest to 4 m/s, for two windows."""
    mpc = math.pi * 0.06 / 40960
    for m in (16, 5):
        ref, c = WheelSpeed(m, 1e-3, mpc), CWheelSpeed()
        lib.lf_wheel_speed_init(C.byref(c), m, 1e-3, mpc)
        raw, rng = 65000, random.Random(m)
        ref.rebase(raw)
        lib.lf_wheel_speed_rebase(C.byref(c), raw)
        for k in range(20000):
            v = 4.0 * math.sin(k / 3000) ** 2 - 0.3
            raw = (raw + round(v * 1e-3 / mpc + rng.gauss(0, 2))) & 0xFFFF
            assert lib.lf_wheel_speed_push(C.byref(c), raw) == ref.push(raw)
            assert abs(c.v - ref.v) <= 2e-6 * max(1.0, abs(ref.v)), f"m={m} step {k}"


def test_wheel_pi_matches_reference(lib):
    """2.15: IND form, trapezoid, conditional integration while the output is cut and after."""
    ref, c = PI(90.0, 900.0, 1e-3), CPI()
    lib.lf_pi_init(C.byref(c), 90.0, 900.0, 1e-3)
    rng = random.Random(2)
    for k in range(5000):
        e = f32(0.3 * math.sin(k / 200) + rng.gauss(0, 0.01))
        y_ref, y_c = ref.output(e), lib.lf_pi_output(C.byref(c), e)
        assert abs(y_c - y_ref) <= 1e-5 * max(1.0, abs(y_ref)), f"step {k}"
        cut = max(-7.4, min(7.4, y_ref))      # the applied voltage: y itself unless it is cut
        ref.commit(y_ref, cut if cut != y_ref else y_ref)
        lib.lf_pi_commit(C.byref(c), y_c, f32(cut) if cut != y_ref else y_c)
    assert abs(c.integ - ref.integ) <= 1e-5 * max(1.0, abs(ref.integ))


def test_steering_priority_matches_reference(lib):
    vl, vr = C.c_float(), C.c_float()
    for args in ((9.0, -3.0, 7.4), (1.0, 2.0, 7.4), (-20.0, 20.0, 7.4), (8.0, 8.0, 7.4), (-9.0, -7.0, 7.4)):
        lib.lf_steering_priority(*args, C.byref(vl), C.byref(vr))
        assert np.allclose((vl.value, vr.value), steering_priority(*args), atol=2e-6)
    left, right = CPI(), CPI()
    for pi in (left, right):
        lib.lf_pi_init(C.byref(pi), 90.0, 900.0, 1e-3)
    lib.lf_wheel_pair_volts(C.byref(left), C.byref(right), 0.2, -0.1, 7.4, C.byref(vl), C.byref(vr))
    assert np.allclose((vl.value, vr.value), WheelPair(90.0, 900.0, 1e-3).volts(0.2, -0.1, 7.4), atol=2e-5)


@pytest.mark.parametrize("ki", [0.0, 5.0])
def test_line_pid_matches_reference(lib, ki):
    """2.16 with the scheduled k_p of 2.20, filtered D, clamped I and output, measured gaps."""
    kp = scheduled_kp(7.5, 0.2, 0.05, True)
    assert close(lib.lf_scheduled_kp(7.5, 0.2, 0.05, 1), kp) and lib.lf_scheduled_kp(7.5, 0.2, 0.05, 0) == 7.5
    ref, c = LinePID(kp, ki, 0.1, 1e-3, 0.3, 1.0, 0.01), CLinePID()
    lib.lf_line_pid_init(C.byref(c), kp, ki, 0.1, 1e-3, 0.3, 1.0, 0.01)
    rng = random.Random(3)
    for k in range(8000):
        e = f32(0.05 * math.sin(k / 300) + rng.gauss(0, 2e-4))
        measured = (k // 500) % 4 != 3
        ff = f32(0.1 * math.cos(k / 700))
        assert abs(lib.lf_line_pid_step(C.byref(c), e, measured, ff) - ref.step(e, measured, ff)) <= 1e-5, f"step {k}"


@pytest.mark.parametrize("midpoint,gyro", [(False, False), (True, False), (False, True)])
def test_odometry_matches_reference(lib, midpoint, gyro):
    """3.6–3.8 over 10 000 steps of a curving path (10 m), and the line point of 3.9."""
    mpc = math.pi * 0.06 / 40960
    ref, c = Odometry(0.15, midpoint), COdometry()
    lib.lf_odometry_init(C.byref(c), 0.15, mpc, midpoint)
    rng = random.Random(5)
    for k in range(10000):
        dl, dr = 100 + round(40 * math.sin(k / 500)) + rng.randrange(-2, 3), 100 - round(40 * math.sin(k / 700))
        dth = f32((dr - dl) * mpc / 0.15 * (1 + rng.gauss(0, 0.01)))
        ref.update(dl * mpc, dr * mpc, dth if gyro else None)
        lib.lf_odometry_update(C.byref(c), dl, dr, gyro, dth)
    assert abs(c.s - ref.s) <= 1e-6 * ref.s and abs(c.theta - ref.theta) <= 1e-5
    assert math.hypot(c.x - ref.x, c.y - ref.y) <= 5e-4, (c.x, ref.x, c.y, ref.y)   # float32 accumulation
    xl, yl = C.c_float(), C.c_float()
    lib.lf_line_point(1.0, 2.0, math.cos(0.3), math.sin(0.3), 0.125, 0.01, C.byref(xl), C.byref(yl))
    assert np.allclose((xl.value, yl.value), line_point(1.0, 2.0, math.cos(0.3), math.sin(0.3), 0.125, 0.01),
                       atol=1e-6)


def test_map_curvature_and_profile_match_reference(lib):
    """3.2–3.5 along a wavy line with held points, 3.7, and the fast-lap profile (4.1, 4.2)."""
    ref, c = LineCurvature(), CCurvature()
    ref.reset(0.0, 0.0, 0.1)
    lib.lf_line_curvature_reset(C.byref(c), 0.0, 0.0, 0.1)
    x = y = 0.0
    for k in range(2000):
        if k % 50 != 7:                      # every 50th point held (line lost)
            a = 3.0 * math.sin(k / 40)
            x, y = f32(x + 0.005 * math.cos(a)), f32(y + 0.005 * math.sin(a))
        assert abs(lib.lf_line_curvature_add(C.byref(c), x, y) - ref.add(x, y)) <= 2e-3 * max(1, abs(ref.k))
    assert abs(c.s - ref.s) <= 1e-5 * ref.s
    for T, R in ((0.005, 0.01), (0.005, 1.5), (-0.004, -0.001)):
        assert close(lib.lf_path_curvature(T, R), path_curvature(T, R), rel=1e-6)
    n = 1500
    s = np.cumsum(np.r_[0.0, np.full(n - 1, 0.005)])
    s[700] = s[699] - 1e-4                   # a step backwards (a pivot)
    k = np.where((s > 2) & (s < 3), 4.0, 0.0) + np.where((s > 5) & (s < 5.5), -8.0, 0.0)
    for per_corner, omega, ahead in ((False, math.inf, 0.0), (True, math.inf, 0.0), (False, 4.0, 0.0523),
                                     (True, 4.0, 0.0523)):       # (not a multiple of the spacing: no float ties)
        p = plan_profile(s, k, window_m=0.0523, a_d=5.0, a_w=2.5, v_top=2.5, v_end=0.5,
                         mode="per_corner" if per_corner else "global", omega_max=omega, look_ahead_m=ahead)
        sf, kf = (C.c_float * n)(*s), (C.c_float * n)(*k)
        ks, v = (C.c_float * n)(), (C.c_float * n)()
        vc = lib.lf_plan_profile(sf, kf, n, 0.0523, 5.0, 2.5, 2.5, 0.5, per_corner, omega, ahead, ks, v)
        assert close(vc, p.v_corner, rel=1e-5)
        assert np.allclose(np.array(ks[:]), p.k, atol=1e-4) and np.allclose(np.array(v[:]), p.v, atol=1e-4)


# ------------------------------------------------------------------ the whole controller
def test_controller_rejects_bad_config_and_frames(lib):
    ctl = new_controller(lib)
    cfg = c_config(FirmwareConfig())
    assert lib.lf_controller_init(ctl, C.byref(cfg)) == 0
    assert lib.lf_controller_set_mode(ctl, 7) == 2
    bad = c_config(FirmwareConfig())
    bad.sensor_count = 40
    assert lib.lf_controller_init(ctl, C.byref(bad)) == 1
    assert lib.lf_controller_init(ctl, C.byref(cfg)) == 0
    frame, out = CSensorFrame(), CActuatorFrame()
    frame.n_adc = 9                          # a frame the step cannot read: halted until init
    assert lib.lf_controller_step(ctl, C.byref(frame), C.byref(out)) == 3
    frame.n_adc = 10
    assert lib.lf_controller_step(ctl, C.byref(frame), C.byref(out)) == 4
    assert lib.lf_controller_init(ctl, C.byref(cfg)) == 0
    assert lib.lf_controller_step(ctl, C.byref(frame), C.byref(out)) == 0
    assert lib.lf_map_capacity(384 * 1024) == 8023 and lib.lf_map_capacity(49 * 100) == 99


def test_controller_instances_are_independent(lib):
    """Two instances in one process (no file-scope state): stepping one leaves the other as it was."""
    config, frames = recorded_frames()
    one, two = CControllerTarget(lib), CControllerTarget(lib)
    for target in (one, two):
        target.open(config)
        target.set_mode("calibrate")
    for frame in frames[:50]:
        one.step(frame)
    assert one._tel.f[0] > 0 and two._tel.f[0] == 0          # t_s in C, of each instance
    solo = CControllerTarget(lib)
    solo.open(config)
    solo.set_mode("calibrate")
    for frame in frames[:200]:
        a, b = solo.step(frame), two.step(frame)
        assert (a.duty_left, a.duty_right, a.brake) == (b.duty_left, b.duty_right, b.brake)
    assert solo.telemetry.h_m == two.telemetry.h_m


@functools.lru_cache(maxsize=4)
def recorded_frames(n_cal: int = 200):
    """Frames of a reference closed-loop run on the short course: calibration, then the mapping
    lap (cached: the callers only read them)."""
    from device_models.world_fused import FusedWorld
    from firmware_ref.firmware_fused import FusedFirmware
    from hil.model_params import world_params
    from hil.runner import robot_start_pose

    loaded = load_scenario(SHORT)
    sc, off = loaded.scenario, loaded.scenario.robot.offsets_mm[0]
    world = FusedWorld(world_params(sc), loaded.track, off / 1000.0, np.random.default_rng(1))
    config = FirmwareConfig.from_scenario(sc, off)
    fw = FusedFirmware(config)
    world.reset(*robot_start_pose(loaded.track, off / 1e3))
    world.surface_override = "background"
    fw.set_mode("calibrate")
    frames = []
    for _ in range(n_cal):
        frames.append(world.sense().copy())
        world.actuate(fw.step(frames[-1]))
    world.surface_override = None
    fw.set_mode("mapping")
    for _ in range(3000):
        frames.append(world.sense().copy())
        world.actuate(fw.step(frames[-1]))
    return config, tuple(frames)


def test_controller_step_matches_reference_on_replayed_frames(lib):
    """The whole step, open loop on recorded frames (calibration + 3 s of mapping lap): every
    telemetry value within float32 rounding, the discrete ones equal, and the map along the
    same line. Commands are compared in closed loop only: the reference's wheel PI keeps or
    drops an integrator step on an exact comparison of the voltage with its clamped value
    (``PI.commit``), which ``steering_priority`` changes by an ulp in ~17 % of unsaturated
    steps; float32 rounds those ulps differently, so open loop the integrators drift apart.

    The map spacing is 5.13 mm here: the default 5 mm is 2173.0 half-counts of the default
    encoder, so ``s − s_last ≥ 5 mm`` is a near-tie that float32 and float64 may decide a
    step apart, after which every later sample is taken a step apart too."""
    config, frames = recorded_frames()
    config = dataclasses.replace(config, map_spacing_m=0.00513)
    ref, c = ReferenceFirmware(config), CControllerTarget(lib)
    c.open(config)
    worst = dict.fromkeys(TEL_FLOATS, 0.0)
    for k, frame in enumerate(frames):
        if k in (0, 200):
            mode = "calibrate" if k == 0 else "mapping"
            ref.set_mode(mode)
            c.set_mode(mode)
        a, b = ref.step(frame), c.step(frame)
        if k <= 201:
            assert abs(a.duty_left - b.duty_left) <= 1 and abs(a.duty_right - b.duty_right) <= 1, f"step {k}"
        for name in Telemetry.__slots__:
            x, y = getattr(ref.telemetry, name), getattr(c.telemetry, name)
            if name in worst:
                worst[name] = max(worst[name], abs(x - y))
            else:
                assert x == y, f"step {k}: {name}"
    assert max(worst.values()) <= 2e-6, worst
    a, b = ref.export_map(), c.export_map()
    assert len(a) > 250 and len(a) == len(b) and np.array_equal(np.rint(a.t_s * 1e3), np.rint(b.t_s * 1e3))
    assert np.array_equal(a.line_found, b.line_found)
    for col in ("line_x", "line_y", "line_s", "robot_x", "robot_y", "robot_s", "robot_theta", "robot_k"):
        assert np.max(np.abs(getattr(a, col) - getattr(b, col))) <= 1e-6, col
    assert np.max(np.abs(a.line_k - b.line_k)) <= 0.05    # Δα / Δs over ~5 mm chords


def judged(outcome):
    evaluation = evaluate(outcome)
    verdicts, metrics = judge(outcome, evaluation)
    return {(v.name, v.measurement): v.passed for v in verdicts}, metrics


def metric_differences(ref_metrics: dict, c_metrics: dict) -> dict:
    """Per metric: (ref, C, |Δ|, within tolerance)."""
    out = {}
    for name, (abs_tol, rel_tol) in CLOSED_LOOP_TOL.items():
        a, b = ref_metrics.get(name), c_metrics.get(name)
        if a is None or b is None:
            out[name] = (a, b, None, a is None and b is None)
        else:
            out[name] = (a, b, abs(a - b), abs(a - b) <= abs_tol + rel_tol * abs(a))
    return out


@pytest.mark.parametrize("offset_mm", [50.0, 125.0, 200.0])
def test_closed_loop_matches_reference(lib, offset_mm):
    """The short course's mapping and fast laps in closed loop: verdicts equal, metrics within tolerance."""
    plan = expand_runs(load_scenario(SHORT), "ref", [offset_mm])[0]
    ref_v, ref_m = judged(execute(plan))
    c_out = execute(plan, target=CControllerTarget(lib))
    assert c_out.completed
    c_v, c_m = judged(c_out)
    assert c_v == ref_v
    diffs = metric_differences(ref_m, c_m)
    assert all(ok for *_, ok in diffs.values()), {k: v for k, v in diffs.items() if not v[-1]}


def test_board_knows_every_config_key(lib):
    """lf_config_keys.c (lf_app.c's and the SIL library's table) has every FirmwareConfig field, the
    CONFIG keys of docs/protocol.md."""
    lib.lf_config_key_count.restype, lib.lf_config_key_name.restype = C.c_size_t, C.c_char_p
    lib.lf_config_key_name.argtypes = [C.c_size_t]
    keys = [lib.lf_config_key_name(i).decode() for i in range(lib.lf_config_key_count())]
    assert len(keys) == len(set(keys)) and set(keys) == {f.name for f in dataclasses.fields(FirmwareConfig)}


def test_host_board_over_a_pty_equals_the_library(lib, tmp_path):
    """The board's main built for the host (lfproto + controller) on a socat pty, through
    ``--target serial``: the very metrics of the same C called in-process."""
    if shutil.which("socat") is None:
        pytest.skip("socat not installed (.ci/run installs it)")
    from support.ptys import process, pty_pair

    from hil.api import run_plan

    board = build_host(tmp_path).parent / "lf_board"
    plan = expand_runs(load_scenario(SHORT), "ref")[0]
    in_process = judged(execute(plan, target=CControllerTarget(lib)))
    with pty_pair() as (rig, port, _), process([str(board), port], ready="lf_board:"):
        report = run_plan(expand_runs(load_scenario(SHORT), f"serial:{rig}")[0])
    assert report.outcome.identity.name == "lf_controller_c" and report.outcome.completed
    verdicts = {(v.name, v.measurement): v.passed for v in report.verdicts}
    assert verdicts.pop(("target_link", "faults")) is True
    assert (verdicts, report.metrics) == in_process


def test_firmware_build_command(tmp_path):
    """``hil firmware build``: the outputs it names exist; bad arguments are one-line errors."""
    def hil(*args):
        return subprocess.run([sys.executable, "-m", "hil.cli", "firmware", "build", *args], capture_output=True,
                              text=True, timeout=300, cwd=ROOT)

    done = hil("--out", str(tmp_path), "--only", "host")
    assert done.returncode == 0, done.stderr
    built = [Path(line.split(" ", 1)[1]) for line in done.stdout.splitlines()]
    assert [p.name for p in built] == ["liblf_controller.so", "lf_board"] and all(p.is_file() for p in built)
    bad = hil("--silent-after", "-1")
    assert bad.returncode == 2 and bad.stderr.strip() == "hil: error: --silent-after: -1 is negative"
