"""The ideal 3-2-1-1 and its least-squares fit to a piloted input (DESIGN.md §4, the paper's Appendix A).

The ideal 3-2-1-1 of pulse unit T and amplitude A is +A for 3T, -A for 2T, +A for T,
-A for T (7T long).  All its switching instants are whole multiples of T, so its
spectrum is zero at every multiple of 1/T; what that means for the excitation of the
loop, and the grading built on the fit, are in :mod:`pipeline.estimate.quality.grade`.

Conventions
-----------
* **Samples.**  A sample ``x[n]`` stands for the interval ``[t_n, t_n + dt)``
  (the flight computer's sample-and-hold).  The fitted ideal is evaluated as
  the average of the piecewise-constant ideal over that interval, which makes
  the least-squares cost continuous in (T, start) and reproduces
  :func:`ideal_3211` sampled on its own grid exactly.  A switch first seen at
  sample ``k`` is dated ``t_k``; a point-sampled continuous signal is therefore
  dated up to dt/2 late (6 ms at 80 Hz), well below a pilot's timing scatter.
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

The search settings (``pulse_bounds_s``, ``start_search_s``, ``grid_start_step_s``,
``grid_pulse_step_s``) are those of :class:`pipeline.estimate.config.QualityConfig` (the ``[quality]`` table).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ..config import QualityConfig

#: switching instants of the unit 3-2-1-1, in units of T from its start
_EDGES_T = np.array([0.0, 3.0, 5.0, 6.0, 7.0])
#: step at each switching instant, in units of A
_STEPS = np.array([1.0, -2.0, 2.0, -2.0, 1.0])
#: levels before/after the switches (units of A)
_LEVELS = np.array([0.0, 1.0, -1.0, 1.0, -1.0, 0.0])
#: nominal pulse durations, units of T
_PULSES_T = np.array([3.0, 2.0, 1.0, 1.0])


# --------------------------------------------------------------------------- ideal signal


def ideal_3211(t, *, start_s: float, pulse_s: float, amplitude: float) -> np.ndarray:
    """The ideal 3-2-1-1 at times ``t``.

    +A on [s, s+3T), -A on [s+3T, s+5T), +A on [s+5T, s+6T), -A on [s+6T, s+7T), zero
    elsewhere.

    Parameters
    ----------
    t : array_like
        Times, s.
    start_s : float
        Start s (first switch), same time base as ``t``.
    pulse_s : float
        Pulse unit T, s.
    amplitude : float
        A, unit of the signal (its sign is that of the first pulse).

    Returns
    -------
    numpy.ndarray
        The ideal at ``t`` (point values).
    """
    edges = start_s + pulse_s * _EDGES_T
    return synthetic_3211(t, edges_s=edges, amplitude=amplitude)


def synthetic_3211(t, *, edges_s, amplitude: float, ramp_s: float = 0.0) -> np.ndarray:
    """A 3-2-1-1 with arbitrary switching instants, for simulation and tests.

    Parameters
    ----------
    t : array_like
        Times, s.
    edges_s : array_like
        The five switching instants, increasing.
    amplitude : float
        A, unit of the signal.
    ramp_s : float
        Linear transitions of ``ramp_s`` seconds centred on the switches (a finite stick
        rate); ``ramp_s = 0`` gives sharp, left-closed switches.

    Returns
    -------
    numpy.ndarray
        The signal at ``t``.

    Raises
    ------
    ValueError
        If ``edges_s`` is not five increasing instants.
    """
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


def held_3211(t, *, dt: float, start_s: float, pulse_s: float, amplitude: float) -> np.ndarray:
    """The ideal 3-2-1-1 averaged over each sample's hold interval ``[t_n, t_n + dt)``.

    The fitted ideal as the fit sees it (module docstring, *Samples*), e.g. for its spectrum.

    Parameters
    ----------
    t : array_like
        Sample times, s.
    dt : float
        Sample interval, s.
    start_s, pulse_s, amplitude : float
        As :func:`ideal_3211`.

    Returns
    -------
    numpy.ndarray
    """
    return amplitude * _template(np.asarray(t, dtype=float), dt, np.array([start_s]), np.array([pulse_s]))[0]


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


def _grid_search(prof: _Profiler, start_guess_s: float, end_guess_s: float,
                 config: QualityConfig) -> tuple[np.ndarray, float]:
    """Coarse grid over (start, T) (module docstring, *Fit*): the best ``[start, T]`` and its cost."""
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
    return np.array([S[j], P[j]]), sse[j]


def _polish(prof: _Profiler, best: np.ndarray, best_sse: float, start_guess_s: float,
            config: QualityConfig) -> tuple[float, float]:
    """(start, T) refined by Nelder-Mead from the grid's ``best``; ``best`` if that is not better."""
    lo, hi = config.pulse_bounds_s
    w = config.start_search_s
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
    s_fit, T_fit = (res.x if res.fun * scale <= best_sse else best)
    return float(s_fit), float(T_fit)


def _fit_result(t: np.ndarray, x: np.ndarray, dt: float, prof: _Profiler, s_fit: float, T_fit: float,
                t_from: float) -> IdealFit:
    """The :class:`IdealFit` of (``s_fit``, ``T_fit``): A and c, residual, the pilot's switches from ``t_from``."""
    amp_a, off_a, _ = prof.solve(s_fit, T_fit)
    amp, off = float(amp_a[0]), float(off_a[0])
    r = x - off - amp * _template(t, dt, np.array([s_fit]), np.array([T_fit]))[0]
    span = (t >= s_fit) & (t < s_fit + 7.0 * T_fit)
    residual_rms = float(np.sqrt(np.mean(r[span] ** 2))) if span.any() else math.nan
    residual_pct = 100.0 * residual_rms / abs(amp) if amp != 0 else math.nan

    edges = s_fit + T_fit * _EDGES_T
    switch = _switch_instants(t + 0.5 * dt, x, amp, off, t_from)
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


def fit_ideal(
    t,
    x,
    *,
    start_guess_s: float,
    end_guess_s: float,
    config: QualityConfig | None = None,
    fs: float | None = None,
) -> IdealFit:
    """Least-squares fit of the ideal 3-2-1-1 (T, A, start), on a constant trim, to ``x(t)``.

    The trim level is fitted with A (so ``x`` need not be de-biased); see the module
    docstring for the conventions.

    Parameters
    ----------
    t : array_like
        The (uniform) time array of the analysis window, s.
    x : array_like
        The signal, same shape, all finite.
    start_guess_s, end_guess_s : float
        The labelled start and end of the 3-2-1-1, in the time base of ``t``.
    config : QualityConfig, optional
        Search settings; default ``QualityConfig()``.
    fs : float, optional
        Sample rate, Hz; default 1 / median time step.

    Returns
    -------
    IdealFit

    Raises
    ------
    ValueError
        If ``t`` and ``x`` are not 1-D of the same length (at least 8 samples), or ``x``
        has non-finite samples.
    """
    if config is None:
        config = QualityConfig()
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.shape != x.shape or t.ndim != 1 or t.size < 8:
        raise ValueError("t and x must be 1-D arrays of the same length (at least 8 samples)")
    if not np.all(np.isfinite(x)):
        raise ValueError("signal has non-finite samples")
    dt = 1.0 / fs if fs else float(np.median(np.diff(t)))
    prof = _Profiler(t, x, dt)
    best, best_sse = _grid_search(prof, start_guess_s, end_guess_s, config)
    s_fit, T_fit = _polish(prof, best, best_sse, start_guess_s, config)
    return _fit_result(t, x, dt, prof, s_fit, T_fit, min(s_fit, start_guess_s) - config.start_search_s)
