"""The ISA and the vertical Dryden gust (:mod:`pipeline.model.atmosphere`)."""
import numpy as np
import pytest

from pipeline.model.atmosphere import dryden_gust, isa, true_airspeed_mps


def test_isa_sea_level_and_tropopause():
    rho, a = isa(0.0)
    assert rho == pytest.approx(1.225)
    assert a == pytest.approx(340.294, abs=1e-3)
    # the two branches meet at 11 km (36 089 ft): density continuous to 0.1 %, the speed of sound exactly
    ft = 11000.0 / 0.3048
    below, above = isa(ft - 1e-6), isa(ft + 1e-6)
    assert below[0] == pytest.approx(above[0], rel=1e-3)
    assert below[1] == pytest.approx(above[1], rel=1e-9)
    assert isa(40000.0)[1] == isa(50000.0)[1]  # isothermal above the tropopause


def test_true_airspeed_is_mach_times_speed_of_sound():
    assert true_airspeed_mps(0.5, 10000.0) == pytest.approx(0.5 * isa(10000.0)[1])
    assert isinstance(true_airspeed_mps(1, 0), float)


def test_dryden_gust_rms_and_seamless_chunks():
    h, V, sigma, L = 1 / 80, 200.0, 1.5, 533.0
    w, _ = dryden_gust(np.random.default_rng(1), 200_000, h, V, sigma, L, None)
    assert w.shape == (200_000,)
    assert np.std(w) == pytest.approx(sigma, rel=0.1)
    # one call of n1 + n2 steps, or two chunks carrying the state over: the same gust
    whole, end = dryden_gust(np.random.default_rng(2), 500, h, V, sigma, L, None)
    rng = np.random.default_rng(2)
    a, s = dryden_gust(rng, 200, h, V, sigma, L, None)
    b, s = dryden_gust(rng, 300, h, V, sigma, L, s)
    np.testing.assert_allclose(np.concatenate([a, b]), whole, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s, end, rtol=0, atol=1e-12)
