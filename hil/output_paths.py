"""Output paths checked before any work, so a run never ends in a file it cannot write."""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

from hil.errors import HilError

# how the files the rig writes begin: an existing file that does not is not replaced
RESULTS_HEAD = b'{\n  "format_version"'
RRD_HEAD = b"RRF"
FMU_HEAD = b"PK\x03\x04"  # an FMU is a zip


DEFAULT_OUT = Path("out")  # where outputs go that the command line does not name
_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")
MAX_NAME_CHARS = 100


def safe_name(text: str, fallback: str = "_") -> str:
    """One file or folder name from any text (a scenario's name): letters, digits and ``_.-`` only,
    at most :data:`MAX_NAME_CHARS`, never empty and never beginning with a dot (so never ``.`` or ``..``)."""
    part = _UNSAFE.sub("_", str(text))[:MAX_NAME_CHARS]
    if part.startswith("."):
        part = "_" + part[1:]
    return part or fallback


def default_output(*names: str) -> Path:
    """``out/<name>/.../<file>`` with every part made a :func:`safe_name`: inside ``out/`` whatever the names hold."""
    path = DEFAULT_OUT.joinpath(*(safe_name(name) for name in names))
    if not path.resolve().is_relative_to(DEFAULT_OUT.resolve()):  # cannot happen with safe names; a guard
        raise HilError(f"output path '{path}' would leave '{DEFAULT_OUT}/'")
    return path


def check_output(option: str, path: Path | None, head: bytes | None = None) -> None:
    """Fail before any work (exit 2, one line) when an output file cannot go where it is asked to.

    With ``head``, an existing file is replaced only if it begins so (one the rig wrote before):
    a mistyped ``--json /etc/passwd`` must not destroy a file of another kind. A Rerun
    recording (``RRD_HEAD``) needs the ``rerun`` extra.
    """
    if path is None:
        return
    if head == RRD_HEAD:
        from hil.extras import require

        require("rerun", "rerun", "--rerun" if option == "--rerun" else "the run's Rerun recording", "--no-rerun")
    if path.is_dir():
        raise HilError(f"{option}: '{path}' is a folder, expected a file name")
    if head is not None and path.is_file() and path.stat().st_size and not _begins_with(path, head):
        raise HilError(f"{option}: '{path}' exists and is not a file this rig wrote; not replacing it")
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent  # the nearest folder that exists; the missing ones are created on writing
    if not parent.is_dir():
        raise HilError(f"{option}: cannot write '{path}': '{parent}' is not a folder")
    check_folder(option, path.parent, f"cannot write '{path}'")


def check_folder(option: str, folder: Path, what: str | None = None) -> None:
    """Make ``folder`` if missing and a file in it and away again: permissions, read-only or pseudo
    file systems fail here, in one line, instead of after the work."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as err:
        what = what or f"cannot write into '{folder}'"
        raise HilError(f"{option}: {what}: {err.strerror or err}") from None


def _begins_with(path: Path, head: bytes) -> bool:
    try:
        with open(path, "rb") as fh:
            return fh.read(len(head)) == head
    except OSError:
        return False
