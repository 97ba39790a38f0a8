"""A plant FMU (FMI 2.0 co-simulation, loaded with fmpy) behind the plant contract of ``plant.py``.

Every control period the rig sets the duty (and brake) inputs, calls ``fmi2DoStep(t, dt)``
and reads the mapped outputs into ``state``; the sensors stay the rig's
(``world.World``). ``place(x, y, θ)``: the first time, the FMU is initialised
with the start-pose parameters; later (the robot carried) it is reset and initialised again,
with the ``carry`` variables' values as their start parameters, and the rig keeps the wheel
and motor angles continuous (the encoders run on). The hot path calls fmpy's ctypes functions
on preallocated arrays. ``docs/fmu.md`` has the contract.
"""

from __future__ import annotations

import shutil
import tempfile
import weakref
from collections.abc import Mapping
from ctypes import byref, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path
from typing import Any

import fmpy
from fmpy import extract, read_model_description, supported_platforms
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy

from device_models.fmu_errors import FmuError
from device_models.frames import DUTY_MAX
from device_models.params import FmuParams
from device_models.plant import PlantState

FMI2_WARNING = 1  # statuses above this are failures
STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
# the plant interface's outputs: (mapping field, PlantState attribute); the first ten are required
OUTPUTS = (
    ("x_m", "x"), ("y_m", "y"), ("theta_rad", "theta"), ("v_mps", "v"), ("omega_radps", "omega"),
    ("accel_x_mps2", "accel_x"), ("accel_y_mps2", "accel_y"), ("motor_angle_left_rad", "motor_angle_left"),
    ("motor_angle_right_rad", "motor_angle_right"), ("vbat_v", "vbat_v"),
    ("wheel_angle_left_rad", "wheel_angle_left"), ("wheel_angle_right_rad", "wheel_angle_right"),
    ("v_lat_mps", "v_lat"), ("slip_left_mps", "slip_left"), ("slip_right_mps", "slip_right"),
    ("current_left_a", "current_left_a"), ("current_right_a", "current_right_a"),
)
ANGLES = ("wheel_angle_left", "wheel_angle_right", "motor_angle_left", "motor_angle_right")


class FmuPlant:
    """One FMU instance stepped in lockstep: ``place``, ``step``, ``state`` (see ``plant.py``).

    ``params.shown`` names the FMU in errors (the path as the user wrote it). Any problem with
    the file, its kind, its platform, a mapped variable, its initialisation or a step is an
    :class:`FmuError` naming the FMU (and the field, step and time).
    """

    def __init__(self, params: FmuParams, dt: float) -> None:
        self.shown = shown = params.shown
        self.dt = dt
        self.state = PlantState()
        path = Path(params.path)
        md = _model_description(path, shown)
        self._vars = {v.name: v for v in md.modelVariables}
        self._start_values = self._parameter_values(params)
        m = _Mapping(params.variables)
        self._pose_vr = [self._vr(m.required(f), f"variables.{f}", ("parameter",), ("Real",))
                         for f in ("x_start_m", "y_start_m", "theta_start_rad")]
        self._carry = [(self._vr(src, f"carry.{src}", ("output", "local"), ("Real",)),
                        self._vr(dst, f"carry.{src}", ("parameter",), ("Real",))) for src, dst in params.carry.items()]
        inputs = [self._vr(m.required("duty_left"), "variables.duty_left", ("input",), ("Real",)),
                  self._vr(m.required("duty_right"), "variables.duty_right", ("input",), ("Real",))]
        self._brake_vr: Any = None  # a Boolean brake input (set when it changes); a Real one is the third Real input
        brake = m.get("brake")
        if brake is not None:
            vr = self._vr(brake, "variables.brake", ("input",), ("Boolean", "Real"))
            if self._vars[brake].type == "Real":
                inputs.append(vr)
            else:
                self._brake_vr = (c_uint * 1)(vr)
        mapped = [(name, f, attr) for f, attr in OUTPUTS if (name := m.get(f)) is not None]
        out_vr = [self._vr(name, f"variables.{f}", ("output", "local"), ("Real",)) for name, f, _ in mapped]
        self._out_names = [attr for _, _, attr in mapped]
        sliding = m.get("sliding")
        self._sliding_vr: Any = None if sliding is None else \
            (c_uint * 1)(self._vr(sliding, "variables.sliding", ("output", "local"), ("Boolean",)))
        self._wheel_from_motor = [(f"wheel_angle_{side}", f"motor_angle_{side}") for side in ("left", "right")
                                  if m.get(f"wheel_angle_{side}_rad") is None]  # unmapped: the motor's
        self._full_scale = params.duty_full_scale
        self._n_in, self._n_out = len(inputs), len(out_vr)
        self._in_vr, self._in = (c_uint * len(inputs))(*inputs), (c_double * len(inputs))()
        self._out_vr, self._out = (c_uint * len(out_vr))(*out_vr), (c_double * len(out_vr))()
        self._flag = (c_int * 1)()
        self._offsets: tuple[float, ...] | None = None  # added to the angles after a reset the FMU does not carry
        self._log: list[str] = []
        self._steps = 0
        self._initialised = False
        self._brake: bool | None = None
        self._open(md, path)

    # ------------------------------------------------------------------ the plant contract
    def place(self, x: float, y: float, theta: float) -> None:
        """(Re)initialise the FMU at a pose, at rest; the angles run on."""
        before = [getattr(self.state, a) for a in ANGLES]
        vrs, values = list(self._start_values), list(self._start_values.values())
        vrs += self._pose_vr
        values += [float(x), float(y), float(theta)]
        if self._initialised:
            carried = self._get_reals([src for src, _ in self._carry])
            self._call("fmi2Reset", self._c)
            vrs += [dst for _, dst in self._carry]
            values += carried
        self._call("fmi2SetReal", self._c, (c_uint * len(vrs))(*vrs), len(vrs), (c_double * len(values))(*values))
        self._call("fmi2SetupExperiment", self._c, 0, 0.0, self._steps * self.dt, 0, 0.0)
        self._call("fmi2EnterInitializationMode", self._c)
        self._call("fmi2ExitInitializationMode", self._c)
        self._offsets = None
        self._read()
        if self._initialised:
            now = [getattr(self.state, a) for a in ANGLES]
            offsets = tuple(b - n for b, n in zip(before, now))
            if any(offsets):
                self._offsets = offsets
                self._apply_offsets()
        self._initialised = True
        self._brake = None  # inputs are back at their start values: set the brake on the next step

    def step(self, duty_left: float, duty_right: float, brake: bool) -> None:
        """One period under the duties (±DUTY_MAX, clamped by the World) and the brake."""
        u = self._in
        u[0] = duty_left / DUTY_MAX * self._full_scale  # the Python plant's d = duty/DUTY_MAX, to the bit
        u[1] = duty_right / DUTY_MAX * self._full_scale
        if self._n_in == 3:
            u[2] = 1.0 if brake else 0.0
        elif self._brake_vr is not None and brake != self._brake:
            self._flag[0] = 1 if brake else 0
            self._call("fmi2SetBoolean", self._c, self._brake_vr, 1, self._flag)
            self._brake = brake
        c = self._cc
        self._t.value = t = self._steps * self.dt
        status = self._set_real(c, self._in_vr, self._n_in_c, u)
        if status > FMI2_WARNING:
            self._fail("fmi2SetReal", status)
        status = self._do_step(c, self._t, self._h, self._true)
        if status > FMI2_WARNING:
            raise FmuError(f"{self.shown}: fmi2DoStep failed at step {self._steps + 1} (t = {t:.3f} s): "
                           f"{self._last_message(status)}")
        self._steps += 1
        self._read()
        if self._offsets is not None:
            self._apply_offsets()

    # ------------------------------------------------------------------ loading
    def _vr(self, name: str, where: str, causalities: tuple[str, ...], types: tuple[str, ...]) -> int:
        """The value reference of a mapped variable, checked to exist with a causality and type that fit."""
        var = self._vars.get(name)
        if var is None:
            raise FmuError(f"{self.shown}: no variable '{name}' (plant.fmu.{where})")
        if var.causality not in causalities or var.type not in types:
            raise FmuError(f"{self.shown}: '{name}' (plant.fmu.{where}) is a {var.type} {var.causality}, "
                           f"expected a {' or '.join(types)} {' or '.join(causalities)}")
        return var.valueReference

    def _parameter_values(self, params: FmuParams) -> dict[int, float]:
        """Value reference → start value of every parameter the scenario sets."""
        values = {self._vr(name, f"parameters.{name}", ("parameter",), ("Real",)): v
                  for name, v in params.parameters.items()}
        values.update((self._vr(name, f"start_values.{name}", ("parameter",), ("Real",)), v)
                      for name, v in params.start_values.items())
        return values

    def _open(self, md, path: Path) -> None:
        unzipdir = extract(str(path), tempfile.mkdtemp(prefix="lf-hil-fmu-"))
        log = self._log

        def logger(env, instance, status, category, message) -> None:
            log[:] = [message.decode("utf-8", "replace")]

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        addLoggerProxy(byref(callbacks))  # formats the FMU's printf-style messages
        try:
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                            instanceName="plant")
            fmu.instantiate(callbacks=callbacks)
        except Exception as err:  # fmpy raises bare Exceptions: a library that does not load, a refused instance
            shutil.rmtree(unzipdir, ignore_errors=True)
            raise FmuError(f"{self.shown}: cannot instantiate: {self._log[-1] if self._log else err}") from None
        self._fmu, self._c = fmu, fmu.component
        self._functions = fmu._functions  # fmpy's ctypes functions (argtypes set), off the hot path
        # the hot path: the same functions without argtypes, called with ready ctypes arguments (0.4 µs a call, not 1)
        self._set_real, self._get_real, self._do_step, self._get_boolean = (
            _unchecked(fmu.dll, f"fmi2{name}") for name in ("SetReal", "GetReal", "DoStep", "GetBoolean"))
        self._cc, self._t, self._h, self._true = c_void_p(fmu.component), c_double(0.0), c_double(self.dt), c_int(1)
        self._n_in_c, self._n_out_c, self._one = c_size_t(self._n_in), c_size_t(self._n_out), c_size_t(1)
        weakref.finalize(self, _release, fmu, unzipdir)  # when the run drops its World

    # ------------------------------------------------------------------ I/O
    def _read(self) -> None:
        st = self.state
        status = self._get_real(self._cc, self._out_vr, self._n_out_c, self._out)
        if status > FMI2_WARNING:
            self._fail("fmi2GetReal", status)
        vars(st).update(zip(self._out_names, self._out[:]))
        if self._sliding_vr is not None:
            status = self._get_boolean(self._cc, self._sliding_vr, self._one, self._flag)
            if status > FMI2_WARNING:
                self._fail("fmi2GetBoolean", status)
            st.sliding = self._flag[0] != 0
        for wheel, motor in self._wheel_from_motor:
            setattr(st, wheel, getattr(st, motor))

    def _apply_offsets(self) -> None:
        st = self.state
        for name, offset in zip(ANGLES, self._offsets or ()):
            setattr(st, name, getattr(st, name) + offset)

    def _get_reals(self, vrs: list[int]) -> list[float]:
        out = (c_double * len(vrs))()
        self._call("fmi2GetReal", self._c, (c_uint * len(vrs))(*vrs), len(vrs), out)
        return out[:]

    def _call(self, name: str, *args) -> None:
        status = self._functions[name](*args)
        if status > FMI2_WARNING:
            self._fail(name, status)

    def _fail(self, name: str, status: int) -> None:
        raise FmuError(f"{self.shown}: {name} failed at t = {self._steps * self.dt:.3f} s: "
                       f"{self._last_message(status)}")

    def _last_message(self, status: int) -> str:
        return self._log[-1] if self._log else f"status {STATUS[status] if status < len(STATUS) else status}"


class _Mapping:
    """``FmuParams.variables``, read by field."""

    __slots__ = ("_names",)

    def __init__(self, names: Mapping[str, str | None]) -> None:
        self._names = names

    def get(self, field: str) -> str | None:
        return self._names.get(field)

    def required(self, field: str) -> str:
        name = self._names.get(field)
        if name is None:
            raise FmuError(f"plant.fmu.variables.{field}: the FMU interface needs this variable")
        return name


def _model_description(path: Path, shown: str):
    """The FMU's model description, checked to be FMI 2.0 co-simulation with a binary for this platform."""
    if not path.is_file():
        raise FmuError(f"{shown}: no such file" if not path.exists() else f"{shown}: not a file")
    try:
        md = read_model_description(str(path))
    except Exception as err:  # fmpy raises bare Exceptions (a zip without modelDescription.xml, bad XML, ...)
        raise FmuError(f"{shown}: not a readable FMU ({err})") from None
    if md.fmiVersion != "2.0":
        raise FmuError(f"{shown}: an FMI {md.fmiVersion} FMU; the rig runs FMI 2.0 co-simulation FMUs")
    if md.coSimulation is None:
        raise FmuError(f"{shown}: a model-exchange FMU; the rig needs a co-simulation FMU (FMI 2.0)")
    platforms = supported_platforms(str(path))
    if fmpy.platform not in platforms:
        has = ", ".join(p for p in platforms if p != "c-code") or "none"
        hint = f"; it has sources: build the binary with `fmpy compile {shown}`" if "c-code" in platforms else ""
        raise FmuError(f"{shown}: no binary for {fmpy.platform} (binaries: {has}){hint}")
    return md


def _unchecked(dll, name: str):
    """A second ctypes handle on an FMI function, without argument conversion (the caller passes ctypes objects)."""
    function = dll._FuncPtr((name, dll))
    function.restype = c_int
    return function


def _release(fmu: FMU2Slave, unzipdir: str) -> None:
    """End the instance (whatever state it is in) and delete its extracted files."""
    fmu._functions["fmi2Terminate"](fmu.component)
    fmu.freeInstance()
    shutil.rmtree(unzipdir, ignore_errors=True)
