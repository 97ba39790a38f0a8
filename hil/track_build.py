"""Reading the rig's track files: a point file the user named, through :mod:`hil.safe_read`.

:func:`read_points` reads the file (a regular file of at most :data:`MAX_BYTES`, UTF-8) and has
:func:`device_models.track_io.parse_points` parse it; every problem is a
:class:`~hil.errors.HilError` of one line naming the file: the model's
:class:`~device_models.errors.TrackError` messages are passed on as they are.
"""

from __future__ import annotations

from pathlib import Path

from device_models.errors import TrackError
from device_models.track_io import PointFile, parse_points
from hil.errors import HilError
from hil.safe_read import MiB, Unreadable, read_text

MAX_BYTES = 16 * MiB  # the largest point file read (robotrace's longest course is 0.2 MiB)


def read_points(path: str | Path) -> PointFile:
    """Read a point file: a regular file (never a FIFO or device) of at most :data:`MAX_BYTES`, UTF-8.

    :class:`HilError` naming the file on any problem; no message quotes the file.
    """
    path = Path(path)
    try:
        text = read_text(path, MAX_BYTES)
    except Unreadable as err:
        reason = str(err)
        if reason == "no such file":
            raise HilError(f"{path}: no such track file") from None
        if err.line is not None:  # "not UTF-8 text (byte 0xff)"
            why = reason.replace(" text (", ": ").rstrip(")")
            raise HilError(f"{path}:{err.line}: not a text point file ({why})") from None
        raise HilError(f"{path}: cannot read the track file: {reason}") from None
    try:
        return parse_points(text, path)
    except TrackError as err:
        raise HilError(str(err)) from None
