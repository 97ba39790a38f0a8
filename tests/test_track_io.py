"""Point files: the robotrace TSV, generic CSV/TSV, and one-line errors naming the file and line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hil.errors import HilError
from hil.track_build import read_points

ROBOTRACE = Path(__file__).resolve().parents[1] / "scenarios" / "tracks" / "robotrace"


def write(tmp_path: Path, text: str, name: str = "points.csv") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_robotrace_tsv():
    points = read_points(ROBOTRACE / "2025alljapan.tsv")
    assert points.meta["format"] == "robotrace-shortcut-course-v1"
    assert points.meta["course_id"] == "2025alljapan"
    assert points.line_width_mm == 19.0
    assert points.xy_mm.shape == (3504, 2) and points.distance_mm.shape == (3504,)
    np.testing.assert_array_equal(points.xy_mm[0], [0.0, 0.0])
    np.testing.assert_array_equal(points.xy_mm[-1], [-1000.0, 0.0])
    assert points.distance_mm[-1] == pytest.approx(35025.7852)


def test_generic_csv_with_comments_and_extra_columns(tmp_path):
    path = write(tmp_path, "# a hand-made course\n\nX_mm, y_mm, note\n0,0,a\n100, 0 ,b\n# inline comment\n100,50,c\n")
    points = read_points(path)
    np.testing.assert_array_equal(points.xy_mm, [[0, 0], [100, 0], [100, 50]])
    assert points.distance_mm is None and points.line_width_mm is None


def test_generic_tsv(tmp_path):
    points = read_points(write(tmp_path, "x_mm\ty_mm\n0\t0\n10\t0\n", "p.tsv"))
    np.testing.assert_array_equal(points.xy_mm, [[0, 0], [10, 0]])


def test_consecutive_duplicates_are_merged(tmp_path):
    points = read_points(write(tmp_path, "x_mm,y_mm\n0,0\n0,0\n10,0\n10.0000001,0\n20,0\n"))
    np.testing.assert_array_equal(points.xy_mm, [[0, 0], [10, 0], [20, 0]])


@pytest.mark.parametrize("text, where, message", [
    ("x_mm,y_mm\n0,0\n1,abc\n", ":3:", "column y_mm: 'abc' is not a number"),
    ("x_mm,y_mm\n0,0\n1,2,3\n", ":3:", "expected 2 fields"),
    ("x_mm,y_mm\n0,0\nnan,1\n", ":3:", "column x_mm: non-finite value 'nan'"),
    ("x_mm,y_mm\n0,0\n1,inf\n", ":3:", "non-finite value 'inf'"),
    ("x_mm,y_mm\n5,5\n5,5\n", "", "at least 2 distinct points, found 1"),
    ("x_mm,y_mm\n", "", "at least 2 distinct points, found 0"),
    ("0,0\n1,1\n", ":1:", "expected a header row"),
    ("a_mm,y_mm\n0,0\n1,1\n", ":1:", "no column x_mm or line_x_mm"),
    ("# only a comment\n", "", "no header row"),
    ("# line_width_mm\twide\nx_mm,y_mm\n0,0\n1,1\n", ":1:", "column line_width_mm: 'wide' is not a number"),
    ("# line_width_mm\t-3\nx_mm,y_mm\n0,0\n1,1\n", ":1:", "line_width_mm must be positive"),
])
def test_bad_files_raise_one_line_naming_file_and_line(tmp_path, text, where, message):
    path = write(tmp_path, text)
    with pytest.raises(HilError) as err:
        read_points(path)
    text = str(err.value)
    assert "\n" not in text
    assert text.startswith(f"{path}{where}") and message in text


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(HilError, match=r"nowhere\.csv: no such track file$"):
        read_points(tmp_path / "nowhere.csv")
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"\xff\xfe\x00\x01")
    with pytest.raises(HilError, match="not a text point file"):
        read_points(binary)
    with pytest.raises(HilError, match="cannot read"):
        read_points(tmp_path)
