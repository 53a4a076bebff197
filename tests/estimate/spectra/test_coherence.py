"""Frequency-smoothed coherence and the Bendat & Piersol random errors (Table 9.6) of a response."""
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.signal import freqz, lfilter

from pipeline.estimate.spectra.coherence import (ResponseQuality, coherence, method_responses_quality, random_error,
                                         response_quality, smoothed_spectra, window_counts)
from pipeline.estimate.methods.paper import Spectra


def _cplx(rng, *shape):
    return rng.standard_normal(shape) + 1j * rng.standard_normal(shape)


# (a) noise-free linear relation -------------------------------------------------------------------------------

def test_noise_free_linear_relation_is_fully_coherent():
    # frequency smoothing needs H (nearly) constant over the window: here exactly constant, complex
    rng = np.random.default_rng(0)
    f = np.linspace(0.1, 5.0, 99)
    X = _cplx(rng, f.size)
    Y = 2.5 * np.exp(-0.7j) * X
    for n_avg in (1, 2, 5, 9):
        np.testing.assert_allclose(coherence(X, Y, n_avg=n_avg), 1.0, rtol=0, atol=1e-12)
    rq = response_quality(f, X, Y, n_avg=5)
    np.testing.assert_allclose(rq.coherence, 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rq.gain_error_db, 0.0, atol=1e-5)
    np.testing.assert_allclose(rq.phase_error_deg, 0.0, atol=1e-4)
    eps, gain_db, phase_deg = random_error(np.ones(4), n_d=5)
    assert np.all(eps == 0) and np.all(gain_db == 0) and np.all(phase_deg == 0)


def test_random_error_formulas():
    eps, gain_db, phase_deg = random_error([0.5, 0.8, 0.0], n_d=9)
    e = [1 / np.sqrt(18), np.sqrt(0.2) / (np.sqrt(0.8) * np.sqrt(18)), np.inf]
    np.testing.assert_allclose(eps, e)
    np.testing.assert_allclose(gain_db, 20 * np.log10(1 + np.asarray(e)))
    np.testing.assert_allclose(phase_deg, np.degrees(e))
    # n_d broadcasts; fewer averages, larger error
    eps2, _, _ = random_error(0.5, n_d=np.array([1, 4, 16]))
    np.testing.assert_allclose(eps2, [1 / np.sqrt(2), 1 / np.sqrt(8), 1 / np.sqrt(32)])
    with pytest.raises(ValueError):
        random_error(0.5, n_d=0)


# (b) Monte Carlo: white input, filtered output + white noise ---------------------------------------------------

def _monte_carlo(*, records=200, n=1024, n_avg=9, noise_var=0.05, seed=7):
    rng = np.random.default_rng(seed)
    b, a = [0.5], [1.0, -0.5]  # first-order low pass, unit DC gain
    warm = 64  # the filter's transient is discarded
    x = rng.standard_normal((records, n + warm))
    y = lfilter(b, a, x, axis=-1)[:, warm:] + np.sqrt(noise_var) * rng.standard_normal((records, n))
    X, Y = np.fft.rfft(x[:, warm:])[:, 1:-1], np.fft.rfft(y)[:, 1:-1]  # no DC, no Nyquist
    _, H = freqz(b, a, worN=2 * np.pi * np.arange(1, n // 2) / n)
    # input PSD 1, noise PSD noise_var (both white): S / (S + N) with S = |H|^2
    g2_theory = np.abs(H) ** 2 / (np.abs(H) ** 2 + noise_var)
    return X, Y, H, g2_theory


def _bands(v, n_avg, k=8):
    """Means of v over k bands of bins, away from the band edges (where the window shrinks)."""
    return np.array([c.mean() for c in np.array_split(v[n_avg:-n_avg], k)])


def test_mean_coherence_matches_theory():
    n_avg = 9
    X, Y, _, g2 = _monte_carlo(n_avg=n_avg)
    assert 0.65 < g2.min() and g2.max() < 0.96  # a useful span of coherence
    g2_hat = coherence(X, Y, n_avg=n_avg)
    assert g2_hat.shape == X.shape
    mean = _bands(g2_hat.mean(axis=0), n_avg)
    np.testing.assert_allclose(mean, _bands(g2, n_avg), rtol=0.03)
    # the known upward bias of the estimate, (1 - gamma^2)^2 / n_d, accounts for most of the rest
    np.testing.assert_allclose(mean, _bands(g2 + (1 - g2) ** 2 / n_avg, n_avg), rtol=0.015)


def test_predicted_random_error_matches_scatter():
    n_avg = 9
    X, Y, H, g2 = _monte_carlo(n_avg=n_avg)
    Gxx, _, Gxy = smoothed_spectra(X, Y, n_avg=n_avg)
    H_hat = Gxy / Gxx
    eps, _, phase_deg = random_error(g2, n_d=n_avg)
    scatter = np.abs(H_hat).std(axis=0) / np.abs(H)
    np.testing.assert_allclose(_bands(scatter, n_avg), _bands(eps, n_avg), rtol=0.25)
    phase_scatter = np.degrees(np.angle(H_hat / H).std(axis=0))
    np.testing.assert_allclose(_bands(phase_scatter, n_avg), _bands(phase_deg, n_avg), rtol=0.25)


# (c) range ------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("n_avg", [1, 2, 3, 8, 50])
def test_coherence_in_unit_interval(n_avg):
    rng = np.random.default_rng(n_avg)
    X = _cplx(rng, 6, 40)
    Y = 0.3 * X + _cplx(rng, 6, 40) * rng.uniform(0, 3, size=40)
    g2 = coherence(X, Y, n_avg=n_avg)
    assert np.all((g2 >= 0) & (g2 <= 1))
    assert np.all(coherence(X, _cplx(rng, 6, 40), n_avg=n_avg) <= 1)


def test_no_signal_is_nan():
    X = np.zeros(10, dtype=complex)
    assert np.all(np.isnan(coherence(X, np.ones(10), n_avg=3)))


# (d) shapes, the window, n_avg = 1 ---------------------------------------------------------------------------

def test_shapes_and_single_bin_window():
    rng = np.random.default_rng(3)
    X, Y = _cplx(rng, 33), _cplx(rng, 33)
    assert coherence(X, Y).shape == (33,)
    np.testing.assert_allclose(coherence(X, Y, n_avg=1), 1.0, atol=1e-12)
    assert coherence(_cplx(rng, 4, 33), _cplx(rng, 4, 33), n_avg=5).shape == (4, 33)
    assert np.all(coherence(X, Y, n_avg=9)[9:-9] < 1)  # smoothing: no longer trivially 1
    with pytest.raises(ValueError):
        coherence(X, Y[:-1])
    with pytest.raises(ValueError):
        coherence(X, Y, n_avg=0)
    with pytest.raises(TypeError):
        coherence(X, Y, n_avg=2.5)


def test_centred_window_shrinks_at_the_ends():
    y = np.arange(6.0)
    _, _, odd = smoothed_spectra(np.ones(6), y, n_avg=3)
    np.testing.assert_allclose(odd, [0.5, 1, 2, 3, 4, 4.5])
    _, _, even = smoothed_spectra(np.ones(6), y, n_avg=4)  # one more bin above than below
    np.testing.assert_allclose(even, [1, 1.5, 2.5, 3.5, 4, 4.5])
    np.testing.assert_array_equal(window_counts(6, n_avg=3), [2, 3, 3, 3, 3, 2])
    np.testing.assert_array_equal(window_counts(6, n_avg=4), [3, 4, 4, 4, 3, 2])
    np.testing.assert_array_equal(window_counts(3, n_avg=9), [3, 3, 3])


def test_response_quality_fields():
    rng = np.random.default_rng(4)
    f = np.linspace(0.1, 5.0, 40)
    X = _cplx(rng, 40)
    Y = X + 0.3 * _cplx(rng, 40)
    rq = response_quality(f, X, Y, n_avg=7)
    assert isinstance(rq, ResponseQuality) and rq.n_avg == 7
    np.testing.assert_array_equal(rq.f_hz, f)
    np.testing.assert_allclose(rq.coherence, coherence(X, Y, n_avg=7))
    _, gain_db, phase_deg = random_error(rq.coherence, n_d=window_counts(40, n_avg=7))
    np.testing.assert_allclose(rq.gain_error_db, gain_db)
    np.testing.assert_allclose(rq.phase_error_deg, phase_deg)
    assert rq.gain_error_db.shape == rq.phase_error_deg.shape == (40,)
    with pytest.raises(AttributeError):
        rq.n_avg = 3  # frozen
    with pytest.raises(ValueError):
        response_quality(f[:-1], X, Y)


def test_method_responses_quality():
    rng = np.random.default_rng(5)
    f = np.linspace(0.1, 5.0, 50)
    P1 = _cplx(rng, 50)
    P2 = (0.8 - 0.2j) * P1  # Method I's G is exact: coherence 1
    Q, NZ = 2 * P2 + 0.5 * _cplx(rng, 50), -P2 + _cplx(rng, 50)
    mask = np.ones(50, bool)
    sp = Spectra(f, P1, P2, Q, NZ, np.zeros(50), mask, mask)
    out = method_responses_quality(sp, n_avg=5)
    assert list(out) == ["G", "H_q", "H_nz"]
    np.testing.assert_allclose(out["G"].coherence, 1.0, atol=1e-12)
    np.testing.assert_allclose(out["H_q"].coherence, coherence(P2, Q, n_avg=5))
    np.testing.assert_allclose(out["H_nz"].coherence, coherence(P2, NZ, n_avg=5))
    assert out["H_q"].coherence.mean() > out["H_nz"].coherence.mean()  # less noise on q
    duck = SimpleNamespace(f_hz=f, P1=P1, P2=P2, Q=Q, NZ=NZ)
    np.testing.assert_allclose(method_responses_quality(duck, n_avg=5)["H_q"].phase_error_deg,
                               out["H_q"].phase_error_deg)
