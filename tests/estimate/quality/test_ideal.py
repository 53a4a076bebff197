"""The ideal 3-2-1-1 (DESIGN.md §4, Appendix A): its shape and spectral nulls, the fit, the pilot's timing."""
import numpy as np
import pytest

from pipeline.estimate.quality.ideal import _Profiler, _template, fit_ideal, held_3211, ideal_3211, synthetic_3211
from pipeline.estimate.quality.grade import QualityConfig, fourier_at
from pipeline.estimate.spectra.transform import db_rel_peak, spectrum

FS = 80.0


def _t(duration_s=16.0):
    return np.arange(0.0, duration_s, 1.0 / FS)


# --------------------------------------------------------------------------- the ideal


def test_ideal_shape():
    t = _t(12.0)
    x = ideal_3211(t, start_s=2.0, pulse_s=1.0, amplitude=1.5)
    assert x[t < 2.0].tolist() == [0.0] * int(2 * FS)
    for (a, b), level in zip([(2, 5), (5, 7), (7, 8), (8, 9)], [1.5, -1.5, 1.5, -1.5]):
        assert np.all(x[(t >= a) & (t < b)] == level)
    assert np.all(x[t >= 9.0] == 0.0)
    # net area of a 3-2-1-1 is +A T (3 - 2 + 1 - 1)
    assert x.sum() / FS == pytest.approx(1.5)


def test_ideal_spectrum_null_at_one_over_T():
    # T = 1 s, 16 s window: 1 Hz is an FFT bin of spectra.spectrum
    t = _t(16.0)
    x = ideal_3211(t, start_s=3.0, pulse_s=1.0, amplitude=1.0)
    f, X = spectrum(x, fs=FS)
    k = int(np.argmin(abs(f - 1.0)))
    assert f[k] == pytest.approx(1.0)
    assert abs(X[k]) < 1e-12 * abs(X).max()
    assert db_rel_peak(X)[k] < -200
    # also at 2/T and 3/T (the phase crossover for T = 1 s)
    for fk in (2.0, 3.0):
        assert abs(fourier_at(x, fs=FS, f_hz=fk)[0]) < 1e-12 * abs(X).max()
    # T = 0.8 s (64 samples): null at 1.25 Hz, evaluated off the FFT grid
    x8 = ideal_3211(t, start_s=3.0, pulse_s=0.8, amplitude=1.0)
    peak8 = abs(fourier_at(x8, fs=FS, f_hz=np.linspace(0.0, 5.0, 501))).max()
    assert abs(fourier_at(x8, fs=FS, f_hz=1.25)[0]) < 1e-12 * peak8
    assert abs(fourier_at(x8, fs=FS, f_hz=1.1)[0]) > 1e-2 * peak8


def test_synthetic_3211_needs_five_increasing_edges():
    t = _t(12.0)
    np.testing.assert_array_equal(synthetic_3211(t, edges_s=[2.0, 5.0, 7.0, 8.0, 9.0], amplitude=1.5),
                                  ideal_3211(t, start_s=2.0, pulse_s=1.0, amplitude=1.5))
    for edges in ([2.0, 5.0, 7.0, 8.0], [2.0, 5.0, 5.0, 8.0, 9.0]):
        with pytest.raises(ValueError, match="five increasing"):
            synthetic_3211(t, edges_s=edges, amplitude=1.0)


def test_held_ideal_is_the_ideal_on_its_own_grid():
    # the hold-interval average reproduces the point-sampled ideal when the switches are on the grid
    t = _t(12.0)
    x = ideal_3211(t, start_s=2.0, pulse_s=1.0, amplitude=1.5)
    np.testing.assert_allclose(held_3211(t, dt=1.0 / FS, start_s=2.0, pulse_s=1.0, amplitude=1.5), x, atol=1e-9)
    # off the grid, the sample holding a switch takes the time-weighted mean of the two levels
    h = held_3211(t, dt=1.0 / FS, start_s=2.0 + 0.25 / FS, pulse_s=1.0, amplitude=1.5)
    k = int(round(2.0 * FS))
    assert h[k] == pytest.approx(0.75 * 1.5) and h[k - 1] == 0.0 and h[k + 1] == pytest.approx(1.5)


# --------------------------------------------------------------------------- fit


def test_profiler_matches_direct_least_squares():
    t = _t(12.0)
    x = np.random.default_rng(1).standard_normal(t.size)
    prof = _Profiler(t, x, 1.0 / FS)
    for s0, T in [(2.0, 1.0), (2.013, 0.973), (1.2, 1.51), (-1.0, 1.0), (10.0, 0.7)]:
        u = _template(t, 1.0 / FS, np.array([s0]), np.array([T]))[0]
        M = np.c_[u, np.ones_like(u)]
        sol = np.linalg.lstsq(M, x, rcond=None)[0]
        amp, off, sse = prof.solve(s0, T)
        assert amp[0] == pytest.approx(sol[0], abs=1e-10)
        assert off[0] == pytest.approx(sol[1], abs=1e-10)
        assert sse[0] == pytest.approx(np.sum((x - M @ sol) ** 2), rel=1e-10)


@pytest.mark.parametrize(
    "start, T, A, guess_shift",
    [(4.0, 1.0, 2.0, 0.3), (3.5, 0.75, -1.0, -0.6), (4.25, 1.3, 0.5, 0.9), (4.0125, 0.8875, 1.0, 0.0)],
)
def test_fit_recovers_ideal_exactly(start, T, A, guess_shift):
    t = _t(20.0)
    x = ideal_3211(t, start_s=start, pulse_s=T, amplitude=A) + 0.3  # on a trim
    fit = fit_ideal(t, x, start_guess_s=start + guess_shift, end_guess_s=start + 7 * T - 0.4, fs=FS)
    assert fit.start_s == pytest.approx(start, abs=1e-5)
    assert fit.pulse_s == pytest.approx(T, abs=1e-6)
    assert fit.amplitude == pytest.approx(A, rel=1e-5)
    assert fit.offset == pytest.approx(0.3, abs=1e-5)
    assert fit.residual_pct < 1e-2
    np.testing.assert_allclose(fit.switch_s, start + T * np.array([0, 3, 5, 6, 7]), atol=1e-5)
    np.testing.assert_allclose(fit.switch_error_s, 0.0, atol=1e-5)
    np.testing.assert_allclose(fit.pulse_duration_error_s, 0.0, atol=1e-5)
    assert fit.end_s == pytest.approx(start + 7 * T, abs=1e-4)


def test_fit_ramped_perturbed_noisy_input():
    t = _t(20.0)
    edges = np.array([4.0, 7.05, 8.98, 10.02, 11.0])  # pilot's switches, T ~ 1 s
    x = synthetic_3211(t, edges_s=edges, amplitude=1.2, ramp_s=0.2)  # finite stick rate
    x = x + 0.01 * np.random.default_rng(2).standard_normal(t.size) - 0.1
    fit = fit_ideal(t, x, start_guess_s=4.2, end_guess_s=10.8, fs=FS)
    assert fit.pulse_s == pytest.approx(1.0, abs=0.02)
    assert fit.amplitude == pytest.approx(1.2, rel=0.05)
    assert fit.start_s == pytest.approx(4.0, abs=0.05)
    assert fit.offset == pytest.approx(-0.1, abs=0.02)
    # mid-transition instants: true ones, dated dt/2 late by the hold-interval convention
    np.testing.assert_allclose(fit.switch_s, edges + 0.5 / FS, atol=0.01)
    np.testing.assert_allclose(fit.pulse_duration_s, np.diff(edges), atol=0.01)
    assert 2.0 < fit.residual_pct < 20.0  # the ramps cost a few % of A


def test_per_pulse_timing_errors_known_perturbation():
    t = _t(20.0)
    T = 1.0
    nominal = 4.0 + T * np.array([0, 3, 5, 6, 7])
    delta = np.array([0.0, 0.25, 0.0, -0.1, 0.0])  # first pulse held 0.25 s long, third cut short
    edges = nominal + delta
    x = synthetic_3211(t, edges_s=edges, amplitude=1.0)  # sharp, on the sample grid
    fit = fit_ideal(t, x, start_guess_s=4.0, end_guess_s=11.0, fs=FS)
    # the pilot's switches are found in the signal, whatever the fit did with them
    np.testing.assert_allclose(fit.switch_s, edges, atol=1e-3)
    np.testing.assert_allclose(fit.pulse_duration_s, [3.25, 1.75, 0.9, 1.1], atol=1e-3)
    np.testing.assert_allclose(fit.switch_error_s, fit.switch_s - fit.ideal_switch_s, atol=1e-12)
    np.testing.assert_allclose(fit.pulse_duration_error_s, fit.pulse_duration_s - fit.pulse_s * np.array([3, 2, 1, 1]))
    np.testing.assert_allclose(fit.pulse_duration_error_pct, 100 * fit.pulse_duration_error_s / fit.pulse_s)
    # least squares sacrifices the first switch (a step of A, not 2A): the errors show it
    assert fit.start_s > 4.2 and fit.switch_error_s[0] < -0.2


def test_timing_errors_one_late_switch_and_chatter():
    t = _t(20.0)
    edges = 4.0 + np.array([0, 3, 5, 6, 7]) + np.array([0, 0, 0.1, 0, 0])  # 2T pulse 0.1 s long
    x = synthetic_3211(t, edges_s=edges, amplitude=1.0, ramp_s=0.1)
    x = x + 0.03 * np.sin(2 * np.pi * 20.0 * t)  # chatter across the mid-levels
    fit = fit_ideal(t, x, start_guess_s=4.0, end_guess_s=11.0, fs=FS)
    assert fit.pulse_s == pytest.approx(1.0, abs=0.02)
    np.testing.assert_allclose(fit.switch_s, edges + 0.5 / FS, atol=0.01)
    err = fit.pulse_duration_error_s
    assert err[1] == pytest.approx(0.1, abs=0.03) and err[2] == pytest.approx(-0.1, abs=0.03)
    assert abs(err[0]) < 0.05 and abs(err[3]) < 0.05
    np.testing.assert_allclose(fit.pulse_duration_error_pct[1:3], [10.0, -10.0], atol=3.0)


def test_fit_default_config_is_quality_default():
    t = _t(20.0)
    x = synthetic_3211(t, edges_s=[4.0, 7.05, 8.98, 10.02, 11.0], amplitude=1.2, ramp_s=0.2)
    a = fit_ideal(t, x, start_guess_s=4.2, end_guess_s=10.8, fs=FS)
    b = fit_ideal(t, x, start_guess_s=4.2, end_guess_s=10.8, fs=FS, config=QualityConfig())
    assert (a.start_s, a.pulse_s, a.amplitude, a.offset, a.residual_rms) == (b.start_s, b.pulse_s, b.amplitude,
                                                                             b.offset, b.residual_rms)
    np.testing.assert_array_equal(a.switch_s, b.switch_s)
