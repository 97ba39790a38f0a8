"""Parsing centreline point files: CSV or TSV with a header row, units mm.

A point file is text. Lines starting with ``#`` are comments; a comment of the form
``# key<TAB>value`` (robotrace: ``# line_width_mm<TAB>19.000000``) is kept as
metadata. The first other line is the header row naming the columns; the delimiter
is a tab if the header has one, else a comma. Recognised columns (case-insensitive,
others are ignored):

- x: ``x_mm`` or ``line_x_mm``; y: ``y_mm`` or ``line_y_mm`` (required);
- arc length: ``distance_mm`` or ``s_mm`` (optional; robotrace gives it).

The robotrace TSV format (``# format<TAB>robotrace-shortcut-course-v1``, header
``distance_mm line_x_mm line_y_mm``) is this format with metadata comments.
Consecutive points closer than :data:`DUPLICATE_MM` are merged silently. Every bad
input raises :class:`~device_models.errors.TrackError` with one line naming the file (and
the line number, where there is one), never quoting a line of a file that is not a point file.
A point file has at most :data:`MAX_POINTS` points and is text without control characters.

:func:`parse_points` takes the text already read: reading a file the user named (regular
files only, bounded in size, UTF-8) is the rig's job, ``hil.track_build.read_points``.
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from device_models.errors import TrackError

X_COLUMNS = ("x_mm", "line_x_mm")
Y_COLUMNS = ("y_mm", "line_y_mm")
S_COLUMNS = ("distance_mm", "s_mm")
DUPLICATE_MM = 1e-3  # consecutive points closer than this are one point
MAX_POINTS = 200_000  # 200 m at 1 mm spacing; robotrace's longest course has 3 504
_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")  # no text file has these (tab, CR, LF are fine)
_COLUMN_NAME = re.compile(r"[a-z][a-z0-9_ ().-]{0,39}")  # what a header names columns with
Line = tuple[int, str]  # (line number, text)


@dataclass(frozen=True)
class PointFile:
    """The centreline points of a file, in mm, with the file's own metadata."""

    path: Path
    xy_mm: np.ndarray  # (N, 2), N >= 2, no consecutive duplicates
    distance_mm: np.ndarray | None  # (N,) the file's arc-length column, if it has one
    meta: dict[str, str] = field(default_factory=dict)  # '# key<TAB>value' comments
    line_width_mm: float | None = None  # what the file says (meta 'line_width_mm')


def parse_points(text: str, path: str | Path) -> PointFile:
    """The points of a point file's ``text``; :class:`TrackError` naming ``path`` on any problem."""
    path = Path(path)
    _check_text(text, path)
    meta, meta_lines, header, rows = _split_lines(text, path)
    delimiter = "\t" if "\t" in header[1] else ","
    names = [name.strip().lower() for name in header[1].split(delimiter)]
    columns = _columns(names, path, header[0])
    values = _parse_rows(rows, delimiter, names, columns, path)
    keep = _distinct(values[:, :2])
    if keep.sum() < 2:
        raise TrackError(f"{path}: a track needs at least 2 distinct points, found {int(keep.sum())}")
    return PointFile(path=path, xy_mm=values[keep, :2], distance_mm=values[keep, 2] if values.shape[1] == 3 else None,
                     meta=meta, line_width_mm=_line_width(meta, meta_lines, path))


def _check_text(text: str, path: Path) -> None:
    """Text without control characters (a binary file is no point file). No message quotes the file."""
    bad = _CONTROL.search(text)
    if bad:
        line = text.count("\n", 0, bad.start()) + 1
        raise TrackError(f"{path}:{line}: not a text point file (control character {ord(bad.group()):#04x})")


def _split_lines(text: str, path: Path) -> tuple[dict[str, str], dict[str, int], Line, list[Line]]:
    """Metadata comments (and their line numbers), the header row and the data rows."""
    meta: dict[str, str] = {}
    meta_lines: dict[str, int] = {}
    header: Line | None = None
    rows: list[Line] = []
    for number, line in enumerate(io.StringIO(text, newline="\n"), start=1):  # lazily; lines end at \n only
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            parts = stripped[1:].split(None, 1)
            if len(parts) == 2:
                meta[parts[0]] = parts[1].strip()
                meta_lines[parts[0]] = number
        elif header is None:
            header = (number, stripped)
        elif len(rows) == MAX_POINTS:
            raise TrackError(f"{path}:{number}: more than {MAX_POINTS} points (the limit of a point file)")
        else:
            rows.append((number, stripped))
    if header is None:
        raise TrackError(f"{path}: no header row (expected columns {X_COLUMNS[0]}, {Y_COLUMNS[0]})")
    return meta, meta_lines, header, rows


def _columns(names: list[str], path: Path, line: int) -> list[int]:
    """Indices of the x, y (and arc-length, if present) columns."""
    if all(_is_number(name) for name in names):
        raise TrackError(f"{path}:{line}: expected a header row naming the columns "
                       f"({X_COLUMNS[0]}, {Y_COLUMNS[0]}), found numbers")
    columns = []
    for wanted in (X_COLUMNS, Y_COLUMNS, S_COLUMNS):
        found = [names.index(name) for name in wanted if name in names]
        if found:
            columns.append(found[0])
        elif wanted is not S_COLUMNS:
            raise TrackError(f"{path}:{line}: no column {' or '.join(wanted)} (units mm) in the header"
                           f"{_header_names(names)}")
    return columns


def _header_names(names: list[str]) -> str:
    """`` (columns a, b)`` when the first line reads as a header of column names, else a count.

    The first line of a file that is no point file (``/etc/passwd``, ``/proc/self/environ``, a
    key file) is not quoted: only up to 12 short names of letters, digits, ``_``, ``.``, ``-``,
    spaces and parentheses (``x (mm)``) are shown.
    """
    if len(names) <= 12 and all(_COLUMN_NAME.fullmatch(name) for name in names):
        return f" (columns {', '.join(names)})"
    return f" (line with {len(names)} field{'s' * (len(names) != 1)}, not a header of column names)"


def _parse_rows(rows: list[Line], delimiter: str, names: list[str], columns: list[int],
                path: Path) -> np.ndarray:
    """The wanted columns of every row as floats, shape (rows, len(columns))."""
    out = np.empty((len(rows), len(columns)))
    for r, (number, row) in enumerate(rows):
        fields = row.split(delimiter)
        if len(fields) != len(names):
            raise TrackError(f"{path}:{number}: expected {len(names)} fields ({delimiter!r}-separated), "
                           f"found {len(fields)}")
        for c, index in enumerate(columns):
            out[r, c] = _number(fields[index].strip(), names[index], path, number)
    return out


def _number(text: str, column: str, path: Path, line: int) -> float:
    try:
        value = float(text)
    except ValueError:
        raise TrackError(f"{path}:{line}: column {column}: {_clip(text)!r} is not a number") from None
    if not math.isfinite(value):
        raise TrackError(f"{path}:{line}: column {column}: non-finite value {_clip(text)!r}")
    return value


def _clip(text: str) -> str:
    return text if len(text) <= 24 else text[:21] + "..."


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _distinct(xy: np.ndarray) -> np.ndarray:
    """Mask keeping each point that is not a duplicate of the point kept before it."""
    keep = np.ones(len(xy), dtype=bool)
    last = 0
    for i in range(1, len(xy)):
        if math.hypot(xy[i, 0] - xy[last, 0], xy[i, 1] - xy[last, 1]) < DUPLICATE_MM:
            keep[i] = False
        else:
            last = i
    return keep


def _line_width(meta: dict[str, str], meta_lines: dict[str, int], path: Path) -> float | None:
    if "line_width_mm" not in meta:
        return None
    width = _number(meta["line_width_mm"], "line_width_mm", path, meta_lines["line_width_mm"])
    if width <= 0:
        raise TrackError(f"{path}:{meta_lines['line_width_mm']}: line_width_mm must be positive, found {width:g}")
    return width
