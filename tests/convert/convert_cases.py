"""What the import tests share (the fixtures are conftest.py's): the aircraft directory, the small flight's
campaign and number, and a run's margins rows unrounded."""
from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"
FLIGHT = 3

#: a one-segment campaign: F8_seg3's test point (the default campaign's shortest) flown as flight 3
CAMPAIGN = {"aircraft": "lca-like", "segment": [{"name": "F3_seg1", "flight": FLIGHT, "duration_s": 8.9,
                                                 "gear_down": False, "mach": 0.58, "alt_ft": 14000.0}]}


def margin_rows(outcome) -> list[dict]:
    """Every margins row of a run, unrounded (margins.csv's rows before formatting)."""
    from pipeline.results.table import rows

    return rows(outcome.results)
