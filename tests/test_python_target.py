"""`--target python:MODULE:Class` / `python:FILE.py:Class`: a user's firmware run beside `ref`."""

from __future__ import annotations

import json
from importlib import metadata
from pathlib import Path

import pytest

from hil import cli
from hil.store import load_runs
from hil.targets import make_target

REG = Path(__file__).parent / "data" / "regression"
SHORT = Path(__file__).parent / "data" / "e2e" / "short.yaml"
USER_FW = REG / "user_firmware.py"


def hil(*args) -> int:
    return cli.main([str(a) for a in args])


def test_user_firmware_runs_side_by_side_with_ref_with_distinct_identities(tmp_path, capsys):
    store = tmp_path / "store"
    for target in ("ref", f"python:{USER_FW}:UserFirmware", f"python:{USER_FW}:UserFirmwareUnscheduled"):
        assert hil("run", SHORT, "--target", target, "--store", store, "--no-rerun") == 0
    runs = {r["target"].rpartition(":")[2]: r for r in load_runs(store)}
    assert {k: (r["firmware"]["name"], r["firmware"]["version"]) for k, r in runs.items()} == {
        "ref": ("firmware_ref", metadata.version("lf-hil")), "UserFirmware": ("user_fw", "1.0.0"),
        "UserFirmwareUnscheduled": ("user_fw", "1.1.0")}
    assert sorted(p.name for p in store.iterdir()) == ["firmware_ref", "user_fw"]
    assert sorted(p.name for p in (store / "user_fw").iterdir()) == ["1.0.0", "1.1.0"]
    ref, user, unscheduled = runs["ref"], runs["UserFirmware"], runs["UserFirmwareUnscheduled"]
    assert user["target"] == f"python:{USER_FW}:UserFirmware"
    assert user["metrics"] == ref["metrics"]              # the same algorithms under another name
    assert unscheduled["metrics"] != ref["metrics"]       # its own behaviour
    assert len({r["firmware"]["build_id"] for r in runs.values()}) == 3
    # the two versions in their own folders compare clean / not
    assert hil("compare", store / "firmware_ref", store / "user_fw" / "1.0.0") == 0


def test_module_form_imports_a_module_on_the_path(monkeypatch):
    monkeypatch.syspath_prepend(str(REG))
    target = make_target("python:user_firmware:UserFirmware")
    assert type(target._fw).__name__ == "UserFirmware"


@pytest.mark.parametrize("spec, words", [
    ("python:no/such/file.py:X", "no such file"),
    (f"python:{USER_FW}:Nope", "has no class 'Nope'"),
    (f"python:{USER_FW}:replace", "has no class 'replace'"),    # a function, not a class
    ("python:no_such_module_xyz:X", "no module 'no_such_module_xyz'"),
    ("python:justtext", "expected python:MODULE:Class"),
    ("python:pathlib:PurePath", "is not a Firmware: no method 'reset'"),
    (f"python:{SHORT}:X", "is not a Python source file (.py)"),
])
def test_bad_module_or_class_is_a_one_line_error(capsys, spec, words):
    assert hil("run", SHORT, "--target", spec, "--no-rerun") == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and "Traceback" not in err


def test_a_module_that_fails_to_import_is_a_one_line_error(tmp_path, capsys):
    broken = tmp_path / "broken.py"
    broken.write_text("def oops(:\n")
    assert hil("run", SHORT, "--target", f"python:{broken}:X", "--no-rerun") == 2
    err = capsys.readouterr().err
    assert "SyntaxError" in err and "(line 1)" in err and err.count("\n") == 1


FAULTY = '''
from firmware_ref.firmware_fused import FusedFirmware


class RaisesAtStep500(FusedFirmware):
    def reset(self, config):
        super().reset(config)
        self.steps = 0

    def step(self, frame):
        self.steps += 1
        if self.steps == 500:
            raise ZeroDivisionError("boom in my firmware")
        return super().step(frame)


class ReturnsNothing(FusedFirmware):
    def step(self, frame):
        super().step(frame)


class MapFails(FusedFirmware):
    def export_map(self):
        raise KeyError("map")
'''


@pytest.mark.parametrize("cls, message", [
    ("RaisesAtStep500", "RaisesAtStep500.step at t = 0.499 s raised ZeroDivisionError: boom in my firmware"),
    ("ReturnsNothing", "ReturnsNothing.step at t = 0.000 s returned NoneType, not an ActuatorFrame"),
    ("MapFails", "MapFails.export_map raised KeyError: 'map'"),
])
def test_a_firmware_that_fails_mid_run_fails_the_run_and_keeps_its_results(tmp_path, capsys, cls, message):
    """Like a board that stops answering: exit 1, the failure in words, results written, no traceback."""
    (tmp_path / "faulty.py").write_text(FAULTY)
    results = tmp_path / "r.json"
    assert hil("run", SHORT, "--target", f"python:{tmp_path / 'faulty.py'}:{cls}", "--json", results,
               "--no-rerun") == 1
    out = capsys.readouterr()
    assert "Traceback" not in out.out + out.err and message in " ".join(out.out.split())  # wrapped at COLUMNS
    (run,) = json.loads(results.read_text())["runs"]
    link = next(s for s in run["specs"] if s["name"] == "target_link")
    assert not link["passed"] and message in link["detail"]
