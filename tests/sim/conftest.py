"""Shared fixtures of the simulator tests: the aircraft and the campaign's test points."""
from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from pipeline.io.aircraft_file import load_aircraft

ROOT = Path(__file__).resolve().parents[2]
CAMPAIGN = ROOT / "configs" / "campaign" / "default.toml"
AC_DIR = ROOT / "configs" / "aircraft"


@pytest.fixture(scope="module")
def ac():
    return load_aircraft("lca-like", AC_DIR)


@pytest.fixture(scope="module")
def points():
    return {s["name"]: s for s in tomllib.loads(CAMPAIGN.read_text())["segment"]}
