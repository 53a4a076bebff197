"""Confidence intervals of model-based margins: parameter covariance through the exact margins.

A fitted model's margins are smooth functions of its parameters X near the fit,
so their covariance follows from the parameters' (the delta method):
``var(m) = g' Cov(X) g`` with ``g = dm/dX`` the *total* derivative of the margin,
the crossover frequency moving with X.  For the gain margin at a phase crossover
``f*`` (``angle beta(f*, X) = -180 deg``)::

    dgm/dX = -20/ln10 * (d ln|beta|/dX + d ln|beta|/df * df*/dX),  df*/dX = -(d phi/dX) / (d phi/df)

and for the phase margin at a gain crossover (``ln|beta| = 0``)::

    dpm/dX = d phi/dX + d phi/df * df*/dX,  df*/dX = -(d ln|beta|/dX) / (d ln|beta|/df)

(a crossover pinned exactly at f = 0 or at Nyquist does not move).  The
partial derivatives are forward differences of ``ln beta`` of the exact
sampled-data loop, at the crossover frequencies only, so the whole interval
costs one loop per parameter instead of one margin computation per parameter.
The interval is ``m +- z sd`` with ``z`` the normal quantile of the level.

Parameter covariances:

* Method IV (:mod:`pipeline.estimate.methods.method_iv`): the weighted fit's
  ``s^2 (J'J)^-1`` (whitened residuals, prior rows included: the posterior's);
* Method III: the paper's fit is unweighted, so the sandwich
  ``(J'J)^-1 J' Sigma J (J'J)^-1`` with ``Sigma`` the per-bin variance of its own
  residuals, smoothed over neighbouring bins (:func:`smoothed_power`).

Both treat a parameter on a bound as free (a local Gaussian approximation); the
status says ``on bound`` beside the interval.  No plotting here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist
from typing import Callable

import numpy as np

from ...model.loop import BrokenLoop
from .classical import Margins

#: (margin field, its crossover frequency field, kind of crossing) of the three margins
MARGINS = (("gm_db", "wpc_hz", "phase"), ("gm_lower_db", "wpc_lower_hz", "phase"), ("pm_deg", "wgc_hz", "gain"))


@dataclass(frozen=True)
class Interval:
    """Confidence intervals of one estimate's margins (NaN where a margin or its interval is missing)."""

    level: float  #: confidence level, e.g. 0.95
    method: str  #: how the interval was obtained, in words
    gm_db: tuple[float, float]  #: (lo, hi) of the upper gain margin, dB
    gm_lower_db: tuple[float, float]  #: (lo, hi) of the lower gain margin, dB
    pm_deg: tuple[float, float]  #: (lo, hi) of the phase margin, deg
    sd: tuple[float, float, float]  #: standard deviations of gm_db (dB), gm_lower_db (dB), pm_deg (deg)
    #: each margin's standard deviation under the fit's prior alone (``g' P g``, P the prior's covariance: what
    #: the design table says about the margin), same units; NaN without a prior.  Fusion counts it once
    prior_sd: tuple[float, float, float] = (math.nan, math.nan, math.nan)


def z_of(level: float) -> float:
    """The two-sided normal quantile of a confidence ``level`` (1.96 for 0.95)."""
    return NormalDist().inv_cdf(0.5 + 0.5 * level)


def smoothed_power(e: np.ndarray, half_width: int, *, leave_out: bool = False) -> np.ndarray:
    """``|e|^2`` averaged over ``2 half_width + 1`` neighbouring bins (fewer at the ends; without the bin
    itself when ``leave_out``).

    The noise spectrum of a residual, estimated without a parametric noise model:
    one bin's ``|e|^2`` is a chi-square variable of two degrees of freedom, too
    scattered to weight by; its neighbours share almost the same spectrum.
    """
    p = np.abs(np.asarray(e)) ** 2
    if half_width <= 0 or p.size == 0:
        return p
    return running_mean(p, half_width, leave_out=leave_out)


def running_mean(x: np.ndarray, half_width: int, *, leave_out: bool = False) -> np.ndarray:
    """The mean of each element's ``half_width`` neighbours each side (fewer at the ends; without the element
    itself when ``leave_out``), of any length.

    ``np.convolve(..., "same")`` returns the longer of its two inputs: with fewer bins than the kernel
    (a Method III channel with 4-8 bins above its cut-off) it was longer than the data.  The full
    convolution sliced about its centre is not.  An element without neighbours (``leave_out``, one
    element) keeps its own value."""
    x = np.asarray(x)
    n = x.size
    if half_width <= 0 or n == 0:
        return x.astype(float) if not np.iscomplexobj(x) else x
    ker = np.ones(2 * half_width + 1)
    if leave_out:
        ker[half_width] = 0.0
    num = np.convolve(x, ker, "full")[half_width:half_width + n]
    den = np.convolve(np.ones(n), ker, "full")[half_width:half_width + n]
    return np.where(den > 0, num / np.where(den > 0, den, 1.0), x)


def _log_beta(loop: BrokenLoop, f_hz: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.log(loop.freqresp(f_hz))


def _dlog(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a - b`` of two ``ln beta`` values, the phase difference taken across the branch cut.

    At a phase crossover beta sits on the negative real axis, exactly where the
    principal angle jumps from +pi to -pi: a small change must not read as 2 pi.
    """
    d = a - b
    return d.real + 1j * ((d.imag + np.pi) % (2 * np.pi) - np.pi)


def margin_gradients(loop_of: Callable[[np.ndarray], BrokenLoop], x: np.ndarray, m: Margins, *,
                     step: np.ndarray, nyquist_hz: float) -> dict[str, np.ndarray | None]:
    """Total derivatives of ``gm_db``, ``gm_lower_db`` and ``pm_deg`` with respect to X.

    Parameters
    ----------
    loop_of
        ``loop_of(x)``: the exact broken loop of parameters ``x``.
    x
        The fitted parameters.
    m
        The margins of ``loop_of(x)``.
    step
        Forward-difference step of each parameter.
    nyquist_hz
        Half the FCS rate: a crossover there (or at 0) is pinned.

    Returns
    -------
    dict
        Margin name -> gradient (dB or deg per unit of each parameter); None where the margin is missing.
    """
    want = [(name, getattr(m, fname), kind) for name, fname, kind in MARGINS
            if math.isfinite(getattr(m, name)) and math.isfinite(getattr(m, fname))]
    out: dict[str, np.ndarray | None] = {name: None for name, _, _ in MARGINS}
    if not want:
        return out
    f = np.array([w[1] for w in want])
    pinned = (f <= 0.0) | (f >= 0.999 * nyquist_hz)
    fe = np.where(pinned, np.maximum(f, 1e-6), f)
    df = 1e-4 * fe
    base = loop_of(x)
    lb = _log_beta(base, np.concatenate([fe, fe + df, np.maximum(fe - df, 1e-9)]))
    l0, lp, lm = lb[: len(f)], lb[len(f): 2 * len(f)], lb[2 * len(f):]
    dl_df = _dlog(lp, lm) / (2 * df)  # d ln beta / df, complex (Re: ln|beta|, Im: phase rad)
    dl_dx = np.empty((len(f), len(x)), dtype=complex)
    for i in range(len(x)):
        xi = np.array(x, dtype=float)
        xi[i] += step[i]
        dl_dx[:, i] = _dlog(_log_beta(loop_of(xi), fe), l0) / step[i]
    for k, (name, _, kind) in enumerate(want):
        a, b = dl_dx[k], dl_df[k]
        if kind == "phase":  # the phase is held at -180: f* moves with the phase
            dfx = np.zeros(len(x)) if pinned[k] or b.imag == 0 else -a.imag / b.imag
            out[name] = -20.0 / math.log(10.0) * (a.real + b.real * dfx)
        else:  # the gain is held at 0 dB
            dfx = np.zeros(len(x)) if pinned[k] or b.real == 0 else -a.real / b.real
            out[name] = np.degrees(a.imag + b.imag * dfx)
    return out


def t_of(level: float, dof: float) -> float:
    """The two-sided Student-t quantile of a confidence ``level`` with ``dof`` degrees of freedom."""
    from scipy.special import stdtrit

    return float(stdtrit(dof, 0.5 + 0.5 * level))


def _sd(g: np.ndarray | None, cov: np.ndarray | None) -> float:
    """``sqrt(g' cov g)``; NaN without either or when not a finite variance."""
    if g is None or cov is None:
        return math.nan
    var = float(g @ cov @ g)
    return math.sqrt(var) if var >= 0 and math.isfinite(var) else math.nan


def interval(m: Margins, grads: dict[str, np.ndarray | None], cov: np.ndarray | None, *, level: float,
             method: str, dof: float | None = None, prior_cov: np.ndarray | None = None) -> Interval:
    """The margins' intervals ``m +- z sd`` from their gradients and the parameter covariance.

    ``dof``: when the covariance rests on noise variances estimated with that many degrees of
    freedom, the Student-t quantile replaces the normal one (None: normal).  ``prior_cov``: the
    covariance of the fit's prior, whose margin standard deviations go to ``prior_sd``."""
    z = z_of(level) if dof is None else t_of(level, dof)
    sds, ends, prior = [], [], []
    for name, _, _ in MARGINS:
        g, v = grads.get(name), getattr(m, name)
        sd = _sd(g, cov) if math.isfinite(v) else math.nan
        sds.append(sd)
        ends.append((v - z * sd, v + z * sd) if math.isfinite(sd) else (math.nan, math.nan))
        prior.append(_sd(g, prior_cov) if math.isfinite(sd) else math.nan)
    return Interval(level, method, ends[0], ends[1], ends[2], tuple(sds), tuple(prior))


def widened(iv: Interval, m: Margins, factor: float) -> Interval:
    """``iv`` with every margin's standard deviation and half-width times ``factor`` (about the same margins
    ``m``): the interval of an estimate whose residuals show a misfit the noise model does not hold (its prior
    standard deviations unchanged)."""
    if factor == 1.0:
        return iv
    ends = []
    for name, _, _ in MARGINS:
        v, (lo, hi) = getattr(m, name), getattr(iv, name)
        ends.append((v - factor * (v - lo), v + factor * (hi - v)) if math.isfinite(lo) and math.isfinite(hi)
                    else (lo, hi))
    return Interval(iv.level, iv.method + f"; widened x{factor:.2f} by the residuals' correlation across bins",
                    ends[0], ends[1], ends[2], tuple(factor * x for x in iv.sd), iv.prior_sd)


def model_interval(loop_of: Callable[[np.ndarray], BrokenLoop], x: np.ndarray, m: Margins, cov: np.ndarray | None,
                   *, width: np.ndarray, nyquist_hz: float, level: float, method: str,
                   dof: float | None = None, prior_cov: np.ndarray | None = None) -> Interval:
    """:func:`interval` of a fitted model, the gradients by :func:`margin_gradients` (steps 1e-5 of ``width``)."""
    if cov is None:
        return interval(m, {}, None, level=level, method=method)
    step = 1e-5 * np.where(width > 0, width, np.maximum(np.abs(x), 1.0))
    return interval(m, margin_gradients(loop_of, x, m, step=step, nyquist_hz=nyquist_hz), cov, level=level,
                    method=method, dof=dof, prior_cov=prior_cov)


def gauss_newton_cov(jac: np.ndarray, resid: np.ndarray, n_data: int) -> np.ndarray | None:
    """``s^2 (J'J)^-1`` of a weighted fit (``s^2`` from the first ``n_data`` residuals); None if singular."""
    p = jac.shape[1]
    dof = max(n_data - p, 1)
    s2 = float(np.sum(resid[:n_data] ** 2)) / dof
    try:
        return s2 * np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        return None


def sandwich_cov(jac: np.ndarray, var: np.ndarray) -> np.ndarray | None:
    """``(J'J)^-1 J' diag(var) J (J'J)^-1 * n/(n-p)``: the covariance of an unweighted fit; None if singular."""
    n, p = jac.shape
    try:
        A = np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        return None
    B = jac.T @ (jac * var[:, None])
    return A @ B @ A * (n / max(n - p, 1))


def hac_cov(jac: np.ndarray, resid: np.ndarray, n_bins: int, *, lags: int) -> np.ndarray | None:
    """A sandwich covariance of a whitened fit robust to noise shared across channels and neighbouring bins.

    The residual vector is ``[Re e_q, Im e_q, Re e_nz, Im e_nz]`` (``n_bins`` each) and then
    the prior's rows.  Each bin's score ``s_k = sum J_ik r_i`` (its four residuals: both
    channels, real and imaginary parts) keeps what the channels share (turbulence enters at
    the elevon and moves q and Nz together), and a Bartlett-weighted sum over ``lags``
    neighbouring bins (Newey & West 1987) keeps what neighbouring bins share (leakage of the
    record's ends, a smooth model error)::

        Cov = A (sum_k s_k s_k' + sum_l w_l sum_k (s_k s_{k+l}' + s_{k+l} s_k') + J_p'J_p) A,
        A = (J'J)^-1,  w_l = 1 - l/(lags + 1)

    with ``J_p`` the prior's rows (its information, as in the posterior).  With white,
    independent, correctly weighted residuals it is the posterior ``(J'J)^-1``.  None if
    ``J'J`` is singular.
    """
    try:
        A = np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        return None
    n = n_bins
    g = jac[:4 * n] * resid[:4 * n, None]
    s = g[:n] + g[n:2 * n] + g[2 * n:3 * n] + g[3 * n:4 * n]  # (n_bins, p): one score per bin
    meat = s.T @ s
    for lag in range(1, min(lags, n - 1) + 1):
        c = s[:-lag].T @ s[lag:]
        meat += (1.0 - lag / (lags + 1.0)) * (c + c.T)
    jp = jac[4 * n:]
    meat += jp.T @ jp
    return A @ meat @ A


def loop_maker(aircraft, gear_down: bool, mach: float, alt_ft: float) -> Callable[[np.ndarray], BrokenLoop]:
    """``x -> broken_loop(aircraft, X(x), ...)`` at the segment's condition (the law computed once)."""
    from ...model.loop import LoopFactory

    return LoopFactory(aircraft, gear_down, mach=mach, alt_ft=alt_ft)


__all__ = ["Interval", "z_of", "smoothed_power", "running_mean", "widened", "margin_gradients", "interval", "model_interval",
           "gauss_newton_cov", "sandwich_cov", "loop_maker", "MARGINS"]
