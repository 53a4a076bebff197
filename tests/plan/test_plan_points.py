"""The points file of ``margins plan`` (pipeline/plan/points.py): its columns, values and errors (file, row,
column named)."""
import pytest

from pipeline.errors import UsageError
from pipeline.plan.points import TestPoint, read_points


def _write(tmp_path, text: str):
    p = tmp_path / "points.csv"
    p.write_text(text)
    return p


def test_columns_in_any_order_optional_manoeuvre_blank_lines_skipped(tmp_path):
    p = _write(tmp_path, "gear_down, alt_ft ,mach,amplitude,pulse_width_s,comment\n"
                         "false,12000,0.546,,,first\n\nTRUE,6000,0.373,0.8,1.1,\nno,9500,0.538,0.5,,\n")
    got = read_points(p)
    assert got == [TestPoint(2, 0.546, 12000.0, False), TestPoint(4, 0.373, 6000.0, True, 1.1, 0.8),
                   TestPoint(5, 0.538, 9500.0, False, None, 0.5)]


def test_without_the_optional_columns(tmp_path):
    assert read_points(_write(tmp_path, "mach,alt_ft,gear_down\n0.5,10000,1\n")) == [TestPoint(2, 0.5, 1e4, True)]


@pytest.mark.parametrize("text, match", [
    ("mach,gear_down\n0.5,false\n", r"points.csv: missing column 'alt_ft'"),
    ("mach,alt_ft,gear_down\n", r"points.csv: no test point"),
    ("", r"points.csv: missing column 'mach', 'alt_ft', 'gear_down'"),
    ("mach,alt_ft,gear_down\n0.5,10000,false\n0.4,x,true\n", r"points.csv: row 3, column 'alt_ft': 'x' is not a number"),
    ("mach,alt_ft,gear_down\n-0.5,10000,false\n", r"row 2, column 'mach': '-0.5' is not a positive number"),
    ("mach,alt_ft,gear_down\n0.5,nan,false\n", r"row 2, column 'alt_ft': 'nan' is not a finite number"),
    ("mach,alt_ft,gear_down\n0.5,10000,maybe\n", r"row 2, column 'gear_down': 'maybe' is not true or false"),
    ("mach,alt_ft,gear_down\n0.5,,false\n", r"row 2, column 'alt_ft': empty"),
    ("mach,alt_ft,gear_down,pulse_width_s\n0.5,10000,false,0\n", r"row 2, column 'pulse_width_s': '0' is not a positive"),
    ("mach,alt_ft,gear_down,amplitude\n0.5,10000,false,-1\n", r"row 2, column 'amplitude': '-1' is not a positive"),
])
def test_errors_name_the_file_the_row_and_the_column(tmp_path, text, match):
    with pytest.raises(UsageError, match=match):
        read_points(_write(tmp_path, text))


def test_a_missing_file_is_a_usage_error(tmp_path):
    with pytest.raises(UsageError, match="nowhere.csv: cannot read the test points"):
        read_points(tmp_path / "nowhere.csv")
