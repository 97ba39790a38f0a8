"""Output paths checked before any work, so a run never ends in a file it cannot write."""

from __future__ import annotations

import tempfile
from pathlib import Path

from hil.errors import HilError


def check_output(option: str, path: Path | None) -> None:
    """Fail before any work (exit 2, one line) when an output file cannot go where it is asked to."""
    if path is None:
        return
    if path.is_dir():
        raise HilError(f"{option}: '{path}' is a folder, expected a file name")
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent  # the nearest folder that exists; the missing ones are created on writing
    if not parent.is_dir():
        raise HilError(f"{option}: cannot write '{path}': '{parent}' is not a folder")
    try:  # a file made and removed where the output goes: permissions, read-only or pseudo file systems
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path.parent):
            pass
    except OSError as err:
        raise HilError(f"{option}: cannot write '{path}': {err.strerror or err}") from None
