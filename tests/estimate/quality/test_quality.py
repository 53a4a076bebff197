"""Input spectral quality (DESIGN.md §4, Appendix A): bandwidth, spectra, excitation, score, ranking.

The ideal 3-2-1-1 and its fit are tested in test_ideal.py.
"""
import math

import numpy as np

from pipeline.estimate.methods.paper import MethodConfig
import pytest
from scipy.signal import bilinear, lfilter

from pipeline.estimate.quality.ideal import ideal_3211, synthetic_3211
from pipeline.estimate.quality.grade import (
    QualityConfig,
    bandwidth_hz,
    fourier_at,
    grade_segment,
    rank_segments,
)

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


# --------------------------------------------------------------------------- bandwidth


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
    cfg = MethodConfig()  # the cut-offs are Method III's (settings [methods])
    np.testing.assert_array_equal(q.q_mask, q.p2_db > cfg.q_cutoff_db)
    np.testing.assert_array_equal(q.nz_mask, q.p2_db > cfg.nz_cutoff_db)
    assert q.n_q_bins == q.q_mask.sum() and q.n_nz_bins == q.nz_mask.sum()
    assert np.all(q.q_mask[q.nz_mask])  # every Nz bin is a q bin
    assert q.n_q_bins > q.n_nz_bins > 0
    assert q.n_q_bins < q.f_hz.size  # the high-frequency P2 falls below -35 dB
    # cut-offs are configurable
    loose = _grade("s", t, sloppy, methods=MethodConfig(q_cutoff_db=-80.0, nz_cutoff_db=-80.0))
    assert loose.n_q_bins == loose.n_nz_bins == loose.f_hz.size
