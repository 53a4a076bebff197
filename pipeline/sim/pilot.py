"""Hand-flown pilot inputs: the 3-2-1-1, doublets, pulses, small corrections and quiet trim.

Every input is a stick sequence sampled at ``fs`` from t = 0 (stick units; the
aircraft's stick filter maps them to P1 deg).  The pilot is imperfect: each
pulse's duration and amplitude carry an independent error and the stick moves
at a finite rate.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.signal import cont2discrete, lfilter, ss2tf, tf2ss

from .config import SimConfig

__all__ = ["Manoeuvre", "pilot_3211", "pilot_doublet", "pilot_pulse", "pilot_corrections", "quiet_trim"]


class Manoeuvre(NamedTuple):
    """A hand-flown input: stick samples from t = 0 and its true start / end (s)."""

    stick: np.ndarray  #: stick samples at ``k / fs``
    start_s: float  #: instant the stick leaves trim
    end_s: float  #: instant the last pulse has returned to zero
    pulse_s: float  #: nominal pulse unit T, s
    amplitude: float  #: nominal amplitude A, stick units


def _pulse_train(rng, *, fs: float, pulse_s: float, amplitude: float, config: SimConfig, signs, multiples,
                 lead_s: float, tail_s: float) -> Manoeuvre:
    """Piecewise-linear stick through hand-flown pulses: level ``sign_i A_i`` for ``m_i T_i``.

    Each pulse's duration and amplitude carry an independent pilot error; every
    level change is a ramp at the finite stick rate, centred on the nominal switch.
    """
    rate = float(config.stick_rate_per_s)
    levels = [s * amplitude * max(0.3, 1.0 + config.pilot_amplitude_error_frac * rng.standard_normal())
              for s in signs] + [0.0]
    durs = [m * pulse_s * max(0.5, 1.0 + config.pilot_timing_error_frac * rng.standard_normal())
            for m in multiples]
    prev = 0.0
    edges = []
    t = 0.0
    for i, lv in enumerate(levels):
        r = abs(lv - prev) / rate if rate > 0 else 0.0
        edges.append((t, r, prev, lv))
        prev = lv
        if i < len(durs):
            t += durs[i]
    # shift so that the first ramp starts at lead_s
    shift = lead_s + 0.5 * edges[0][1]
    bt, bv = [0.0], [0.0]
    for te, r, a, b in edges:
        t0, t1 = te + shift - 0.5 * r, te + shift + 0.5 * r
        bt += [t0, t1]
        bv += [a, b]
    start_s, end_s = bt[1], bt[-1]
    total = end_s + tail_s
    n = int(math.floor(total * fs)) + 1
    tk = np.arange(n) / fs
    stick = np.interp(tk, np.array(bt), np.array(bv))
    return Manoeuvre(stick, float(start_s), float(end_s), float(pulse_s), float(amplitude))


def pilot_3211(rng: np.random.Generator, *, fs: float, pulse_s: float, amplitude: float,
               config: SimConfig = SimConfig(), lead_s: float = 0.0, tail_s: float = 0.0) -> Manoeuvre:
    """A hand-flown 3-2-1-1: +A for 3T, -A for 2T, +A for T, -A for T (DESIGN.md §4).

    Per-pulse timing (``config.pilot_timing_error_frac``) and amplitude
    (``config.pilot_amplitude_error_frac``) errors, finite stick rate ramps.
    The returned samples start at t = 0 with ``lead_s`` of trim before the
    input and ``tail_s`` after it; ``start_s`` / ``end_s`` are the true instants
    the stick leaves trim and is back at zero.

    Parameters
    ----------
    rng : numpy.random.Generator
        Draws the pilot's amplitude errors, then his timing errors.
    fs : float
        Sample rate of the stick sequence, Hz.
    pulse_s : float
        Nominal pulse unit T, s.
    amplitude : float
        Nominal amplitude A, stick units.
    config : SimConfig
        Pilot errors and stick rate.
    lead_s, tail_s : float
        Trim before and after the input, s.

    Returns
    -------
    Manoeuvre
    """
    return _pulse_train(rng, fs=fs, pulse_s=pulse_s, amplitude=amplitude, config=config,
                        signs=(1, -1, 1, -1), multiples=(3, 2, 1, 1), lead_s=lead_s, tail_s=tail_s)


def pilot_doublet(rng: np.random.Generator, *, fs: float, pulse_s: float, amplitude: float,
                  config: SimConfig = SimConfig(), lead_s: float = 0.0, tail_s: float = 0.0,
                  sign: int = 1) -> Manoeuvre:
    """A hand-flown doublet: +A for T, -A for T (``sign=-1``: the mirror image).

    Parameters as :func:`pilot_3211`.
    """
    return _pulse_train(rng, fs=fs, pulse_s=pulse_s, amplitude=amplitude, config=config,
                        signs=(sign, -sign), multiples=(1, 1), lead_s=lead_s, tail_s=tail_s)


def pilot_pulse(rng: np.random.Generator, *, fs: float, pulse_s: float, amplitude: float,
                config: SimConfig = SimConfig(), lead_s: float = 0.0, tail_s: float = 0.0,
                sign: int = 1) -> Manoeuvre:
    """A single hand-flown pulse of ``sign A`` for T.

    Parameters as :func:`pilot_3211`.
    """
    return _pulse_train(rng, fs=fs, pulse_s=pulse_s, amplitude=amplitude, config=config,
                        signs=(sign,), multiples=(1,), lead_s=lead_s, tail_s=tail_s)


def pilot_corrections(rng: np.random.Generator, *, fs: float, duration_s: float, rms: float,
                      bandwidth_hz: float = 0.4) -> np.ndarray:
    """Small random stick corrections: low-pass (2nd-order, ``bandwidth_hz``) noise of ``rms``.

    Tapered to zero at both ends (raised-cosine, 1 s or a quarter of the length)
    so that it joins trim smoothly.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the white noise.
    fs : float
        Sample rate, Hz.
    duration_s : float
        Length, s (``round(duration_s * fs)`` samples).
    rms : float
        Rms of the corrections before the taper, stick units (0: none).
    bandwidth_hz : float
        Corner of the Butterworth low-pass, Hz.

    Returns
    -------
    ndarray
        The stick samples.
    """
    n = int(round(duration_s * fs))
    if n <= 0 or rms <= 0:
        return np.zeros(max(n, 0))
    wc = 2 * math.pi * bandwidth_hz
    A, B, C, D = tf2ss([wc * wc], [1.0, 1.4142135623730951 * wc, wc * wc])
    Ad, Bd, Cd, _, _ = cont2discrete((A, B, C, D), 1.0 / fs, method="zoh")
    b, a = ss2tf(Ad, Bd, Cd, np.zeros((1, 1)))
    m = n + int(5 * fs / bandwidth_hz)  # warm-up so that the filter is stationary
    y = lfilter(b[0], a, rng.standard_normal(m))[-n:]
    y = y - y.mean()
    s = y.std()
    y = y * (rms / s) if s > 0 else y
    nt = max(1, min(int(fs), n // 4))
    w = np.ones(n)
    ramp = 0.5 * (1 - np.cos(np.pi * np.arange(nt) / nt))
    w[:nt] = ramp
    w[n - nt:] = ramp[::-1]
    return y * w


def quiet_trim(rng: np.random.Generator, *, fs: float, duration_s: float, rms: float = 0.0) -> np.ndarray:
    """Quiet trim: the stick at rest, with at most a tiny motion of ``rms`` (very slow).

    Parameters
    ----------
    rng : numpy.random.Generator
        Used only if ``rms > 0``.
    fs : float
        Sample rate, Hz.
    duration_s : float
        Length, s.
    rms : float
        Rms of the slow (0.15 Hz) stick motion, stick units; 0 keeps the stick still.

    Returns
    -------
    ndarray
        The stick samples.
    """
    # pilot_corrections returns the still stick (no random draw) when rms <= 0
    return pilot_corrections(rng, fs=fs, duration_s=duration_s, rms=rms, bandwidth_hz=0.15)
