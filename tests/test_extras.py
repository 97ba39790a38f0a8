"""The core install runs the embedded default; a feature whose extra is missing names the extra.

No second venv: ``hil`` runs in a subprocess whose ``sys.meta_path`` refuses every optional
package (as if only ``pip install lf-hil`` had run), so an import of one at import time or on
the default run's path shows up as a failure here.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from hil.errors import HilError
from hil.extras import EXTRAS, MissingExtra, require

ROOT = Path(__file__).resolve().parents[1]
OPTIONAL = ("fmpy", "dask", "distributed", "matplotlib", "mpl_toolkits", "can", "serial", "labgrid", "optuna",
            "cffi", "rerun", "pytest", "_pytest", "hypothesis", "jsonschema")
TIMEOUT_S = 300  # a hang guard only

CORE_ONLY = f"""
import sys

class RefuseOptional:
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in {OPTIONAL!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}} (refused: not in the core install)", name=name)
        return None

sys.meta_path.insert(0, RefuseOptional())
from hil.cli import main
sys.exit(main(sys.argv[1:]))
"""


def core_hil(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, COLUMNS="200")
    return subprocess.run([sys.executable, "-c", CORE_ONLY, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=TIMEOUT_S, env=env)


def test_the_core_install_runs_the_embedded_default(tmp_path):
    done = core_hil("run", str(ROOT / "scenarios" / "default.yaml"), "--no-rerun", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "PASS" in done.stdout and "FAIL" not in done.stdout
    assert "refused" not in done.stderr


@pytest.mark.parametrize(("args", "message"), [
    (("report", "results.json"), "hil report needs matplotlib: pip install 'lf-hil[report]'"),
    (("run", "SCENARIO"), "the run's Rerun recording needs the Rerun SDK: pip install 'lf-hil[rerun]', "
                          "or --no-rerun"),
    (("sweep", "SCENARIO", "--scheduler", "tcp://127.0.0.1:9"), "--scheduler needs Dask: pip install 'lf-hil[dask]'"),
    (("ports",), "hil ports needs pyserial: pip install 'lf-hil[serial]'"),
])
def test_a_feature_without_its_extra_names_the_extra(tmp_path, args, message):
    args = tuple(str(ROOT / "scenarios" / "default.yaml") if a == "SCENARIO" else a for a in args)
    done = core_hil(*args, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr == f"hil: error: {message}\n"


def test_require_names_the_extra_and_lets_other_import_errors_through(monkeypatch):
    monkeypatch.setitem(sys.modules, "lf_hil_absent_module", None)  # import → ModuleNotFoundError
    with pytest.raises(MissingExtra, match=r"^--scheduler needs Dask: pip install 'lf-hil\[dask\]'$") as err:
        require("lf_hil_absent_module", "dask", "--scheduler")
    assert isinstance(err.value, HilError) and err.value.exit_code == 2
    assert require("json", "report", "anything").dumps([]) == "[]"
    assert set(EXTRAS) >= {"fmu", "dask", "report", "can", "serial", "lab", "tune", "sil", "rerun"}
