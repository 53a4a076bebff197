"""The test points to plan: ``margins plan --points FILE``, a CSV with a header row.

Columns (any order; other columns are ignored): ``mach``, ``alt_ft`` (pressure altitude, ft), ``gear_down``
(``true``/``false``, also ``1``/``0``, ``yes``/``no``, any case), and optionally ``pulse_width_s`` (the 3-2-1-1's
pulse unit T, s, > 0) and ``amplitude`` (its stick amplitude, stick units, > 0) for a manoeuvre already chosen:
an empty cell, or no such column, leaves that choice to the planner.  A missing column, an empty file or a
value that is not what its column holds is a :class:`~pipeline.errors.UsageError` naming the file, the row
(the header is row 1, as a spreadsheet shows it) and the column.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import UsageError

#: the columns every points file has
REQUIRED = ("mach", "alt_ft", "gear_down")
#: the columns of a manoeuvre already chosen (optional)
OPTIONAL = ("pulse_width_s", "amplitude")
_TRUE, _FALSE = {"true", "1", "yes"}, {"false", "0", "no"}


@dataclass(frozen=True)
class TestPoint:
    """One test point of the points file: its condition and, where given, its manoeuvre."""

    __test__ = False  # not a pytest test class

    row: int  #: its row in the file (the header is row 1)
    mach: float  #: Mach number
    alt_ft: float  #: pressure altitude, ft
    gear_down: bool  #: undercarriage down
    pulse_width_s: float | None = None  #: given pulse unit T, s (None: recommended by the planner)
    amplitude: float | None = None  #: given stick amplitude, stick units (None: recommended by the planner)


def _value(path: Path, row: int, col: str, text: str, *, positive: bool = False) -> float:
    try:
        v = float(text)
    except ValueError:
        raise UsageError(f"{path}: row {row}, column '{col}': {text!r} is not a number", file=path, key=col) from None
    if not math.isfinite(v) or (positive and v <= 0):
        want = "a positive number" if positive else "a finite number"
        raise UsageError(f"{path}: row {row}, column '{col}': {text!r} is not {want}", file=path, key=col)
    return v


def _point(path: Path, row: int, rec: dict[str, str]) -> TestPoint:
    cell = {k: (rec.get(k) or "").strip() for k in REQUIRED + OPTIONAL}
    for k in REQUIRED:
        if not cell[k]:
            raise UsageError(f"{path}: row {row}, column '{k}': empty", file=path, key=k)
    mach = _value(path, row, "mach", cell["mach"], positive=True)
    alt = _value(path, row, "alt_ft", cell["alt_ft"])
    g = cell["gear_down"].lower()
    if g not in _TRUE | _FALSE:
        raise UsageError(f"{path}: row {row}, column 'gear_down': {cell['gear_down']!r} is not true or false",
                         file=path, key="gear_down")
    opt = {k: _value(path, row, k, cell[k], positive=True) if cell[k] else None for k in OPTIONAL}
    return TestPoint(row, mach, alt, g in _TRUE, opt["pulse_width_s"], opt["amplitude"])


def read_points(path) -> list[TestPoint]:
    """The test points of a points file, in its order (module docstring: the format).

    Raises
    ------
    UsageError
        For a missing or unreadable file, a missing column, no test point, or a bad value (file, row, column).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise UsageError(f"{p}: cannot read the test points ({exc.strerror if isinstance(exc, OSError) else exc})",
                         file=p) from None
    reader = csv.DictReader(text.splitlines())
    cols = [c.strip() for c in (reader.fieldnames or [])]
    reader.fieldnames = cols
    missing = [c for c in REQUIRED if c not in cols]
    if missing:
        raise UsageError(f"{p}: missing column {', '.join(repr(c) for c in missing)} (the points file needs "
                         f"{', '.join(REQUIRED)}; optional {', '.join(OPTIONAL)}; it has {', '.join(cols) or 'none'})",
                         file=p, key=missing[0])
    points = []
    for rec in reader:  # a blank line is skipped; line_num is the file's row of the record
        if any(isinstance(v, str) and v.strip() for v in rec.values()):
            points.append(_point(p, reader.line_num, rec))
    if not points:
        raise UsageError(f"{p}: no test point (a header row and one row per point: {', '.join(REQUIRED)})", file=p)
    return points


__all__ = ["REQUIRED", "OPTIONAL", "TestPoint", "read_points"]
