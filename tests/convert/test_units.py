"""The unit table: every unit's quantity and factor, which units a contract column takes, the words of the
conversion, and an airspeed's Mach number."""
import math

import numpy as np
import pytest

from pipeline.convert import units
from pipeline.model.atmosphere import isa


@pytest.mark.parametrize("unit, value, contract", [
    ("deg", 2.0, 2.0), ("rad", math.pi, 180.0), ("rad/s", 1.0, 180.0 / math.pi), ("deg/s", 3.0, 3.0),
    ("g", 1.5, 1.5), ("m/s²", 9.80665, 1.0), ("m/s^2", 9.80665, 1.0), ("m/s2", 9.80665, 1.0),
    ("ft/s²", 32.174048556, 1.0), ("m", 0.3048, 1.0), ("ft", 7.0, 7.0), ("kt", 1.0, 1852.0 / 3600.0),
    ("ft/s", 1.0, 0.3048), ("ms", 1500.0, 1.5), ("us", 2e6, 2.0), ("µs", 1.0, 1e-6), ("1", 0.6, 0.6),
])
def test_factors(unit, value, contract):
    assert value * units.factor(unit) == pytest.approx(contract, rel=1e-9)


def test_percent_of_stick_travel_takes_its_full_scale():
    assert 50.0 * units.factor("percent", 1.5) == pytest.approx(0.75)
    assert units.factor("%", 2.0) == pytest.approx(0.02)
    assert "percent" in units.unit_problem("stick_pitch", "percent", None) and "full_scale" in \
        units.unit_problem("stick_pitch", "percent", None)
    assert "full_scale" in units.unit_problem("q_dps", "rad/s", 2.0)
    assert units.unit_problem("stick_pitch", "percent", 1.5) is None


def test_a_column_takes_only_its_quantitys_units():
    assert units.units_of("q_dps") == ["deg/s", "rad/s"]
    assert units.units_of("mach") == ["kt", "m/s", "ft/s", "1"]
    assert units.unit_problem("q_dps", "rad/s", None) is None
    why = units.unit_problem("q_dps", "rad", None)
    assert "'rad' is a unit of angle" in why and "deg/s, rad/s" in why
    assert "unknown unit 'furlong'" in units.unit_problem("alt_ft", "furlong", None)
    assert units.unit_problem("nz_g", "m/s²", None) is None and units.unit_problem("nz_g", "deg", None)


def test_conversion_in_words():
    assert units.describe("rad/s") == "rad/s -> deg/s (x 57.29578)"
    assert units.describe("deg") == "deg (as recorded)"
    assert units.describe("percent", 1.5) == "percent of stick travel -> stick units (x 1.5 / 100)"
    assert "ISA speed of sound" in units.describe("kt")


def test_mach_from_a_true_airspeed_at_the_logged_altitude():
    alt = np.array([0.0, 14000.0, np.nan])
    a = np.array([isa(0.0)[1], isa(14000.0)[1]])
    m = units.mach_from_speed(np.array([0.5 * a[0], 0.6 * a[1], 100.0]), alt)
    assert m[:2] == pytest.approx([0.5, 0.6], rel=1e-12) and np.isnan(m[2])
    assert units.is_speed("kt") and not units.is_speed("1")
