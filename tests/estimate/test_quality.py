"""Input spectral quality (DESIGN.md §4, Appendix A): ideal 3-2-1-1, fit, timing, spectra, ranking."""
import math

import numpy as np
import pytest
from scipy.signal import bilinear, lfilter

from pipeline.estimate.quality import (
    QualityConfig,
    _Profiler,
    _template,
    bandwidth_hz,
    fit_ideal,
    fourier_at,
    grade_segment,
    ideal_3211,
    rank_segments,
    synthetic_3211,
)
from pipeline.estimate.spectra import db_rel_peak, spectrum

FS = 80.0


def _t(duration_s=16.0):
    return np.arange(0.0, duration_s, 1.0 / FS)


def _loop_signals(stick, seed=0):
    """P1 = stick-path lag of the stick; P2 = a washout of P1 (the feedback removes the
    low frequencies) plus a little noise."""
    b, a = bilinear([1.0], [0.1, 1.0], FS)
    bw, aw = bilinear([1.0, 0.0], [1.0, 2 * np.pi * 1.0], FS)
    p1 = lfilter(b, a, stick)
    p2 = lfilter(bw, aw, p1) + 0.002 * np.random.default_rng(seed).standard_normal(stick.size)
    return p1, p2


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


def test_remark1_halving_T_doubles_bandwidth_halves_level():
    t = _t(20.0)
    f = np.linspace(0.0, 10.0, 2001)
    x1 = ideal_3211(t, start_s=3.0, pulse_s=1.0, amplitude=1.0)
    x2 = ideal_3211(t, start_s=3.0, pulse_s=0.5, amplitude=1.0)
    p1, p2 = abs(fourier_at(x1, fs=FS, f_hz=f)).max(), abs(fourier_at(x2, fs=FS, f_hz=f)).max()
    assert p2 / p1 == pytest.approx(0.5, rel=1e-3)
    b1 = bandwidth_hz(x1, fs=FS, f_max_hz=5.0)
    b2 = bandwidth_hz(x2, fs=FS, f_max_hz=10.0)  # same energy reference, scaled by 1/T
    assert b2 / b1 == pytest.approx(2.0, rel=0.01)
    # the documented value: 90 % of the energy below ~0.72/T ("~1 Hz" for T = 1 s)
    assert 0.6 < bandwidth_hz(x1, fs=FS, f_max_hz=5.0) < 0.85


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


# --------------------------------------------------------------------------- grading


def _perfect_and_sloppy():
    t = _t(16.0)
    perfect = ideal_3211(t, start_s=2.0, pulse_s=1.0, amplitude=1.0)
    sloppy = synthetic_3211(t, edges_s=[2.0, 5.4, 7.0, 8.3, 9.1], amplitude=1.0, ramp_s=0.4)
    sloppy = sloppy + 0.05 * np.random.default_rng(3).standard_normal(t.size)
    return t, perfect, sloppy


def _grade(name, t, stick, **kw):
    p1, p2 = _loop_signals(stick)
    return grade_segment(name, t=t, stick=stick, p1=p1, p2=p2, fs=FS, start_s=2.0, end_s=9.0, **kw)


def test_grade_segment_fields():
    t, perfect, _ = _perfect_and_sloppy()
    q = _grade("F8_seg4", t, perfect)
    assert q.name == "F8_seg4"
    assert q.stick_fit.pulse_s == pytest.approx(1.0, abs=1e-6)
    assert q.p1_fit.start_s > q.stick_fit.start_s  # P1 lags the stick
    n = q.f_hz.size
    assert n > 10 and q.f_hz.min() >= 0.1 and q.f_hz.max() <= 5.0
    for arr in (q.stick_mag, q.ideal_mag, q.p1_mag, q.p2_mag, q.stick_db, q.ideal_db, q.p1_db, q.p2_db, q.q_mask):
        assert arr.shape == (n,)
    assert q.stick_db.max() == pytest.approx(0.0) and q.p2_db.max() == pytest.approx(0.0)
    np.testing.assert_allclose(q.stick_mag, q.ideal_mag, rtol=1e-6, atol=1e-9 * q.ideal_mag.max())
    # the perfect T = 1 s input has nothing at 1 Hz or 3 Hz
    assert q.excitation_gc.f_hz == 1.0 and q.excitation_pc.f_hz == 3.0
    assert q.excitation_gc.stick_db < -150 and q.excitation_pc.ideal_db < -150
    assert q.bandwidth_hz == pytest.approx(q.ideal_bandwidth_hz, rel=1e-6)
    assert q.p1_bandwidth_hz < q.bandwidth_hz  # the stick filter narrows it
    assert q.spectral_distance_db < 1e-6 and q.terms.fit < 1e-6
    assert q.score == pytest.approx(q.terms.fit + q.terms.spectrum + q.terms.excitation)
    # the loop's own crossovers override the defaults; NaN falls back
    q2 = _grade("x", t, perfect, wgc_hz=1.3, wpc_hz=float("nan"))
    assert q2.excitation_gc.f_hz == 1.3 and q2.excitation_pc.f_hz == 3.0
    assert q2.excitation_gc.stick_db > -40


def test_ranking_perfect_above_sloppy():
    t, perfect, sloppy = _perfect_and_sloppy()
    qp, qs = _grade("perfect", t, perfect), _grade("sloppy", t, sloppy)
    assert qs.stick_fit.residual_pct > 20 and qs.spectral_distance_db > 3
    assert qp.score < qs.score
    ranking = rank_segments([qs, qp])
    assert [r[0] for r in ranking] == ["perfect", "sloppy"]
    assert [r[2] for r in ranking] == [1, 2]
    assert ranking[0][1] == pytest.approx(qp.score)


def test_rank_segments_ties_and_nan():
    from types import SimpleNamespace as NS

    qs = [NS(name="a", score=2.0), NS(name="b", score=float("nan")), NS(name="c", score=1.0), NS(name="d", score=2.0)]
    assert rank_segments(qs)[:3] == [("c", 1.0, 1), ("a", 2.0, 2), ("d", 2.0, 2)]
    name, score, rank = rank_segments(qs)[3]
    assert name == "b" and math.isnan(score) and rank == 4


def test_cutoff_masks_on_p2():
    t, _, sloppy = _perfect_and_sloppy()
    q = _grade("s", t, sloppy)
    cfg = QualityConfig()
    np.testing.assert_array_equal(q.q_mask, q.p2_db >= cfg.q_cutoff_db)
    np.testing.assert_array_equal(q.nz_mask, q.p2_db >= cfg.nz_cutoff_db)
    assert q.n_q_bins == q.q_mask.sum() and q.n_nz_bins == q.nz_mask.sum()
    assert np.all(q.q_mask[q.nz_mask])  # every Nz bin is a q bin
    assert q.n_q_bins > q.n_nz_bins > 0
    assert q.n_q_bins < q.f_hz.size  # the high-frequency P2 falls below -35 dB
    # cut-offs are configurable
    loose = _grade("s", t, sloppy, config=QualityConfig(q_cutoff_db=-80.0, nz_cutoff_db=-80.0))
    assert loose.n_q_bins == loose.n_nz_bins == loose.f_hz.size
