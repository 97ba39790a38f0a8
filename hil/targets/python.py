"""``--target python:module.path:Class`` or ``python:path/to/file.py:Class``: a user's firmware, in-process.

The class implements ``firmware_ref.interface.Firmware`` and is built without
arguments; its ``name``, ``version`` and ``build_id`` (read after ``reset``) are the
identity of the runs, so two versions of a firmware run side by side. An exception in
``reset`` is bad input (exit 2); one in ``step``, ``set_mode`` or ``export_map``, or a
``step`` that returns no command, fails the run like a board that stops answering
(``TargetError``), with everything recorded until then.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path

from hil.errors import HilError
from hil.targets.base import FirmwareIdentity, TargetError
from hil.targets.ref import RefTarget

REQUIRED = ("reset", "set_mode", "step", "export_map")
IDENTITY = ("name", "version", "build_id")


def _import_file(path: Path, spec_text: str):
    if not path.is_file():
        raise HilError(f"--target {spec_text}: no such file '{path}'")
    resolved = path.resolve()
    name = f"hil_user_firmware_{hashlib.sha256(str(resolved).encode()).hexdigest()[:12]}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, resolved)
    if spec is None or spec.loader is None:  # no loader for the suffix
        raise HilError(f"--target {spec_text}: '{path}' is not a Python source file (.py)")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def load_class(spec_text: str, options: str):
    """The firmware class named by ``MODULE:Class`` or ``FILE.py:Class``."""
    where, _, class_name = options.rpartition(":")
    if not where or not class_name:
        raise HilError(f"--target {spec_text}: expected python:MODULE:Class or python:FILE.py:Class")
    try:
        if where.endswith(".py") or "/" in where:
            module = _import_file(Path(where), spec_text)
        else:
            module = importlib.import_module(where)
    except HilError:
        raise
    except ModuleNotFoundError as err:
        raise HilError(f"--target {spec_text}: no module '{err.name}' "
                       "(give a file path: python:FILE.py:Class)") from None
    except Exception as err:  # the user's module failed to import: one line, not its traceback
        line = f" (line {err.lineno})" if isinstance(err, SyntaxError) else ""
        raise HilError(f"--target {spec_text}: cannot import '{where}': {type(err).__name__}: {err}{line}") from None
    cls = getattr(module, class_name, None)
    if not isinstance(cls, type):
        raise HilError(f"--target {spec_text}: '{where}' has no class '{class_name}'")
    missing = [m for m in REQUIRED if not callable(getattr(cls, m, None))]
    if missing:
        raise HilError(f"--target {spec_text}: {class_name} is not a Firmware: no method '{missing[0]}'")
    return cls


def check_identity(spec_text: str, fw) -> None:
    """The firmware names itself (``name``, ``version``, ``build_id``) or fails in one line."""
    missing = [a for a in IDENTITY if not isinstance(getattr(fw, a, None), str)]
    if missing:
        raise HilError(f"--target {spec_text}: {type(fw).__name__}.{missing[0]} is not a string")


class PythonTarget(RefTarget):
    """A user's firmware behind the reference target's in-process delegation."""

    name = "python"

    def __init__(self, options: str = "") -> None:  # not super().__init__: that builds the reference firmware
        spec_text = f"python:{options}"
        cls = load_class(spec_text, options)
        try:
            self._fw = cls()
        except Exception as err:
            raise HilError(f"--target {spec_text}: {cls.__name__}() failed: {type(err).__name__}: {err}") from None
        self._spec_text = spec_text

    def _fails(self, what: str, err: Exception) -> TargetError:
        return TargetError(f"{type(self._fw).__name__}.{what} raised {type(err).__name__}: {err}")

    def step(self, frame):
        try:
            cmd = self._fw.step(frame)
        except Exception as err:
            raise self._fails(f"step at t = {frame.t_us / 1e6:.3f} s", err) from None
        if getattr(cmd, "duty_left", None) is None:
            raise TargetError(f"{type(self._fw).__name__}.step at t = {frame.t_us / 1e6:.3f} s returned "
                              f"{type(cmd).__name__}, not an ActuatorFrame")
        return cmd

    def open(self, config) -> FirmwareIdentity:
        try:
            self._fw.reset(config)
        except Exception as err:
            raise HilError(f"--target {self._spec_text}: reset raised {type(err).__name__}: {err}") from None
        check_identity(self._spec_text, self._fw)
        return FirmwareIdentity(self._fw.name, self._fw.version, self._fw.build_id)

    def set_mode(self, mode: str) -> None:
        try:
            self._fw.set_mode(mode)
        except Exception as err:
            raise self._fails(f"set_mode({mode!r})", err) from None

    def export_map(self):
        try:
            return self._fw.export_map()
        except Exception as err:
            raise self._fails("export_map", err) from None
