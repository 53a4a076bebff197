"""Input spectral quality of piloted 3-2-1-1 segments (DESIGN.md §4, the paper's Appendix A).

For each labelled segment the pilot's pitch stick (and P1, after the stick-path
filter) is compared with the ideal 3-2-1-1 of pulse unit T: +A for 3T, -A for
2T, +A for T, -A for T (7T long).  The ideal's spectrum is zero at every
multiple of 1/T (all its switching instants are whole multiples of T), so a
T = 1 s input gives no excitation at ~1 Hz, about the gain crossover
(Remark 2); halving T doubles the bandwidth and halves the level (Remark 1).

The ideal, its fit to the stick and to P1 (T, A, start, trim level), the fit
residual and the pilot's switching instants and timing errors are
:mod:`pipeline.estimate.quality.ideal`, whose docstring gives their conventions (samples
as hold intervals, the closed-form fit, residual, switching instants).  This
module grades the input from the fit and the spectra.

Conventions
-----------
* **De-biasing** of the stick, P1 and P2 for their spectra and bandwidths as
  :mod:`pipeline.estimate.spectra.transform`: the trim is the mean over the ``spectrum.trim_s``
  seconds before the labelled start.  (The fit itself needs no de-biasing.)
* **Spectra** from :func:`pipeline.estimate.spectra.transform.spectrum` over the band;
  levels in dB relative to each signal's own peak over the band
  (:func:`pipeline.estimate.spectra.transform.db_rel_peak`).  Excitation at a given frequency (gain
  crossover ~1 Hz, phase crossover ~3 Hz, or the loop's own ``wgc_hz`` /
  ``wpc_hz``) is the finite Fourier transform evaluated exactly at that
  frequency, in dB relative to the same band peak.
* **Cut-offs** (DESIGN.md §3): the bins of the P2 spectrum above ``[methods]
  q_cutoff_db`` (-35 dB) are the q-fit bins, above ``nz_cutoff_db`` (-20 dB) the
  Nz-fit bins, both relative to P2's peak over the band: the grading reports the
  bins Method III fits (:func:`pipeline.estimate.spectra.transform.cutoff_masks`), never bins
  of its own.
* **Bandwidth**: the frequency below which ``bandwidth_energy_fraction`` (90 %)
  of the de-biased input's energy between 0 Hz and the band's upper edge lies
  (cumulative energy spectrum, zero-padded FFT, linear interpolation).  For the
  ideal 3-2-1-1 this is about 0.72/T (0.72 Hz for T = 1 s), the "~1 Hz" of the
  paper, and it scales as 1/T.

Score (lower is better; 0 for a perfect ideal input with enough P2 at ω_pc)
---------------------------------------------------------------------------
::

    score = w_fit * residual_pct / fit_scale_pct                 (a) time-domain closeness
          + w_spec * spectral_distance_db / spectrum_scale_db    (b) spectral closeness
          + w_exc * max(0, nz_cutoff_db - p2_db(ω_pc)) / excitation_scale_db   (c)

(a) the stick fit's residual, % of A (scale 10 %; :mod:`pipeline.estimate.quality.ideal`,
*Residual*); (b) the rms over the band's
bins of the difference between the stick's and the fitted ideal's spectra, both
in dB relative to the *ideal's* peak and floored at ``spectral_floor_db``
(-40 dB) so that the ideal's nulls do not dominate (scale 3 dB); (c) the
shortfall of P2's excitation at the phase crossover below the Nz cut-off
(scale 10 dB; P2's level is floored at ``spectral_floor_db`` so the term is
bounded): a segment whose P2 at ω_pc passes even the Nz cut-off pays nothing.
Default weights 1, 1, 0.5: one unit of score is one "clearly visible" deficiency (10 % fit residual, 3 dB rms spectral error, or 20 dB missing at
ω_pc).  :func:`rank_segments` sorts by score, rank 1 = closest to ideal.

The ``[quality]`` settings table, :class:`QualityConfig`, is defined in :mod:`pipeline.estimate.config`
(importable without numpy or scipy, for :mod:`pipeline.settings`) and re-exported here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import MethodConfig, QualityConfig
from .ideal import IdealFit, fit_ideal, held_3211
from ..spectra.transform import SpectrumConfig, cutoff_masks, db_rel_peak, debias, spectrum


# --------------------------------------------------------------------------- spectra helpers


def fourier_at(x, *, fs: float, f_hz) -> np.ndarray:
    """Finite Fourier transform ``dt * sum x[n] exp(-j 2 pi f n dt)`` at arbitrary frequencies.

    Parameters
    ----------
    x : array_like
        The signal.
    fs : float
        Sample rate, Hz.
    f_hz : float or array_like
        Frequencies, Hz.

    Returns
    -------
    numpy.ndarray
        Complex, one value per frequency (shape ``(1,)`` for a scalar ``f_hz``).
    """
    x = np.asarray(x, dtype=float)
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    n = np.arange(x.size)
    return np.exp(-2j * np.pi * np.outer(f, n) / fs) @ x / fs


def bandwidth_hz(x, *, fs: float, f_max_hz: float = 5.0, energy_fraction: float = 0.9) -> float:
    """Frequency below which ``energy_fraction`` of the energy of ``x`` in 0..f_max_hz lies.

    Parameters
    ----------
    x : array_like
        The (de-biased) signal.
    fs : float
        Sample rate, Hz.
    f_max_hz : float
        Upper edge of the energy reference, Hz.
    energy_fraction : float
        Fraction of that energy.

    Returns
    -------
    float
        Hz (module docstring, *Bandwidth*); NaN if ``x`` has no energy below ``f_max_hz``.
    """
    x = np.asarray(x, dtype=float)
    nfft = max(x.size, int(math.ceil(fs / 0.005)))
    F = np.fft.rfft(x, n=nfft)
    f = np.fft.rfftfreq(nfft, d=1.0 / fs)
    sel = f <= f_max_hz
    e = np.abs(F[sel]) ** 2
    e[1:] *= 2.0  # one-sided (DC counted once)
    c = np.cumsum(e)
    if c[-1] <= 0:
        return math.nan
    c /= c[-1]
    return float(np.interp(energy_fraction, c, f[sel]))


def _level_db(X_at: np.ndarray, X_band: np.ndarray) -> float:
    peak = np.abs(X_band).max() if X_band.size else 0.0
    m = float(np.abs(X_at).ravel()[0])
    if peak <= 0:
        return math.nan
    return 20.0 * math.log10(m / peak) if m > 0 else -math.inf


# --------------------------------------------------------------------------- grading


@dataclass(frozen=True)
class Excitation:
    """Levels at one frequency, dB relative to each signal's peak over the band."""

    f_hz: float  #: frequency, Hz
    stick_db: float
    ideal_db: float  #: the ideal fitted to the stick
    p1_db: float
    p2_db: float


@dataclass(frozen=True)
class ScoreTerms:
    """The three terms of the score (already weighted and scaled; score = their sum)."""

    fit: float  #: (a) stick-fit residual
    spectrum: float  #: (b) spectral distance stick vs ideal
    excitation: float  #: (c) P2 shortfall at the phase crossover


@dataclass(frozen=True, eq=False)
class SegmentQuality:
    """Spectral quality of one segment's input (see the module docstring)."""

    name: str
    stick_fit: IdealFit
    p1_fit: IdealFit
    f_hz: np.ndarray  #: band frequencies of the spectra
    stick_mag: np.ndarray  #: |X| of the de-biased stick (stick unit x s)
    ideal_mag: np.ndarray  #: |X| of the ideal fitted to the stick
    p1_mag: np.ndarray  #: |X| of the de-biased P1 (deg s)
    p2_mag: np.ndarray  #: |X| of the de-biased P2 (deg s)
    stick_db: np.ndarray  #: dB rel. the stick's band peak
    ideal_db: np.ndarray
    p1_db: np.ndarray
    p2_db: np.ndarray
    bandwidth_hz: float  #: stick bandwidth (energy definition, module docstring)
    p1_bandwidth_hz: float  #: same for P1
    ideal_bandwidth_hz: float  #: same for the fitted ideal
    excitation_gc: Excitation  #: at the gain crossover (~1 Hz)
    excitation_pc: Excitation  #: at the phase crossover (~3 Hz)
    q_mask: np.ndarray  #: bool per band bin: the bins Method III fits for q (P2 above the q cut-off)
    nz_mask: np.ndarray  #: bool per band bin: the bins Method III fits for Nz
    n_q_bins: int
    n_nz_bins: int
    spectral_distance_db: float  #: rms dB difference stick vs ideal over the band (floored)
    terms: ScoreTerms
    score: float  #: lower is better (module docstring)


def _finite_or(x, default: float) -> float:
    return float(x) if x is not None and np.isfinite(x) else default


def _debiased(name: str, t: np.ndarray, signals, *, fs: float, trim_end_s: float, trim_s: float) -> list[np.ndarray]:
    """The signals (stick, P1, P2) de-biased by their trim; ValueError if one is not the length of ``t``."""
    out = [debias(np.asarray(sig, dtype=float), fs=fs, trim_end_s=trim_end_s, trim_s=trim_s) for sig in signals]
    for arr, nm in zip(out, ("stick", "p1", "p2")):
        if arr.shape != t.shape:
            raise ValueError(f"{name}: {nm} has {arr.size} samples, t has {t.size}")
    return out


def _band_spectra(signals, fs: float, sc: SpectrumConfig):
    """``(f, X, db)``: band frequencies, and the spectra and dB levels (own band peak) of each signal."""
    f, X0 = spectrum(signals[0], fs=fs, config=sc)
    X = (X0,) + tuple(spectrum(sig, fs=fs, config=sc)[1] for sig in signals[1:])
    with np.errstate(divide="ignore", invalid="ignore"):
        db = tuple(db_rel_peak(Xk) for Xk in X)
    return f, X, db


def _excitation(f0: float, signals, spectra, fs: float) -> Excitation:
    """Levels of (stick, ideal, P1, P2) at ``f0``, each relative to its band peak."""
    lv = [_level_db(fourier_at(sig, fs=fs, f_hz=f0), X) for sig, X in zip(signals, spectra)]
    return Excitation(f0, *lv)


def _spectral_distance(Xs: np.ndarray, Xi: np.ndarray, floor_db: float) -> float:
    """Rms dB difference of stick and ideal over the band, both rel. the ideal's peak, floored (score (b))."""
    peak_i = np.abs(Xi).max() if Xi.size else 0.0
    if peak_i > 0 and Xs.size:
        with np.errstate(divide="ignore"):
            ls = np.maximum(20 * np.log10(np.abs(Xs) / peak_i), floor_db)
            li = np.maximum(20 * np.log10(np.abs(Xi) / peak_i), floor_db)
        return float(np.sqrt(np.mean((ls - li) ** 2)))
    return math.nan


def _score_terms(residual_pct: float, dist: float, p2_pc_db: float, config: QualityConfig,
                 nz_cutoff_db: float) -> ScoreTerms:
    """Terms (a), (b), (c) of the score (module docstring), weighted and scaled."""
    wa, wb, wc = config.score_weights
    short = nz_cutoff_db - max(p2_pc_db, config.spectral_floor_db)
    return ScoreTerms(
        fit=wa * residual_pct / config.fit_scale_pct,
        spectrum=wb * dist / config.spectrum_scale_db,
        excitation=(wc * max(0.0, short) / config.excitation_scale_db) if not math.isnan(short) else math.nan,
    )


def _band_fields(f: np.ndarray, X, db, methods: MethodConfig, bins) -> dict:
    """The per-bin fields of :class:`SegmentQuality`: spectra, dB levels, the bins above the cut-offs."""
    if bins is None:
        q_mask, nz_mask = cutoff_masks(db[3], q_cutoff_db=methods.q_cutoff_db, nz_cutoff_db=methods.nz_cutoff_db)
    else:
        q_mask, nz_mask = (np.asarray(b, dtype=bool) for b in bins)
        if q_mask.shape != f.shape or nz_mask.shape != f.shape:
            raise ValueError(f"bins of {q_mask.size} / {nz_mask.size} frequencies for a spectrum of {f.size}")
    return dict(
        f_hz=f, stick_mag=np.abs(X[0]), ideal_mag=np.abs(X[1]), p1_mag=np.abs(X[2]), p2_mag=np.abs(X[3]),
        stick_db=db[0], ideal_db=db[1], p1_db=db[2], p2_db=db[3],
        q_mask=q_mask, nz_mask=nz_mask, n_q_bins=int(q_mask.sum()), n_nz_bins=int(nz_mask.sum()),
    )


def grade_segment(name: str, *, t, stick, p1, p2, fs: float, start_s: float, end_s: float,
                  config: QualityConfig = QualityConfig(), methods: MethodConfig = MethodConfig(),
                  bins: tuple[np.ndarray, np.ndarray] | None = None, wgc_hz: float | None = None,
                  wpc_hz: float | None = None) -> SegmentQuality:
    """Grade one segment's 3-2-1-1.

    Parameters
    ----------
    name : str
        The segment's name (carried into the result and error messages).
    t, stick, p1, p2 : array_like
        The analysis window (trim before and settling after the input included).
    fs : float
        Sample rate, Hz.
    start_s, end_s : float
        The labelled 3-2-1-1, in the time base of ``t``.
    config : QualityConfig
        Grading settings.
    methods : MethodConfig
        Methods I-IV's settings: the grading takes its spectra (band, transform, trim) and the
        q / Nz cut-offs from them, so that it reports the very bins Method III fits.
    bins : (ndarray, ndarray), optional
        The (q, Nz) bins Method III uses on this window (:attr:`pipeline.estimate.methods.paper.Spectra.q_bins`);
        when given they are reported as they are, else they are found from P2 with the same cut-offs.
    wgc_hz, wpc_hz : float, optional
        E.g. the loop's crossovers; override ``config.f_gc_hz`` / ``config.f_pc_hz`` when finite.

    Returns
    -------
    SegmentQuality

    Raises
    ------
    ValueError
        If a signal is not the length of ``t``.
    """
    t = np.asarray(t, dtype=float)
    sc = methods.spectrum
    xs, x1, x2 = _debiased(name, t, (stick, p1, p2), fs=fs, trim_end_s=start_s - t[0], trim_s=sc.trim_s)
    fit_s = fit_ideal(t, xs, start_guess_s=start_s, end_guess_s=end_s, config=config, fs=fs)
    fit_1 = fit_ideal(t, x1, start_guess_s=start_s, end_guess_s=end_s, config=config, fs=fs)
    dt = 1.0 / fs
    xi = held_3211(t, dt=dt, start_s=fit_s.start_s, pulse_s=fit_s.pulse_s, amplitude=fit_s.amplitude)

    signals = (xs, xi, x1, x2)
    f, X, db = _band_spectra(signals, fs, sc)
    ex_gc = _excitation(_finite_or(wgc_hz, config.f_gc_hz), signals, X, fs)
    ex_pc = _excitation(_finite_or(wpc_hz, config.f_pc_hz), signals, X, fs)

    fhi, frac = sc.band_hz[1], config.bandwidth_energy_fraction
    bw, bw1, bwi = (bandwidth_hz(sig, fs=fs, f_max_hz=fhi, energy_fraction=frac) for sig in (xs, x1, xi))
    dist = _spectral_distance(X[0], X[1], config.spectral_floor_db)
    terms = _score_terms(fit_s.residual_pct, dist, ex_pc.p2_db, config, methods.nz_cutoff_db)
    score = terms.fit + terms.spectrum + terms.excitation
    return SegmentQuality(
        name=name, stick_fit=fit_s, p1_fit=fit_1, **_band_fields(f, X, db, methods, bins),
        bandwidth_hz=bw, p1_bandwidth_hz=bw1, ideal_bandwidth_hz=bwi,
        excitation_gc=ex_gc, excitation_pc=ex_pc,
        spectral_distance_db=dist, terms=terms, score=float(score),
    )


def rank_segments(qualities) -> list[tuple[str, float, int]]:
    """``(name, score, rank)`` sorted best first; rank 1 = closest to ideal.

    Ties keep competition ranking (1, 2, 2, 4); segments with a NaN score come
    last, ranked after all the others, in input order.
    """
    qs = list(qualities)
    finite = sorted((q for q in qs if np.isfinite(q.score)), key=lambda q: q.score)
    nan = [q for q in qs if not np.isfinite(q.score)]
    out: list[tuple[str, float, int]] = []
    for i, q in enumerate(finite):
        rank = out[-1][2] if out and q.score == out[-1][1] else i + 1
        out.append((q.name, float(q.score), rank))
    for j, q in enumerate(nan):
        out.append((q.name, float(q.score), len(finite) + 1))
    return out
