"""``--target sil[:LIB.so][?isolate=process&…]``: a C firmware built for the host as a library of
the SIL ABI (``board/sil/lf_sil.h``, docs/sil.md), stepped in lockstep.

Without ``LIB.so`` the reference C controller is built (``hil firmware build --only sil``, an
incremental ``make``) and loaded, as ``--target qemu`` does with its ELF. The identity of the runs
is the library's (``lf_sil_identify``) with 12 hex digits of the file's SHA-256 added to the build id.

In-process (the default) is the fast path: one cffi call per step. ``isolate=process`` runs the
library in a child (``lf_sil_board``, the SIL ABI behind the wire protocol on a pipe), so a crash
or an endless loop in it fails the run with ``target_link`` instead of taking the rig down:
``timeout_ms`` (default 2000) is the longest one step may take; ``telemetry=off`` as on a wire.
"""

from __future__ import annotations

import math
import signal
import struct
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any
from urllib.parse import parse_qsl

import numpy as np

from device_models.frames import ActuatorFrame, SensorFrame
from firmware_ref.interface import MODES, MapDump, Telemetry
from hil.errors import HilError
from hil.link import messages as m
from hil.targets.base import FirmwareIdentity, Target, TargetError
from hil.targets.child import ChildTransport, start_child, stop_child
from hil.targets.link import LinkTarget, option_number, option_switch
from hil.targets.sil_abi import SilLibrary, file_digest

ISOLATIONS = ("none", "process")
PROCESS_OPTIONS = ("isolate", "timeout_ms", "telemetry")
DEFAULT_STEP_TIMEOUT_MS = 2000      # a step longer than this, in a child, is an endless loop
MAX_SENSORS = 16                    # LF_SIL_MAX_SENSORS
_ALL_TELEMETRY = (1 << len(m.TELEMETRY_FIELDS)) - 1
_TELEMETRY = struct.Struct(f"<I{len(m.TELEMETRY_FIELDS)}f")   # lf_sil_telemetry


def make_sil_target(options: str = "") -> Target:
    """The ``sil`` kind: in-process, or in a child with ``isolate=process``."""
    spec = f"sil:{options}"
    path, _, query = options.partition("?")
    values: dict[str, str] = {}
    for key, value in parse_qsl(query, keep_blank_values=True):
        if key not in PROCESS_OPTIONS or key in values:
            raise HilError(f"--target {spec}: option '{key}' " + ("given twice" if key in values else
                           f"unknown (known: {', '.join(PROCESS_OPTIONS)})"))
        values[key] = value
    isolate = values.get("isolate", "none")
    if isolate not in ISOLATIONS:
        raise HilError(f"--target {spec}: isolate={isolate!r} must be one of {', '.join(ISOLATIONS)}")
    if isolate == "none" and set(values) - {"isolate"}:
        extra = sorted(set(values) - {"isolate"})[0]
        raise HilError(f"--target {spec}: option '{extra}' needs isolate=process")
    library = Path(path) if path else None
    if isolate == "process":
        return SilProcessTarget(spec, library, values)
    return SilTarget(spec, library)


def _not_open(*_: Any) -> None:
    raise TargetError("--target sil: step before open")


def reference_build() -> dict[str, Path]:
    """The reference controller's SIL build (``board/build/sil/``: the library and ``lf_sil_board``),
    brought up to date."""
    from hil.commands.firmware import DEFAULT_OUT, build

    return {p.name: p for p in build(DEFAULT_OUT, "sil")}


class SilTarget(Target):
    """The library in the rig's process, through cffi."""

    name = "sil"

    def __init__(self, spec: str, library: Path | None) -> None:
        self.spec = spec
        self.abi = SilLibrary(library or reference_build()["liblf_controller_sil.so"], spec)
        ffi, lib = self.abi.ffi, self.abi.lib
        self._ffi, self._lib = ffi, lib
        self._inst = ffi.NULL
        self._in = ffi.new("lf_sil_sensor_frame *")
        self._out = ffi.new("lf_sil_actuator_frame *")
        self._tel = ffi.new("lf_sil_telemetry *")
        self._in_buf, self._tel_buf = ffi.buffer(self._in), ffi.buffer(self._tel)
        self._error = ffi.new("char[]", 200)
        self._sil_step, self._sil_read_telemetry = lib.lf_sil_step, lib.lf_sil_read_telemetry
        self._pack: Callable[..., None] = _not_open
        self._cmd = ActuatorFrame()
        self._telemetry = Telemetry()
        self._frames = 0

    def open(self, config) -> FirmwareIdentity:
        self._destroy()
        self._inst = self._lib.lf_sil_create()
        if self._inst == self._ffi.NULL:
            raise HilError(f"--target {self.spec}: lf_sil_create returned NULL")
        for key, value in m.config_values(config).items():
            if self._lib.lf_sil_config(self._inst, key.encode(), value, self._error, len(self._error)):
                raise HilError(f"--target {self.spec}: the library refused the config: {self._why(key)}")
        if self._lib.lf_sil_apply(self._inst, self._error, len(self._error)):
            raise HilError(f"--target {self.spec}: the library refused the config: {self._why('config')}")
        n = config.sensor_count
        if n > MAX_SENSORS:
            raise HilError(f"--target {self.spec}: the SIL ABI carries {MAX_SENSORS} sensors, the scenario has {n}")
        self._pack = struct.Struct(f"<I{n}H{2 * (MAX_SENSORS - n)}x2H3h3h3hH").pack_into
        self._telemetry, self._frames = Telemetry(), 0
        identity = self._ffi.new("lf_sil_identity *")
        self._lib.lf_sil_identify(self._inst, identity)
        self._capabilities = identity.capabilities
        return FirmwareIdentity(self.abi.text(identity.name, "name"), self.abi.text(identity.version, "version"),
                                f"{self.abi.text(identity.build_id, 'build id')}+so.{self.abi.digest}")

    def _why(self, fallback: str) -> str:
        return self._ffi.string(self._error).decode("utf-8", errors="replace") or f"{fallback}: refused"

    def set_mode(self, mode: str) -> None:
        self._telemetry.mode = mode
        if self._lib.lf_sil_set_mode(self._inst, MODES.index(mode)):
            raise TargetError(f"{self.spec}: lf_sil_set_mode refused mode {mode!r}")

    def step(self, frame: SensorFrame) -> ActuatorFrame:
        self._pack(self._in_buf, 0, frame.t_us, *frame.adc, frame.enc_left, frame.enc_right, *frame.gyro,
                   *frame.accel, *frame.mag, frame.vbat_adc)
        self._frames += 1
        status = self._sil_step(self._inst, self._in, self._out)
        if status:
            raise TargetError(f"{self.spec}: lf_sil_step returned {status} at frame {self._frames} "
                              f"(t = {frame.t_us * 1e-6:.3f} s)")
        out, cmd = self._out, self._cmd
        cmd.duty_left, cmd.duty_right, cmd.brake = out.duty_left, out.duty_right, out.brake != 0
        if self._sil_read_telemetry(self._inst, self._tel):
            self._take_telemetry(_TELEMETRY.unpack_from(self._tel_buf))
        return cmd

    def _take_telemetry(self, values: tuple) -> None:
        """The fields the mask names, as ``messages.decode_telemetry`` takes them off the wire."""
        t = self._telemetry
        if values[0] & _ALL_TELEMETRY == _ALL_TELEMETRY:
            (_, t.t_s, t.h_m, found, crossing, t.x_m, t.y_m, t.theta_rad, t.s_m, t.line_x_m, t.line_y_m,
             t.v_base_mps, t.u_line_mps, t.v_target_left_mps, t.v_target_right_mps, t.v_est_left_mps,
             t.v_est_right_mps, t.vbat_v, stop) = values
            t.line_found, t.crossing = found != 0.0, crossing != 0.0
            t.stop_reason = m.STOP_REASONS[int(stop)] if 0 <= stop < len(m.STOP_REASONS) else "?"
            return
        for bit, name in enumerate(m.TELEMETRY_FIELDS):
            if values[0] >> bit & 1:
                value = values[1 + bit]
                if name == "stop_reason":
                    value = m.STOP_REASONS[int(value)] if 0 <= value < len(m.STOP_REASONS) else "?"
                elif name in ("line_found", "crossing"):
                    value = value != 0.0
                setattr(t, name, value)

    @property
    def telemetry(self) -> Telemetry:
        return self._telemetry

    def export_map(self) -> MapDump:
        info = self._ffi.new("lf_sil_map_info *")
        if not self._capabilities & m.CAP_MAP or self._lib.lf_sil_read_map_info(self._inst, info):
            return MapDump()
        columns = {}
        for index, name in enumerate(m.MAP_COLUMNS):
            rows = min(info.profile_rows if name in m.PROFILE_COLUMNS else info.rows, m.MAX_MAP_ROWS)
            values = self._ffi.new("float[]", max(rows, 1))
            got = 0
            while got < rows:
                n = self._lib.lf_sil_read_map_column(self._inst, index, got, values + got, rows - got)
                if not 0 < n <= rows - got:
                    raise TargetError(f"{self.spec}: lf_sil_read_map_column gave {n} values of column {name} "
                                      f"from row {got} of {rows}")
                got += n
            columns[name] = np.frombuffer(self._ffi.buffer(values, 4 * rows), dtype=np.float32).astype(float)
        columns["line_found"] = columns["line_found"] != 0.0
        v_corner = info.v_corner_mps if info.profile_rows else math.nan
        return MapDump(**columns, v_corner_mps=v_corner, offset_m=info.offset_m, truncated=bool(info.truncated))

    def _destroy(self) -> None:
        if self._inst != self._ffi.NULL:
            self._lib.lf_sil_destroy(self._inst)
            self._inst = self._ffi.NULL

    def close(self) -> None:
        self._destroy()


class SilProcessTarget(LinkTarget):
    """The library in a child process (``lf_sil_board``), spoken to over a pipe with the wire protocol."""

    name = "sil"

    def __init__(self, spec: str, library: Path | None, options: dict[str, str]) -> None:
        timeout_ms = option_number(options, "timeout_ms", DEFAULT_STEP_TIMEOUT_MS, spec, low=0.0, high=600000.0,
                             low_included=False)
        super().__init__(spec, {"timeout_ms": str(timeout_ms), "retries": "0",
                                "telemetry": "on" if option_switch(options, "telemetry", True, spec) else "off"})
        built = reference_build()
        self.library = library or built["liblf_controller_sil.so"]
        if not self.library.is_file():
            raise HilError(f"--target {spec}: no such library '{self.library}'")
        self.digest = file_digest(self.library)   # the child loads and checks it: the rig never runs its code
        self.board = built["lf_sil_board"]
        self.proc: subprocess.Popen | None = None
        self._log: IO[bytes] | None = None

    def open_transport(self) -> ChildTransport:
        self._log = tempfile.TemporaryFile()
        self.proc = proc = start_child([str(self.board), str(self.library.resolve())], stdin=subprocess.PIPE,
                                       stdout=subprocess.PIPE, stderr=self._log, bufsize=0)
        assert proc.stdout is not None and proc.stdin is not None  # both are pipes
        return ChildTransport(f"{self.spec} (process {proc.pid})", proc.stdout.fileno(), proc.stdin.fileno(), proc,
                              self.exit_reason)

    def open(self, config) -> FirmwareIdentity:
        identity = super().open(config)
        return FirmwareIdentity(identity.name, identity.version, f"{identity.build_id}+so.{self.digest}")

    def step(self, frame: SensorFrame) -> ActuatorFrame:
        link = self._opened()
        try:
            return link.step(frame)
        except TargetError as err:
            if self.proc is None or self.proc.poll() is not None:
                raise
            stop_child(self.proc)                   # alive but silent: an endless loop
            raise TargetError(f"{self.spec}: lf_sil_step did not return within {self._timeout_s * 1e3:g} ms "
                              f"at frame {link.frames} (t = {frame.t_us * 1e-6:.3f} s): an endless loop? "
                              f"The child process was stopped.") from err

    def exit_reason(self) -> str:
        code = self.proc.returncode if self.proc is not None else None
        if code is not None and code < 0:
            name = signal.Signals(-code).name
            return f"the library's process died of {name} ({signal.strsignal(-code)})"
        return f"the library's process exited with code {code}: {self._log_tail()}"

    def _log_tail(self) -> str:
        if self._log is None:
            return "(no output)"
        self._log.seek(0)
        lines = [line.strip() for line in self._log.read().decode(errors="replace").splitlines() if line.strip()]
        return lines[-1] if lines else "(no output)"

    def close(self) -> None:
        try:
            super().close()
        finally:
            stop_child(self.proc)
            if self._log is not None:
                self._log.close()
