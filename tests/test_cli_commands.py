"""The command registry: every command module has its summary, and a command imports only its own module."""

from __future__ import annotations

import pkgutil
import subprocess
import sys

from hil import commands
from hil.commands import SUMMARIES

HEAVY = ("numpy", "pydantic", "scipy", "rich", "hil.scenario", "hil.commands.run")


def _imported_after(argv: list[str]) -> list[str]:
    """The heavy modules a fresh interpreter holds after ``hil ARGV`` (help or an argument error)."""
    code = (f"import sys\nfrom hil import cli\ntry:\n    cli.main({argv!r})\nexcept SystemExit:\n    pass\n"
            f"print('imported:' + ','.join(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60).stdout
    return [m for m in out.rsplit("imported:", 1)[1].strip().split(",") if m]


def test_every_command_module_has_a_summary_and_every_summary_a_module():
    modules = {m.name for m in pkgutil.iter_modules(commands.__path__)}
    assert modules == set(SUMMARIES)


def test_help_lists_every_command_without_importing_any():
    proc = subprocess.run([sys.executable, "-m", "hil.cli", "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    for name in SUMMARIES:
        assert f"    {name} " in proc.stdout
    assert _imported_after(["--help"]) == []


def test_a_command_s_help_imports_that_command_only():
    proc = subprocess.run([sys.executable, "-m", "hil.cli", "validate", "--help"], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0 and "usage: hil validate" in proc.stdout
    assert "hil.commands.run" not in _imported_after(["validate", "--help"])


def test_an_unknown_command_is_one_line_exit_2():
    proc = subprocess.run([sys.executable, "-m", "hil.cli", "bogus"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].startswith("hil: error: argument COMMAND: invalid choice: 'bogus'")
