"""Targets: where the firmware under test runs, chosen by name (``--target``).

``ref`` runs the reference firmware in-process. Later: ``serial:PORT``,
``can:INTERFACE:CHANNEL``, ``python:module:Class``.
"""

from __future__ import annotations

from hil.errors import HilError
from hil.targets.base import Target, FirmwareIdentity
from hil.targets.ref import RefTarget

__all__ = ["Target", "FirmwareIdentity", "make_target", "TARGETS"]

TARGETS = {"ref": RefTarget}


def make_target(spec: str) -> Target:
    """Build a target from its ``--target`` text, e.g. ``ref``."""
    kind, _, rest = spec.partition(":")
    try:
        cls = TARGETS[kind]
    except KeyError:
        raise HilError(f"--target: unknown target '{spec}' (known: {', '.join(sorted(TARGETS))})") from None
    return cls(rest)
