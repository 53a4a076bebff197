"""Segment spectra: the FFT and chirp-z paths agree with the defining sum."""
import numpy as np
import pytest

from pipeline.estimate.spectra.transform import SpectrumConfig, db_rel_peak, debias, spectrum


def _direct(x, fs, f):
    n = np.arange(len(x))
    return np.array([np.sum(x * np.exp(-2j * np.pi * fi * n / fs)) for fi in f]) / fs


@pytest.mark.parametrize("method", ["fft", "czt"])
def test_matches_definition(method):
    rng = np.random.default_rng(1)
    fs = 80.0
    x = rng.standard_normal(1600)
    f, X = spectrum(x, fs=fs, config=SpectrumConfig(method=method, n_freq=57))
    assert f.min() >= 0.1 and f.max() <= 5.0
    np.testing.assert_allclose(X, _direct(x, fs, f), rtol=1e-9, atol=1e-9)


def test_debias_uses_trim_before_input():
    fs = 10.0
    x = np.r_[np.full(20, 3.0), np.full(30, 7.0)]
    y = debias(x, fs=fs, trim_end_s=2.0, trim_s=1.5)
    assert y[:20] == pytest.approx(0.0)
    assert y[20:] == pytest.approx(4.0)


def test_db_rel_peak():
    d = db_rel_peak(np.array([1.0, 0.1, 10.0]))
    np.testing.assert_allclose(d, [-20.0, -40.0, 0.0])
