"""Input spectral quality of piloted 3-2-1-1 segments (DESIGN.md §4, the paper's Appendix A).

For each labelled segment the pilot's pitch stick (and P1, after the stick-path
filter) is compared with the ideal 3-2-1-1 of pulse unit T: +A for 3T, -A for
2T, +A for T, -A for T (7T long).  The ideal's spectrum is zero at every
multiple of 1/T (all its switching instants are whole multiples of T), so a
T = 1 s input gives no excitation at ~1 Hz, about the gain crossover
(Remark 2); halving T doubles the bandwidth and halves the level (Remark 1).

Conventions
-----------
* **Samples.**  A sample ``x[n]`` stands for the interval ``[t_n, t_n + dt)``
  (the flight computer's sample-and-hold).  The fitted ideal is evaluated as
  the average of the piecewise-constant ideal over that interval, which makes
  the least-squares cost continuous in (T, start) and reproduces
  :func:`ideal_3211` sampled on its own grid exactly.  A switch first seen at
  sample ``k`` is dated ``t_k``; a point-sampled continuous signal is therefore
  dated up to dt/2 late (6 ms at 80 Hz), well below a pilot's timing scatter.
* **De-biasing** of the stick, P1 and P2 for their spectra and bandwidths as
  :mod:`pipeline.spectra`: the trim is the mean over the ``spectrum.trim_s``
  seconds before the labelled start.
* **Fit.**  ``x ~ c + A u(t; start, T)``: the trim level c and the amplitude A
  (either sign) are linear and solved in closed form for every candidate
  (start, T), so the fit needs no de-biasing.  (start, T) are found by a grid search
  (start within ``start_guess ± start_search_s``, T within ``pulse_bounds_s``
  and such that the end ``start + 7T`` stays within ``end_guess ± 2
  start_search_s``), then refined by Nelder-Mead.
* **Residual.**  ``residual_rms`` is the rms of (x - c - fitted ideal) over the
  ideal's 7T span; ``residual_pct = 100 * residual_rms / |A|`` (|A| is the rms
  of the ideal over its span).
* **Switching instants.**  The pilot's five switches are found in order in the
  signal itself (from ``start_search_s`` before the start), independently of
  where the fit put its switches: switch k is where x crosses the mid-level
  between the fitted levels either side (c + A/2, c, c, c, c - A/2), by linear
  interpolation through the sample centres ``t_n + dt/2``; a transition counts
  once x is 75 % of the way to the new level (hysteresis), and with several
  crossings (chatter, noise) the instant is the mean of the first and the last.
  Timing errors are pilot minus fitted ideal; pulse-duration errors are the
  pilot's pulse durations minus 3T, 2T, T, T of the fitted T, in s and in % of
  T.  Least squares weighs the first and last switches (steps of A) a quarter
  as much as the inner ones (steps of 2A), so a badly timed input can be fitted
  with its start shifted: the timing errors then show it.
* **Spectra** from :func:`pipeline.spectra.spectrum` over the band;
  levels in dB relative to each signal's own peak over the band
  (:func:`pipeline.spectra.db_rel_peak`).  Excitation at a given frequency (gain
  crossover ~1 Hz, phase crossover ~3 Hz, or the loop's own ``wgc_hz`` /
  ``wpc_hz``) is the finite Fourier transform evaluated exactly at that
  frequency, in dB relative to the same band peak.
* **Cut-offs** (DESIGN.md §3): the bins of the P2 spectrum at or above
  ``q_cutoff_db`` (-35 dB) are the q-fit bins, at or above ``nz_cutoff_db``
  (-20 dB) the Nz-fit bins, both relative to P2's peak over the band.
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

(a) the stick fit's residual, % of A (scale 10 %); (b) the rms over the band's
bins of the difference between the stick's and the fitted ideal's spectra, both
in dB relative to the *ideal's* peak and floored at ``spectral_floor_db``
(-40 dB) so that the ideal's nulls do not dominate (scale 3 dB); (c) the
shortfall of P2's excitation at the phase crossover below the Nz cut-off
(scale 10 dB; P2's level is floored at ``spectral_floor_db`` so the term is
bounded): a segment whose P2 at ω_pc passes even the Nz cut-off pays nothing.
Default weights 1, 1, 0.5: one unit of score is one "clearly visible" deficiency (10 % fit residual, 3 dB rms spectral error, or 20 dB missing at
ω_pc).  :func:`rank_segments` sorts by score, rank 1 = closest to ideal.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ..estimate.spectra import SpectrumConfig, db_rel_peak, debias, spectrum

#: switching instants of the unit 3-2-1-1, in units of T from its start
_EDGES_T = np.array([0.0, 3.0, 5.0, 6.0, 7.0])
#: step at each switching instant, in units of A
_STEPS = np.array([1.0, -2.0, 2.0, -2.0, 1.0])
#: levels before/after the switches (units of A)
_LEVELS = np.array([0.0, 1.0, -1.0, 1.0, -1.0, 0.0])
#: nominal pulse durations, units of T
_PULSES_T = np.array([3.0, 2.0, 1.0, 1.0])


# --------------------------------------------------------------------------- config


@dataclass(frozen=True)
class QualityConfig:
    """Settings of the input-quality grading (defaults: the paper's)."""

    spectrum: SpectrumConfig = SpectrumConfig()  #: band, transform and trim of the spectra
    pulse_bounds_s: tuple[float, float] = (0.5, 2.0)  #: search range of the pulse unit T, s
    start_search_s: float = 1.0  #: start searched within ± this of the labelled start, s
    grid_start_step_s: float = 0.02  #: coarse-grid step of the start, s
    grid_pulse_step_s: float = 0.01  #: coarse-grid step of T, s
    f_gc_hz: float = 1.0  #: gain-crossover frequency for the excitation check (the 1/T null)
    f_pc_hz: float = 3.0  #: phase-crossover frequency for the excitation check
    q_cutoff_db: float = -35.0  #: P2 level (rel. its band peak) above which a bin feeds the q fit
    nz_cutoff_db: float = -20.0  #: P2 level (rel. its band peak) above which a bin feeds the Nz fit
    bandwidth_energy_fraction: float = 0.90  #: bandwidth = frequency holding this energy fraction
    spectral_floor_db: float = -40.0  #: floor of the dB levels in the spectral distance
    score_weights: tuple[float, float, float] = (1.0, 1.0, 0.5)  #: weights of terms (a), (b), (c)
    fit_scale_pct: float = 10.0  #: residual_pct counting one unit of score
    spectrum_scale_db: float = 3.0  #: spectral distance (dB rms) counting one unit
    excitation_scale_db: float = 10.0  #: P2 shortfall at w_pc (dB) counting one unit


# --------------------------------------------------------------------------- ideal signal


def ideal_3211(t, *, start_s: float, pulse_s: float, amplitude: float) -> np.ndarray:
    """The ideal 3-2-1-1 at times ``t``: +A on [s, s+3T), -A on [s+3T, s+5T),
    +A on [s+5T, s+6T), -A on [s+6T, s+7T), zero elsewhere."""
    edges = start_s + pulse_s * _EDGES_T
    return synthetic_3211(t, edges_s=edges, amplitude=amplitude)


def synthetic_3211(t, *, edges_s, amplitude: float, ramp_s: float = 0.0) -> np.ndarray:
    """A 3-2-1-1 with arbitrary switching instants ``edges_s`` (five, increasing)
    and linear transitions of ``ramp_s`` seconds centred on them (a finite stick
    rate); ``ramp_s = 0`` gives sharp, left-closed switches.  For simulation and tests."""
    t = np.asarray(t, dtype=float)
    e = np.asarray(edges_s, dtype=float)
    if e.shape != (5,) or np.any(np.diff(e) <= 0):
        raise ValueError("edges_s must be five increasing switching instants")
    x = np.zeros_like(t)
    for ek, ck in zip(e, _STEPS):
        if ramp_s > 0:
            x += ck * np.clip((t - ek) / ramp_s + 0.5, 0.0, 1.0)
        else:  # left-closed; a 1e-9 s guard so that edges on the sample grid land on their sample
            x += ck * (t >= ek - 1e-9)
    return amplitude * x


def _template(t: np.ndarray, dt: float, start: np.ndarray, pulse: np.ndarray) -> np.ndarray:
    """Unit-amplitude ideal averaged over each sample's hold interval [t_n, t_n+dt).

    ``start``/``pulse`` of shape (P,) give an array (P, N)."""
    start = np.atleast_1d(start)[:, None]
    pulse = np.atleast_1d(pulse)[:, None]
    u = np.zeros((start.shape[0], t.size))
    for ek, ck in zip(_EDGES_T, _STEPS):
        u += ck * np.clip((t[None, :] + dt - (start + pulse * ek)) / dt, 0.0, 1.0)
    return u


# --------------------------------------------------------------------------- fit


@dataclass(frozen=True, eq=False)
class IdealFit:
    """Best-fit ideal 3-2-1-1 of one signal, and the pilot's timing against it."""

    pulse_s: float  #: fitted pulse unit T, s
    amplitude: float  #: fitted amplitude A (unit of the signal; sign of the first pulse)
    start_s: float  #: fitted start (first switch), same time base as ``t``
    offset: float  #: fitted trim level of the signal (the ideal rides on it)
    residual_rms: float  #: rms of (signal - offset - ideal) over the ideal's 7T span
    residual_pct: float  #: residual_rms / |A| * 100 (|A| = rms of the ideal over its span)
    ideal_switch_s: np.ndarray  #: (5,) the fitted ideal's switching instants
    switch_s: np.ndarray  #: (5,) the pilot's switching instants (NaN when not found)
    switch_error_s: np.ndarray  #: (5,) switch_s - ideal_switch_s
    pulse_duration_s: np.ndarray  #: (4,) the pilot's pulse durations
    pulse_duration_error_s: np.ndarray  #: (4,) pulse_duration_s - (3T, 2T, T, T)
    pulse_duration_error_pct: np.ndarray  #: (4,) pulse_duration_error_s / T * 100

    @property
    def end_s(self) -> float:
        """End of the fitted ideal (start + 7T)."""
        return self.start_s + 7.0 * self.pulse_s

    def evaluate(self, t) -> np.ndarray:
        """The fitted ideal at times ``t`` (point values, without the offset)."""
        return ideal_3211(t, start_s=self.start_s, pulse_s=self.pulse_s, amplitude=self.amplitude)


class _Profiler:
    """Least-squares cost of x ~ A u(start, T) + c with A, c in closed form, O(1) per candidate.

    With h_n(e) = clip((t_n + dt - e)/dt, 0, 1) (a switch at e seen through the
    hold interval of each sample), u = sum_k c_k h(e_k) and, because switches
    are more than a sample apart, h(e_k) h(e_l) = h(e_l) for e_k < e_l.  So
    <x,u>, <1,u> and <u,u> follow from tail sums of x interpolated at the e_k.
    """

    def __init__(self, t: np.ndarray, x: np.ndarray, dt: float):
        self.t0, self.dt, self.n = float(t[0]), dt, x.size
        self.tau = self.t0 + dt * np.arange(x.size + 1)
        self.rx = np.concatenate([np.cumsum(x[::-1])[::-1], [0.0]])
        self.r1 = np.arange(x.size, -1, -1, dtype=float)
        self.xx, self.xs = float(x @ x), float(x.sum())
        cc = np.outer(_STEPS, _STEPS)
        self.cross = np.triu(cc, 1).sum(axis=0)  # sum_{k<l} c_k c_l, per l

    def solve(self, start, pulse):
        start = np.atleast_1d(np.asarray(start, dtype=float))
        pulse = np.atleast_1d(np.asarray(pulse, dtype=float))
        e = start[:, None] + pulse[:, None] * _EDGES_T[None, :]  # (P, 5)
        m = np.clip((e - self.t0) / self.dt, 0.0, float(self.n))
        phi = np.ceil(m) - m
        rx = np.interp(e, self.tau, self.rx)
        r1 = np.interp(e, self.tau, self.r1)
        xu = rx @ _STEPS
        u1 = r1 @ _STEPS
        uu = (r1 - phi * (1.0 - phi)) @ (_STEPS**2) + 2.0 * (r1 @ self.cross)
        det = uu * self.n - u1 * u1
        with np.errstate(divide="ignore", invalid="ignore"):
            amp = np.where(det > 0, (xu * self.n - u1 * self.xs) / det, 0.0)
            off = np.where(det > 0, (uu * self.xs - u1 * xu) / det, self.xs / self.n)
        sse = self.xx - amp * xu - off * self.xs
        return amp, off, sse


def _switch_instants(tc: np.ndarray, x: np.ndarray, amp: float, off: float, t_from: float) -> np.ndarray:
    """Pilot's five switching instants, found in order from ``t_from`` (module docstring).

    Transition k (level L_k -> L_{k+1} of the fitted ideal) is complete at the first
    sample beyond 75 % of the way to the new level; its instant is the mean of the
    first and the last crossing of the mid-level between the previous transition's
    completion and this one's (hysteresis: chatter about the mid-level is averaged,
    never taken for the next switch).  Unfinished transitions give NaN.
    """
    out = np.full(5, np.nan)
    if amp == 0 or not np.isfinite(amp):
        return out
    i0 = int(np.searchsorted(tc, t_from))
    for k in range(5):
        a_lvl = off + _LEVELS[k] * amp
        b_lvl = off + _LEVELS[k + 1] * amp
        sgn = np.sign(b_lvl - a_lvl)
        y = (x[i0:] - a_lvl) * sgn / abs(b_lvl - a_lvl)  # 0 at the old level, 1 at the new one
        done = np.flatnonzero(y >= 0.75)
        if done.size == 0:
            break
        i1 = i0 + int(done[0])
        seg = slice(i0, i1 + 1)
        z = (x[seg] - 0.5 * (a_lvl + b_lvl)) * sgn
        pos = z > 0
        c = np.flatnonzero(pos[:-1] != pos[1:])
        if c.size:
            tt = tc[seg]
            tcross = tt[c] + (tt[c + 1] - tt[c]) * z[c] / (z[c] - z[c + 1])
            out[k] = 0.5 * (tcross[0] + tcross[-1])
        i0 = i1
    return out


def fit_ideal(
    t,
    x,
    *,
    start_guess_s: float,
    end_guess_s: float,
    config: QualityConfig = QualityConfig(),
    fs: float | None = None,
) -> IdealFit:
    """Least-squares fit of the ideal 3-2-1-1 (T, A, start), on a constant trim, to ``x(t)``.

    ``t`` is the (uniform) time array of the analysis window, ``start_guess_s`` /
    ``end_guess_s`` the labelled start and end of the 3-2-1-1 in the same time
    base.  The trim level is fitted with A (so ``x`` need not be de-biased).
    ``fs`` defaults to 1 / median time step.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.shape != x.shape or t.ndim != 1 or t.size < 8:
        raise ValueError("t and x must be 1-D arrays of the same length (at least 8 samples)")
    if not np.all(np.isfinite(x)):
        raise ValueError("signal has non-finite samples")
    dt = 1.0 / fs if fs else float(np.median(np.diff(t)))
    prof = _Profiler(t, x, dt)

    lo, hi = config.pulse_bounds_s
    w = config.start_search_s
    dur = end_guess_s - start_guess_s
    t_lo = max(lo, (dur - 2.0 * w) / 7.0)
    t_hi = min(hi, (dur + 2.0 * w) / 7.0)
    if t_lo > t_hi:  # labelled duration incompatible with the bounds: search the bounds
        t_lo, t_hi = lo, hi
    n_p = max(2, int(math.ceil((t_hi - t_lo) / config.grid_pulse_step_s)) + 1)
    n_s = max(2, int(math.ceil(2.0 * w / config.grid_start_step_s)) + 1)
    S, P = np.meshgrid(np.linspace(start_guess_s - w, start_guess_s + w, n_s), np.linspace(t_lo, t_hi, n_p), indexing="ij")
    S, P = S.ravel(), P.ravel()
    sse = prof.solve(S, P)[2]
    j = int(np.argmin(sse))
    best = np.array([S[j], P[j]])
    scale = max(prof.xx, 1e-300)

    def cost(p):
        s, T = p
        pen = max(0.0, lo - T, T - hi) + max(0.0, abs(s - start_guess_s) - w)
        if pen > 0:
            return 1.0 + pen
        return float(prof.solve(s, T)[2][0]) / scale

    simplex = np.array([best, best + [0.5 * config.grid_start_step_s, 0.0], best + [0.0, 0.5 * config.grid_pulse_step_s]])
    res = minimize(cost, best, method="Nelder-Mead",
                   options={"xatol": 1e-6, "fatol": 1e-12, "initial_simplex": simplex, "maxiter": 600})
    s_fit, T_fit = (res.x if res.fun * scale <= sse[j] else best)
    s_fit, T_fit = float(s_fit), float(T_fit)
    amp_a, off_a, _ = prof.solve(s_fit, T_fit)
    amp, off = float(amp_a[0]), float(off_a[0])
    r = x - off - amp * _template(t, dt, np.array([s_fit]), np.array([T_fit]))[0]
    span = (t >= s_fit) & (t < s_fit + 7.0 * T_fit)
    residual_rms = float(np.sqrt(np.mean(r[span] ** 2))) if span.any() else math.nan
    residual_pct = 100.0 * residual_rms / abs(amp) if amp != 0 else math.nan

    edges = s_fit + T_fit * _EDGES_T
    switch = _switch_instants(t + 0.5 * dt, x, amp, off, min(s_fit, start_guess_s) - w)
    durations = np.diff(switch)
    dur_err = durations - T_fit * _PULSES_T
    return IdealFit(
        pulse_s=T_fit,
        amplitude=amp,
        start_s=s_fit,
        offset=off,
        residual_rms=residual_rms,
        residual_pct=residual_pct,
        ideal_switch_s=edges,
        switch_s=switch,
        switch_error_s=switch - edges,
        pulse_duration_s=durations,
        pulse_duration_error_s=dur_err,
        pulse_duration_error_pct=100.0 * dur_err / T_fit,
    )


# --------------------------------------------------------------------------- spectra helpers


def fourier_at(x, *, fs: float, f_hz) -> np.ndarray:
    """Finite Fourier transform ``dt * sum x[n] exp(-j 2 pi f n dt)`` at arbitrary frequencies."""
    x = np.asarray(x, dtype=float)
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    n = np.arange(x.size)
    return np.exp(-2j * np.pi * np.outer(f, n) / fs) @ x / fs


def bandwidth_hz(x, *, fs: float, f_max_hz: float = 5.0, energy_fraction: float = 0.9) -> float:
    """Frequency below which ``energy_fraction`` of the energy of ``x`` in 0..f_max_hz lies."""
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
    q_mask: np.ndarray  #: bool per band bin: P2 >= q_cutoff_db
    nz_mask: np.ndarray  #: bool per band bin: P2 >= nz_cutoff_db
    n_q_bins: int
    n_nz_bins: int
    spectral_distance_db: float  #: rms dB difference stick vs ideal over the band (floored)
    terms: ScoreTerms
    score: float  #: lower is better (module docstring)


def _finite_or(x, default: float) -> float:
    return float(x) if x is not None and np.isfinite(x) else default


def grade_segment(
    name: str,
    *,
    t,
    stick,
    p1,
    p2,
    fs: float,
    start_s: float,
    end_s: float,
    config: QualityConfig = QualityConfig(),
    wgc_hz: float | None = None,
    wpc_hz: float | None = None,
) -> SegmentQuality:
    """Grade one segment's 3-2-1-1.

    ``t``, ``stick``, ``p1``, ``p2`` are the analysis window (trim before and
    settling after the input included); ``start_s`` / ``end_s`` the labelled
    3-2-1-1 in the time base of ``t``.  ``wgc_hz`` / ``wpc_hz`` (e.g. the loop's
    crossovers) override ``config.f_gc_hz`` / ``config.f_pc_hz`` when finite.
    """
    t = np.asarray(t, dtype=float)
    trim_end = start_s - t[0]
    sc = config.spectrum

    def db(sig):
        return debias(np.asarray(sig, dtype=float), fs=fs, trim_end_s=trim_end, trim_s=sc.trim_s)

    xs, x1, x2 = db(stick), db(p1), db(p2)
    for arr, nm in ((xs, "stick"), (x1, "p1"), (x2, "p2")):
        if arr.shape != t.shape:
            raise ValueError(f"{name}: {nm} has {arr.size} samples, t has {t.size}")

    fit_s = fit_ideal(t, xs, start_guess_s=start_s, end_guess_s=end_s, config=config, fs=fs)
    fit_1 = fit_ideal(t, x1, start_guess_s=start_s, end_guess_s=end_s, config=config, fs=fs)
    dt = 1.0 / fs
    xi = fit_s.amplitude * _template(t, dt, np.array([fit_s.start_s]), np.array([fit_s.pulse_s]))[0]

    f, Xs = spectrum(xs, fs=fs, config=sc)
    _, Xi = spectrum(xi, fs=fs, config=sc)
    _, X1 = spectrum(x1, fs=fs, config=sc)
    _, X2 = spectrum(x2, fs=fs, config=sc)
    with np.errstate(divide="ignore", invalid="ignore"):
        d_s, d_i, d_1, d_2 = (db_rel_peak(X) for X in (Xs, Xi, X1, X2))

    def excitation(f0: float) -> Excitation:
        lv = [_level_db(fourier_at(sig, fs=fs, f_hz=f0), X) for sig, X in ((xs, Xs), (xi, Xi), (x1, X1), (x2, X2))]
        return Excitation(f0, *lv)

    ex_gc = excitation(_finite_or(wgc_hz, config.f_gc_hz))
    ex_pc = excitation(_finite_or(wpc_hz, config.f_pc_hz))

    with np.errstate(invalid="ignore"):
        q_mask = d_2 >= config.q_cutoff_db
        nz_mask = d_2 >= config.nz_cutoff_db

    fhi = sc.band_hz[1]
    frac = config.bandwidth_energy_fraction
    bw = bandwidth_hz(xs, fs=fs, f_max_hz=fhi, energy_fraction=frac)
    bw1 = bandwidth_hz(x1, fs=fs, f_max_hz=fhi, energy_fraction=frac)
    bwi = bandwidth_hz(xi, fs=fs, f_max_hz=fhi, energy_fraction=frac)

    peak_i = np.abs(Xi).max() if Xi.size else 0.0
    if peak_i > 0 and Xs.size:
        with np.errstate(divide="ignore"):
            ls = np.maximum(20 * np.log10(np.abs(Xs) / peak_i), config.spectral_floor_db)
            li = np.maximum(20 * np.log10(np.abs(Xi) / peak_i), config.spectral_floor_db)
        dist = float(np.sqrt(np.mean((ls - li) ** 2)))
    else:
        dist = math.nan

    wa, wb, wc = config.score_weights
    short = config.nz_cutoff_db - max(ex_pc.p2_db, config.spectral_floor_db)
    terms = ScoreTerms(
        fit=wa * fit_s.residual_pct / config.fit_scale_pct,
        spectrum=wb * dist / config.spectrum_scale_db,
        excitation=(wc * max(0.0, short) / config.excitation_scale_db) if not math.isnan(short) else math.nan,
    )
    score = terms.fit + terms.spectrum + terms.excitation
    return SegmentQuality(
        name=name,
        stick_fit=fit_s,
        p1_fit=fit_1,
        f_hz=f,
        stick_mag=np.abs(Xs),
        ideal_mag=np.abs(Xi),
        p1_mag=np.abs(X1),
        p2_mag=np.abs(X2),
        stick_db=d_s,
        ideal_db=d_i,
        p1_db=d_1,
        p2_db=d_2,
        bandwidth_hz=bw,
        p1_bandwidth_hz=bw1,
        ideal_bandwidth_hz=bwi,
        excitation_gc=ex_gc,
        excitation_pc=ex_pc,
        q_mask=q_mask,
        nz_mask=nz_mask,
        n_q_bins=int(q_mask.sum()),
        n_nz_bins=int(nz_mask.sum()),
        spectral_distance_db=dist,
        terms=terms,
        score=float(score),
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
