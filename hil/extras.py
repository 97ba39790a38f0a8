"""Optional dependencies: each feature that needs one imports it through :func:`require`.

The core install (``pip install lf-hil``) runs the embedded default scenario; the rest
comes with an extra (``pip install 'lf-hil[dask]'``). A feature whose extra is missing
stops with one line that names it, e.g.::

    hil: error: hil sweep --scheduler needs Dask: pip install 'lf-hil[dask]'
"""

from __future__ import annotations

import importlib
from types import ModuleType

from hil.errors import HilError

DIST = "lf-hil"

# extra → (what it brings, in words): the name shown in the message
EXTRAS = {
    "fmu": "fmpy",
    "dask": "Dask",
    "report": "matplotlib",
    "can": "python-can",
    "serial": "pyserial",
    "lab": "labgrid",
    "tune": "Optuna",
    "sil": "cffi",
    "rerun": "the Rerun SDK",
}


class MissingExtra(HilError):
    """A feature's optional dependency is not installed (exit 2: the install, not the run, is wrong)."""


def install_hint(extra: str) -> str:
    return f"pip install '{DIST}[{extra}]'"


def require(module: str, extra: str, feature: str, alternative: str = "") -> ModuleType:
    """Import ``module`` for ``feature``, or raise :class:`MissingExtra` naming ``extra``
    (and ``alternative``, a way to do without, e.g. ``--no-rerun``).

    Only the module itself (or one of its own dependencies) being absent counts as a missing
    extra; any other import error is the package's and propagates.
    """
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as err:
        if err.name is None:
            raise
        instead = f", or {alternative}" if alternative else ""
        raise MissingExtra(f"{feature} needs {EXTRAS.get(extra, extra)}: {install_hint(extra)}{instead}") from None
