"""Number formatting in one place: margins.csv, results.json and the report agree.

Margins are printed with a fixed number of decimals (:data:`DECIMALS`); the
report's tables use :func:`number` with the same decimals, so every number in
the CSV appears verbatim in the HTML and PDF text.
"""
from __future__ import annotations

import math

import numpy as np

#: decimals per quantity (by column-name suffix)
DECIMALS = {"_db": 2, "_deg": 2, "_hz": 3, "_s": 3, "mach": 3, "alt_ft": 0, "metric": 3, "_lo": 2, "_hi": 2,
            "_ms": 1, "_alpha": 3, "_level": 2, "coherence": 3, "_sd": 3,
            "ratio": 2, "_z": 1, "_pct": 0}


def decimals_for(name: str) -> int:
    for suffix, d in DECIMALS.items():
        if name.endswith(suffix):
            return d
    return 4


def number(x, name: str = "") -> str:
    """A number as the CSV and the report print it; 'NaN' for a missing value."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "NaN"
    if isinstance(x, (bool, np.bool_)):
        return "true" if x else "false"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    d = decimals_for(name)
    s = f"{float(x):.{d}f}"
    return "0" + s[2:] if s.startswith("-0") and float(s) == 0 else s


def fixed(x, decimals: int = 2) -> str:
    """A derived number (not a margins.csv column) with ``decimals`` decimals; 'NaN' when missing."""
    return number(None) if x is None or x != x else f"{float(x):.{decimals}f}"


def csv_value(x, name: str = ""):
    return x if isinstance(x, str) else number(x, name)
